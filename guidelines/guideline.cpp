// Parsing and per-guideline validation of handbook files; every problem becomes a located Diagnostic.
#include "guidelines/guideline.h"

#include <cctype>
#include <filesystem>
#include <set>

#include "common/json_util.h"
#include "common/text.h"
#include "common/units.h"

namespace russ {

using nlohmann::json;

int Guideline::step_index(const std::string& step_id) const {
  for (size_t i = 0; i < steps.size(); ++i)
    if (steps[i].id == step_id) return static_cast<int>(i);
  return -1;
}

std::string Guideline::render() const {
  std::string s = "Guideline: " + title + "\n";
  for (size_t i = 0; i < steps.size(); ++i) s += std::to_string(i + 1) + ". " + steps[i].text + "\n";
  return s;
}

std::vector<std::string> Guideline::visible_segments() const {
  std::vector<std::string> out{title};
  for (const auto& st : steps) out.push_back(st.text);
  for (const auto& q : queries) out.push_back(q);
  return out;
}

namespace {

// Collecting field reader over one object of a document.
class Fields {
 public:
  Fields(const Document& doc, std::string ptr, std::vector<Diagnostic>& diags)
      : doc_(doc), ptr_(std::move(ptr)), diags_(diags), obj_(doc.value.at(json::json_pointer(ptr_))) {}

  bool is_object() const { return obj_.is_object(); }
  void error(const std::string& key, const std::string& msg) {
    diags_.push_back({doc_.at(key.empty() ? ptr_ : pointer_join(ptr_, key)), msg});
  }
  const json* get(const std::string& key, bool required) {
    seen_.insert(key);
    if (!obj_.contains(key)) {
      if (required) error("", "missing required key '" + key + "'");
      return nullptr;
    }
    return &obj_[key];
  }
  bool str(const std::string& key, std::string& out, bool required = true) {
    const json* v = get(key, required);
    if (!v) return false;
    if (!v->is_string() || text::trim(v->get<std::string>()).empty()) {
      error(key, "'" + key + "' must be a non-empty string, found " + json_type_name(*v));
      return false;
    }
    out = text::squash_spaces(v->get<std::string>());
    return true;
  }
  bool str_list(const std::string& key, std::vector<std::string>& out, bool required, size_t min_items) {
    const json* v = get(key, required);
    if (!v) return false;
    if (!v->is_array()) {
      error(key, "'" + key + "' must be a list of strings");
      return false;
    }
    for (size_t i = 0; i < v->size(); ++i) {
      const json& e = (*v)[i];
      if (!e.is_string() || text::trim(e.get<std::string>()).empty()) {
        diags_.push_back({doc_.at(pointer_join(pointer_join(ptr_, key), i)), "entry must be a non-empty string"});
        continue;
      }
      out.push_back(text::squash_spaces(e.get<std::string>()));
    }
    if (out.size() < min_items) error(key, "'" + key + "' needs at least " + std::to_string(min_items) + " entries");
    return true;
  }
  void finish(const std::vector<std::string>& allowed) {
    for (auto it = obj_.begin(); it != obj_.end(); ++it) {
      if (!seen_.count(it.key()))
        error(it.key(), "unknown key '" + text::clip(it.key()) + "'" + text::did_you_mean(it.key(), allowed) +
                            "; allowed: " + text::join(allowed, ", "));
    }
  }
  std::string at(const std::string& key) const { return pointer_join(ptr_, key); }

 private:
  const Document& doc_;
  std::string ptr_;
  std::vector<Diagnostic>& diags_;
  const json& obj_;
  std::set<std::string> seen_;
};

// Does the step text state this value (so a reader — and the model — can know it)? Whole words only:
// "right" is not stated by "right_12th_rib_tip", nor 5 by "L5".
bool mentioned(const std::string& text_in, const json& value) {
  if (value.is_string()) return text::names_identifier(text_in, value.get<std::string>());
  if (value.is_number()) return text::states_number(text::lower(text_in), value.get<double>());
  return true;
}

const std::vector<std::string> kTopKeys = {"id", "split", "title", "organ", "side", "patient_position",
                                           "queries", "keywords", "steps", "notes"};
const std::vector<std::string> kStepKeys = {"id", "text", "call", "when", "then", "optional"};

std::vector<std::string> enum_strings(const Schema* s) {
  std::vector<std::string> out;
  if (!s) return out;
  for (const auto& e : s->enum_values)
    if (e.is_string()) out.push_back(e.get<std::string>());
  return out;
}

std::optional<Condition> parse_condition(Fields& f, const std::string& key, const json& v, const ToolCatalog& catalog) {
  if (!v.is_string()) {
    f.error(key, "'" + key + "' must be a condition string such as \"contact == poor\"");
    return std::nullopt;
  }
  try {
    Condition c = Condition::parse(v.get<std::string>());
    for (const auto& p : c.check(catalog)) f.error(key, p);
    return c;
  } catch (const Error& e) {
    f.error(key, e.bare_message());
    return std::nullopt;
  }
}

}  // namespace

std::optional<Guideline> parse_guideline(const Document& doc, const ToolCatalog& catalog, std::vector<Diagnostic>& diags) {
  if (!doc.value.is_object()) {
    diags.push_back({doc.at(""), "a guideline file must be a mapping with id, split, title, organ, side, queries, steps"});
    return std::nullopt;
  }
  const size_t before = diags.size();
  Guideline g;
  g.file = doc.file;
  Fields top(doc, "", diags);
  top.str("id", g.id);
  top.str("split", g.split);
  top.str("title", g.title);
  top.str("organ", g.organ);
  top.str("side", g.side);
  top.str("patient_position", g.patient_position);
  top.str_list("queries", g.queries, true, 3);
  top.str_list("keywords", g.keywords, false, 0);
  top.str("notes", g.notes, false);

  const std::string stem = std::filesystem::path(doc.file).stem().string();
  if (!g.id.empty() && g.id != stem) top.error("id", "id '" + g.id + "' differs from the file name '" + stem + "'; rename one of them");
  if (!g.split.empty() && g.split != "train" && g.split != "heldout")
    top.error("split", "split must be 'train' or 'heldout', found '" + g.split + "'");
  const std::string dir = std::filesystem::path(doc.file).parent_path().filename().string();
  if ((dir == "train" || dir == "heldout") && !g.split.empty() && dir != g.split)
    top.error("split", "split '" + g.split + "' but the file is in the '" + dir + "/' directory");

  const ToolSpec* planner = catalog.find("plan_trajectory");
  const auto organs = enum_strings(planner ? planner->parameter("organ") : nullptr);
  const auto sides = enum_strings(planner ? planner->parameter("side") : nullptr);
  if (!g.organ.empty() && !organs.empty() && std::find(organs.begin(), organs.end(), g.organ) == organs.end())
    top.error("organ", "organ '" + text::clip(g.organ) + "' is not in the catalog" + text::did_you_mean(g.organ, organs) + "; known: " + text::join(organs, ", "));
  if (!g.side.empty() && !sides.empty() && std::find(sides.begin(), sides.end(), g.side) == sides.end())
    top.error("side", "side '" + g.side + "' is not one of " + text::join(sides, ", "));
  const auto positions = [&] {
    const auto& vars = catalog.observation_vars();
    auto it = vars.find("patient_position");
    return it == vars.end() ? std::vector<std::string>{} : it->second.values;
  }();
  if (!g.patient_position.empty() && !positions.empty() &&
      std::find(positions.begin(), positions.end(), g.patient_position) == positions.end())
    top.error("patient_position", "patient_position '" + g.patient_position + "' is not one of " + text::join(positions, ", "));
  {
    std::set<std::string> seen;
    for (const auto& q : g.queries)
      if (!seen.insert(text::lower(q)).second) top.error("queries", "duplicate query '" + q + "'");
  }

  const json* steps = top.get("steps", true);
  top.finish(kTopKeys);
  if (steps && (!steps->is_array() || steps->size() < 3)) {
    top.error("steps", "'steps' must be a list of at least 3 steps");
    steps = nullptr;
  }

  struct PendingGoto { size_t step; std::string target; std::string ptr; };
  std::vector<PendingGoto> gotos;
  if (steps) {
    std::set<std::string> ids;
    for (size_t i = 0; i < steps->size(); ++i) {
      const std::string sp = pointer_join("/steps", i);
      GuidelineStep st;
      st.line = doc.at(sp).line;
      if (!(*steps)[i].is_object()) {
        diags.push_back({doc.at(sp), "each step must be a mapping with id, text and call"});
        continue;
      }
      Fields f(doc, sp, diags);
      f.str("id", st.id);
      f.str("text", st.text);
      if (!st.id.empty() && !ids.insert(st.id).second) f.error("id", "duplicate step id '" + st.id + "'");
      for (char c : st.id)
        if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) {
          f.error("id", "step id '" + st.id + "' may contain only letters, digits and '_'");
          break;
        }
      if (const json* opt = f.get("optional", false)) {
        if (!opt->is_boolean()) f.error("optional", "'optional' must be true or false");
        else st.optional = opt->get<bool>();
      }
      if (const json* w = f.get("when", false)) st.when = parse_condition(f, "when", *w, catalog);

      if (const json* call = f.get("call", true)) {
        Fields cf(doc, f.at("call"), diags);
        if (!call->is_object()) {
          f.error("call", "'call' must be a mapping with tool and arguments");
        } else {
          cf.str("tool", st.call.name);
          const json* args = cf.get("arguments", true);
          cf.finish({"tool", "arguments"});
          if (args && !args->is_object()) cf.error("arguments", "'arguments' must be a mapping");
          if (args && args->is_object()) st.call.arguments = *args;
          const ToolSpec* tool = st.call.name.empty() ? nullptr : catalog.find(st.call.name);
          st.terminal = tool && tool->terminal;
          if (!st.call.name.empty() && !tool)
            cf.error("tool", "unknown tool '" + text::clip(st.call.name) + "'" + text::did_you_mean(st.call.name, catalog.names()) +
                                 "; the catalog has: " + text::join(catalog.names(), ", "));
          if (tool && args && args->is_object()) {
            const std::string ap = pointer_join(f.at("call"), "arguments");
            for (const auto& v : catalog.validate(st.call)) {
              const std::string vp = v.path.empty() ? ap : pointer_join(ap, text::split(v.path, '/')[0]);
              diags.push_back({doc.at(vp), v.message + " (tool " + st.call.name + ")"});
            }
            for (const auto& k : tool->scoring) {
              if (k.mentioned && !st.text.empty() && st.call.arguments.contains(k.key) &&
                  !mentioned(st.text, st.call.arguments[k.key])) {
                const json& v = st.call.arguments[k.key];
                diags.push_back({doc.at(pointer_join(ap, k.key)),
                                 "the step text never states " + k.key + " = " + (v.is_string() ? v.get<std::string>() : v.dump()) +
                                     ", so the agent cannot know it; say it in the text"});
              } else if (k.mentioned && st.call.arguments.contains(k.key) && st.call.arguments[k.key].is_number()) {
                // a value with a unit is written with it ("19 mm/s"), so a reader can tell a speed from a force
                const json& ps = tool->parameters_json.value("properties", json::object()).value(k.key, json::object());
                const std::string unit = ps.contains("x-unit") && ps["x-unit"].is_string() ? ps["x-unit"].get<std::string>() : "";
                const double v = st.call.arguments[k.key].get<double>();
                if (!unit.empty() && !text::states_number_with_unit(st.text, v, unit))
                  diags.push_back({doc.at(pointer_join(ap, k.key)),
                                   "the step text states " + k.key + " = " + text::fmt_num(v) + " without its unit; write \"" +
                                       text::fmt_num(v) + " " + unit + "\""});
              }
            }
            // one number, one argument of its unit: a reader could not tell which of two forces "10 N" is for (and
            // grounded decoding gives each stated force to one force argument); "10 N at 10 mm/s" is clear
            std::vector<std::pair<std::string, double>> numbers;
            std::vector<std::string> units;
            const json props = tool->parameters_json.value("properties", json::object());
            for (auto it = st.call.arguments.begin(); it != st.call.arguments.end(); ++it)
              if (it.value().is_number() && props.contains(it.key()) && props[it.key()].contains("x-unit")) {
                numbers.emplace_back(it.key(), it.value().get<double>());
                units.push_back(props[it.key()]["x-unit"].dump());
              }
            for (size_t a = 0; a < numbers.size(); ++a)
              for (size_t b = a + 1; b < numbers.size(); ++b)
                if (units[a] == units[b] && numbers[a].second == numbers[b].second)
                  diags.push_back({doc.at(pointer_join(ap, numbers[b].first)),
                                   "arguments " + numbers[a].first + " and " + numbers[b].first + " both take " +
                                       text::fmt_num(numbers[a].second) + " " + props[numbers[a].first]["x-unit"].get<std::string>() +
                                       "; give each argument of one unit its own number"});
          }
        }
      }

      if (const json* th = f.get("then", false)) {
        Fields tf(doc, f.at("then"), diags);
        if (!th->is_object()) {
          f.error("then", "'then' must be a mapping with goto, max and optionally when");
        } else {
          StepGoto go;
          tf.str("goto", go.step);
          if (const json* m = tf.get("max", true)) {
            if (!m->is_number_integer() || m->get<int>() < 1 || m->get<int>() > 10) tf.error("max", "'max' must be an integer from 1 to 10");
            else go.max = m->get<int>();
          }
          if (const json* w = tf.get("when", false)) go.when = parse_condition(tf, "when", *w, catalog);
          tf.finish({"goto", "max", "when"});
          gotos.push_back({i, go.step, tf.at("goto")});
          st.then = go;
        }
      }
      f.finish(kStepKeys);
      g.steps.push_back(st);
    }
    // goto targets exist; the guideline can end
    for (const auto& pg : gotos) {
      if (!pg.target.empty() && g.step_index(pg.target) < 0)
        diags.push_back({doc.at(pg.ptr), "goto target '" + pg.target + "' is not a step id of this guideline"});
    }
    bool has_terminal = false;
    for (const auto& st : g.steps) {
      const ToolSpec* t = catalog.find(st.call.name);
      has_terminal = has_terminal || (t && t->terminal);
    }
    if (!has_terminal) diags.push_back({doc.at("/steps"), "no step calls a terminal tool (finish); the scan could never end"});
    if (!g.steps.empty()) {
      const ToolSpec* last = catalog.find(g.steps.back().call.name);
      if (last && !last->terminal)
        diags.push_back({doc.at(pointer_join("/steps", g.steps.size() - 1)), "the last step must call a terminal tool (finish)"});
      if (last && last->terminal && g.steps.back().when)
        diags.push_back({doc.at(pointer_join("/steps", g.steps.size() - 1)),
                         "the last step must apply unconditionally (no 'when'), so every episode ends"});
    }
  }
  (void)before;
  return g;
}

}  // namespace russ

// Generator of synthetic, non-ultrasound tool-use tasks and their expert episodes.
#include "datasets/synthetic_tasks.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <set>

#include "common/error.h"
#include "common/source_map.h"
#include "common/text.h"
#include "datasets/rationale.h"
#include "guidelines/workflow.h"
#include "reward/protocol.h"

namespace russ {

using nlohmann::json;

void read_config(ConfigReader& r, SyntheticTaskConfig& c) {
  r.optional("min_tools", c.min_tools);
  r.optional("max_tools", c.max_tools);
  r.optional("min_steps", c.min_steps);
  r.optional("max_steps", c.max_steps);
  r.optional("invented_word_rate", c.invented_word_rate);
  r.optional("conditional_rate", c.conditional_rate);
  r.optional("loop_rate", c.loop_rate);
  if (c.min_tools < 1 || c.max_tools < c.min_tools) r.error("max_tools", "need 1 <= min_tools <= max_tools");
  if (c.min_steps < 3 || c.max_steps < c.min_steps) r.error("max_steps", "need 3 <= min_steps <= max_steps");
}

json to_json(const SyntheticTaskConfig& c) {
  return {{"min_tools", c.min_tools}, {"max_tools", c.max_tools}, {"min_steps", c.min_steps}, {"max_steps", c.max_steps},
          {"invented_word_rate", c.invented_word_rate}, {"conditional_rate", c.conditional_rate}, {"loop_rate", c.loop_rate}};
}

namespace {

using Rng = std::mt19937_64;

int uniform(Rng& rng, int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng); }
double uniform01(Rng& rng) { return std::uniform_real_distribution<double>(0.0, 1.0)(rng); }
template <class T>
const T& choose(const std::vector<T>& v, Rng& rng) {
  return v[static_cast<size_t>(uniform(rng, 0, static_cast<int>(v.size()) - 1))];
}

struct Domain {
  std::string place;
  std::vector<std::string> objects;
  std::vector<std::string> spots;  // location names, two words
};

const std::vector<Domain>& domains() {
  static const std::vector<Domain> d = {
      {"laboratory", {"plate", "pipette", "sample", "centrifuge", "reagent", "vial", "incubator", "slide"},
       {"rack one", "bench left", "shelf top", "well a3", "well h12", "cold box", "drawer two", "tray b"}},
      {"warehouse", {"pallet", "crate", "parcel", "forklift", "shelf", "container", "conveyor", "label"},
       {"north dock", "bay seven", "aisle four", "loading zone", "south gate", "rack c2", "cold store", "dock three"}},
      {"greenhouse", {"seedling", "valve", "sprinkler", "tray", "pot", "vent", "heater", "sensor"},
       {"row six", "east bed", "propagation bench", "tank two", "west wall", "potting table", "nursery", "roof vent"}},
      {"kitchen", {"oven", "pan", "dough", "kettle", "tray", "mixer", "fridge", "grill"},
       {"front burner", "prep counter", "top shelf", "sink left", "pantry door", "station two", "rear hob", "cold room"}},
      {"workshop", {"drill", "bracket", "panel", "clamp", "saw", "bolt", "frame", "sander"},
       {"bench vise", "tool wall", "cut table", "bay two", "paint booth", "rack five", "corner cabinet", "press line"}},
      {"observatory", {"telescope", "mirror", "dome", "camera", "filter", "mount", "shutter", "spectrograph"},
       {"north pier", "zenith", "east horizon", "polar axis", "dome slit", "west pier", "guide star", "park position"}},
      {"harbour", {"crane", "hull", "buoy", "anchor", "winch", "hatch", "mooring", "pump"},
       {"berth nine", "outer mole", "slipway", "quay four", "fuel jetty", "inner basin", "lock gate", "pier end"}},
      {"library", {"book", "cart", "scanner", "archive box", "shelf", "catalogue", "binder", "microfilm"},
       {"stack twelve", "reading room", "returns desk", "vault a", "map room", "level two", "aisle nine", "sorting bay"}},
  };
  return d;
}

const std::vector<std::string> kVerbs = {"move", "inspect", "calibrate", "measure", "clean", "load", "rotate", "heat",
                                         "cool", "mix", "sort", "label", "weigh", "seal", "fill", "drain",
                                         "align", "test", "record", "lift", "deliver", "photograph", "sample", "tighten"};

struct Quantity {
  std::string noun, unit_text, unit_key;
  double lo, hi;
  int decimals;
};
const std::vector<Quantity> kQuantities = {
    {"speed", "mm/s", "mm_s", 2, 80, 0},     {"force", "N", "n", 1, 30, 0},        {"depth", "mm", "mm", 1, 120, 0},
    {"offset", "mm", "mm", 1, 60, 0},        {"tolerance", "mm", "mm", 1, 25, 0},  {"duration", "s", "s", 2, 60, 0},
    {"delay", "s", "s", 1, 30, 0},           {"temperature", "degrees C", "c", 4, 220, 0}, {"volume", "ml", "ml", 1, 500, 0},
    {"pressure", "kPa", "kpa", 10, 400, 0},  {"angle", "degrees", "deg", 1, 90, 0}, {"weight", "g", "g", 5, 900, 0},
    {"step", "N", "n", 0.5, 5, 1},           {"rate", "rpm", "rpm", 10, 3000, 0},  {"gap", "mm", "mm", 0.5, 9.5, 1},
    {"quality", "", "", 0.3, 0.95, 2},       {"confidence", "", "", 0.3, 0.9, 2},   {"ratio", "", "", 0.1, 0.9, 2}};
const std::vector<std::pair<std::string, std::string>> kPrefixes = {{"", ""}, {"max_", "at most "}, {"min_", "at least "}, {"target_", "a target "}};

const std::vector<std::string> kEnumKeys = {"target", "location", "item", "zone", "start", "end", "mode", "side", "slot", "destination"};
const std::vector<std::string> kModes = {"fast", "gentle", "manual", "auto", "quiet", "precise", "left", "right", "upper", "lower"};
const std::vector<std::string> kBoolStates = {"leaking", "aligned", "clean", "ready", "stable", "blocked", "warm", "full", "damaged", "open"};
const std::vector<std::pair<std::string, std::vector<std::string>>> kEnumStates = {
    {"status", {"ok", "low", "high"}}, {"quality", {"good", "poor"}}, {"level", {"empty", "half", "full"}},
    {"signal", {"strong", "weak", "none"}}, {"grip", {"firm", "loose"}}};

std::string invented_word(Rng& rng) {
  static const std::vector<std::string> on = {"b", "d", "f", "g", "k", "l", "m", "n", "p", "r", "s", "t", "v", "z", "br", "tr", "st", "kl"};
  static const std::vector<std::string> nu = {"a", "e", "i", "o", "u", "ai", "ou"};
  std::string w;
  const int syl = uniform(rng, 2, 3);
  for (int i = 0; i < syl; ++i) w += choose(on, rng) + choose(nu, rng);
  if (uniform01(rng) < 0.5) w += choose(std::vector<std::string>{"n", "r", "s", "x", "l"}, rng);
  return w;
}

std::string code_of(const std::string& words) {
  std::string c;
  for (char ch : words) c += ch == ' ' ? '_' : ch;
  return c;
}

struct ParamDef {
  std::string key;
  bool numeric = false;
  Quantity q;
  std::string prefix_text;
  std::vector<std::string> values;  // enum values (codes)
  std::map<std::string, std::string> readable;  // code -> words
};

struct ToolDef {
  std::string name, verb, object;
  std::vector<ParamDef> params;
  std::vector<std::pair<std::string, std::vector<json>>> observes;  // var -> values
  bool terminal = false;
};

json draw_number(const ParamDef& p, Rng& rng) {
  const double v = p.q.lo + uniform01(rng) * (p.q.hi - p.q.lo);
  const double pw = std::pow(10.0, p.q.decimals);
  const double r = std::round(v * pw) / pw;
  if (p.q.decimals == 0) return static_cast<long long>(r);
  return r;
}

std::string state_words(const std::string& var) {
  std::string s = var;
  for (auto& c : s)
    if (c == '_') c = ' ';
  return s;
}

}  // namespace

SyntheticTask SyntheticTaskGenerator::generate(Rng& rng) const {
  const Domain& dom = choose(domains(), rng);
  const bool invented = uniform01(rng) < cfg_.invented_word_rate;
  auto name_word = [&](const std::string& real) { return invented && uniform01(rng) < 0.6 ? invented_word(rng) : real; };

  // spots (enum values with readable names)
  std::vector<std::string> spot_words = dom.spots;
  for (auto& s : spot_words) s = invented && uniform01(rng) < 0.5 ? invented_word(rng) + " " + choose(std::vector<std::string>{"bay", "point", "rack", "zone", "mark"}, rng) : s;

  // tools
  std::vector<ToolDef> tools;
  std::set<std::string> names, vars;
  std::map<std::string, std::vector<json>> var_values;
  const int n_tools = uniform(rng, cfg_.min_tools, cfg_.max_tools);
  for (int t = 0; t < n_tools * 3 && static_cast<int>(tools.size()) < n_tools; ++t) {
    ToolDef d;
    d.verb = uniform01(rng) < 0.15 ? invented_word(rng) : choose(kVerbs, rng);
    d.object = name_word(choose(dom.objects, rng));
    d.name = code_of(d.verb + " " + d.object);
    if (!names.insert(d.name).second) continue;
    const int n_params = uniform(rng, 1, 4);
    std::set<std::string> keys;
    for (int k = 0; k < n_params; ++k) {
      ParamDef p;
      if (uniform01(rng) < 0.55) {
        p.numeric = true;
        p.q = choose(kQuantities, rng);
        const auto& pre = choose(kPrefixes, rng);
        p.prefix_text = pre.second;
        p.key = pre.first + code_of(p.q.noun) + (p.q.unit_key.empty() ? "" : "_" + p.q.unit_key);
      } else {
        p.key = choose(kEnumKeys, rng);
        const bool spots = p.key != "mode" && p.key != "side";
        std::vector<std::string> pool = spots ? spot_words : kModes;
        std::shuffle(pool.begin(), pool.end(), rng);
        const int nv = uniform(rng, 2, std::min<int>(6, static_cast<int>(pool.size())));
        for (int v = 0; v < nv; ++v) {
          const std::string code = code_of(pool[static_cast<size_t>(v)]);
          p.values.push_back(code);
          p.readable[code] = pool[static_cast<size_t>(v)];
        }
      }
      if (keys.insert(p.key).second) d.params.push_back(p);
    }
    const int n_obs = uniform(rng, 0, 2);
    for (int o = 0; o < n_obs; ++o) {
      std::string var;
      std::vector<json> vals;
      if (uniform01(rng) < 0.5) {
        var = d.object + "_" + choose(kBoolStates, rng);
        var = code_of(var);
        vals = {true, false};
      } else {
        const auto& es = choose(kEnumStates, rng);
        var = code_of(d.object + "_" + es.first);
        for (const auto& v : es.second) vals.push_back(v);
      }
      if (vars.count(var) || var.find_first_not_of("abcdefghijklmnopqrstuvwxyz_0123456789") != std::string::npos) continue;
      vars.insert(var);
      var_values[var] = vals;
      d.observes.push_back({var, vals});
    }
    tools.push_back(d);
  }
  ToolDef fin;
  fin.terminal = true;
  fin.name = choose(std::vector<std::string>{"finish", "done", "end_task", "complete_job"}, rng);
  fin.verb = "finish";
  fin.object = "task";
  {
    ParamDef st;
    st.key = "status";
    st.values = {"success", "failed"};
    st.readable = {{"success", "success"}, {"failed", "failed"}};
    fin.params.push_back(st);
  }

  // catalog JSON (validated by the real loader)
  json cat = {{"catalog_version", 1}, {"tools", json::array()}};
  auto tool_json = [&](const ToolDef& d) {
    json props = json::object();
    json req = json::array();
    json scoring = json::object();
    for (const auto& p : d.params) {
      if (p.numeric) {
        props[p.key] = {{"type", "number"}, {"description", p.q.noun + (p.q.unit_text.empty() ? "" : " in " + p.q.unit_text)}};
        scoring[p.key] = {{"weight", 1.0}, {"match", "numeric"}, {"tolerance", p.q.decimals > 0 ? 0.0 : 0.5}, {"mentioned", true}};
      } else {
        props[p.key] = {{"type", "string"}, {"enum", p.values}};
        scoring[p.key] = {{"weight", 1.0}, {"match", "exact"}, {"mentioned", true}};
      }
      req.push_back(p.key);
    }
    if (d.terminal) props["summary"] = {{"type", "string"}, {"description", "one sentence"}};
    json obs = json::object();
    for (const auto& [var, vals] : d.observes) obs[var] = vals[0].is_boolean() ? json{{"type", "boolean"}} : json{{"enum", vals}};
    json t = {{"type", "function"},
              {"function", {{"name", d.name}, {"description", d.terminal ? "End the task and report its outcome." : d.verb + " the " + d.object + "."},
                            {"parameters", {{"type", "object"}, {"properties", props}, {"required", req}, {"additionalProperties", false}}}}},
              {"scoring", scoring},
              {"observes", obs}};
    if (d.terminal) t["terminal"] = true;
    return t;
  };
  for (const auto& d : tools) cat["tools"].push_back(tool_json(d));
  cat["tools"].push_back(tool_json(fin));

  SyntheticTask task;
  task.catalog = ToolCatalog::from_document(parse_json_document(cat.dump(), "<synthetic catalog>"));
  task.tools_openai = task.catalog.openai_tools();

  // outcome model: skewed so that conditions fire sometimes, not always
  for (const auto& [var, vals] : var_values) {
    SyntheticTask::Outcome o;
    o.values = vals;
    for (size_t i = 0; i < vals.size(); ++i) o.weights.push_back(i == 0 ? 1.0 + 2.0 * uniform01(rng) : 0.3 + uniform01(rng));
    task.outcomes[var] = o;
  }

  // guideline
  Guideline& g = task.guideline;
  const std::string main_object = tools.empty() ? "task" : tools[0].object;
  g.id = "synthetic";
  g.split = "synthetic";
  g.title = choose(std::vector<std::string>{"Routine for the ", "Procedure: ", "Checklist for the ", "Task sheet, "}, rng) + main_object + " in the " + dom.place;
  g.organ = main_object;
  task.query = choose(std::vector<std::string>{"please take care of the ", "run the procedure for the ", "handle the ", "I need the "}, rng) +
               main_object + choose(std::vector<std::string>{"", " now", " in the " + dom.place, " today"}, rng);

  auto render_args = [&](const ToolDef& d, const json& args) {
    std::vector<std::string> parts;
    for (const auto& p : d.params) {
      const json& v = args[p.key];
      if (p.numeric) {
        const std::string num = text::fmt_num(v.get<double>());
        const std::string unit = p.q.unit_text.empty() ? "" : " " + p.q.unit_text;
        std::string noun = state_words(p.q.noun);
        std::string bound;
        if (p.key.compare(0, 7, "target_") == 0) noun = "target " + noun;
        else bound = p.prefix_text;  // "at most " / "at least " / ""
        const std::string amount = bound + num + unit;
        switch (uniform(rng, 0, 2)) {
          case 0: parts.push_back(noun + " " + amount); break;
          case 1: parts.push_back(std::string(std::strchr("aeiou", noun[0]) ? "an " : "a ") + noun + " of " + amount); break;
          default: parts.push_back(amount + " for the " + noun); break;
        }
      } else {
        const std::string code = v.get<std::string>();
        const std::string words = p.readable.at(code);
        const std::string shown = words == code ? words : words + " (" + code + ")";
        if (p.key == "start") parts.push_back("from " + shown);
        else if (p.key == "end" || p.key == "destination") parts.push_back("to " + shown);
        else if (p.key == "mode" || p.key == "side") parts.push_back("in " + shown + " " + p.key);
        else parts.push_back(choose(std::vector<std::string>{"at ", "for ", "on "}, rng) + shown);
      }
    }
    std::shuffle(parts.begin(), parts.end(), rng);
    return parts.size() <= 1 ? text::join(parts, "") : text::join(std::vector<std::string>(parts.begin(), parts.end() - 1), ", ") + " and " + parts.back();
  };
  auto draw_args = [&](const ToolDef& d) {
    json a = json::object();
    for (const auto& p : d.params) a[p.key] = p.numeric ? draw_number(p, rng) : json(choose(p.values, rng));
    return a;
  };
  auto cond_text = [&](const std::string& var, const json& value, bool negate) {
    const std::string w = state_words(var);
    if (value.is_boolean()) {
      const bool pos = value.get<bool>() != negate;
      return "the " + w + (pos ? " check is true" : " check is false");
    }
    return "the " + w + (negate ? " is not " : " is ") + value.get<std::string>();
  };

  const int n_steps = uniform(rng, cfg_.min_steps, cfg_.max_steps);
  std::vector<std::pair<std::string, std::vector<json>>> seen_vars;  // observable so far
  for (int s = 0; s + 1 < n_steps && !tools.empty(); ++s) {
    const ToolDef& d = choose(tools, rng);
    GuidelineStep st;
    st.id = "s" + std::to_string(s + 1);
    st.call = ToolCall{d.name, draw_args(d)};
    std::string cond_prefix;
    if (!seen_vars.empty() && uniform01(rng) < cfg_.conditional_rate) {
      const auto& [var, vals] = choose(seen_vars, rng);
      const json& value = choose(vals, rng);
      const bool negate = !value.is_boolean() && uniform01(rng) < 0.3;
      st.when = Condition::parse(var + (negate ? " != " : " == ") + (value.is_boolean() ? value.dump() : value.get<std::string>()));
      cond_prefix = "If " + cond_text(var, value, negate) + ", ";
    }
    std::string verb = d.verb;
    std::string body = verb + " the " + d.object + " " + render_args(d, st.call.arguments);
    std::string suffix = ".";
    if (!d.observes.empty() && s > 0 && uniform01(rng) < cfg_.loop_rate) {
      const auto& [var, vals] = d.observes[static_cast<size_t>(uniform(rng, 0, static_cast<int>(d.observes.size()) - 1))];
      const json& value = vals.size() > 1 ? vals[1] : vals[0];
      const int back = uniform(rng, 0, s);
      const int mx = uniform(rng, 1, 3);
      st.then = StepGoto{"s" + std::to_string(back + 1), Condition::parse(var + " == " + (value.is_boolean() ? value.dump() : value.get<std::string>())), mx};
      suffix = choose(std::vector<std::string>{"; if ", ". When ", ". In case "}, rng) + cond_text(var, value, false) + ", go back to step " +
               std::to_string(back + 1) + " (at most " + std::to_string(mx) + (mx == 1 ? " time)." : " times).");
    }
    std::string sentence = cond_prefix + body + suffix;
    sentence[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(sentence[0])));
    st.text = sentence;
    g.steps.push_back(st);
    for (const auto& o : d.observes) seen_vars.push_back(o);
  }
  // ending: a conditional success when something observable decides it, then an unconditional finish
  if (!seen_vars.empty() && uniform01(rng) < 0.6) {
    const auto& [var, vals] = choose(seen_vars, rng);
    const json& value = vals[0];
    GuidelineStep ok;
    ok.id = "done";
    ok.when = Condition::parse(var + " == " + (value.is_boolean() ? value.dump() : value.get<std::string>()));
    ok.call = ToolCall{fin.name, {{"status", "success"}}};
    ok.text = "If " + cond_text(var, value, false) + ", finish with status success.";
    ok.terminal = true;
    g.steps.push_back(ok);
    GuidelineStep bad;
    bad.id = "give_up";
    bad.call = ToolCall{fin.name, {{"status", "failed"}}};
    bad.text = "Otherwise finish with status failed.";
    bad.terminal = true;
    g.steps.push_back(bad);
  } else {
    GuidelineStep ok;
    ok.id = "done";
    ok.call = ToolCall{fin.name, {{"status", "success"}}};
    ok.text = "Finish with status success.";
    ok.terminal = true;
    g.steps.push_back(ok);
  }
  return task;
}

TraceEpisode SyntheticTaskGenerator::run_episode(const SyntheticTask& task, uint64_t seed, const std::string& id) const {
  Rng rng(seed);
  std::mt19937 think_rng(static_cast<uint32_t>(seed * 2654435761u + 17));
  TraceEpisode ep;
  ep.id = id;
  ep.guideline = "synthetic";
  ep.split = "synthetic";
  ep.seed = seed;
  ep.query = task.query;
  ep.guideline_text = task.guideline.render();
  ep.tools = task.tools_openai;
  GuidelineWorkflow wf(task.guideline);
  ObservationVars vars;
  StepDecision d = wf.start(vars);
  std::string last_tool;
  for (int turn = 0; turn < 40 && d.step >= 0; ++turn) {
    const GuidelineStep& st = task.guideline.steps[static_cast<size_t>(d.step)];
    TraceTurn t;
    t.call = st.call;
    t.guideline_step = st.id;
    t.source = "synthetic";
    t.branch = d.via_jump ? "repeat" : !d.skipped.empty() ? "skip" : "linear";
    // No catalog: the rationale lists values alphabetically, as in the corpus the committed models/base was trained
    // on, so `russ train base --config configs/base.json` still rebuilds that base (models/base/README.md).
    t.response = render_response(write_rationale({&task.guideline, d, st.call, &vars, last_tool}, think_rng), st.call);
    const ToolSpec& spec = task.catalog.get(st.call.name);
    if (!spec.terminal) {
      std::vector<std::string> facts;
      for (const auto& [var, ov] : spec.observes) {
        const auto& o = task.outcomes.at(var);
        std::discrete_distribution<size_t> pick(o.weights.begin(), o.weights.end());
        const json v = o.values[pick(rng)];
        vars[var] = v;
        facts.push_back(state_words(var) + (v.is_boolean() ? (v.get<bool>() ? " check: true" : " check: false") : " is " + v.get<std::string>()));
      }
      const double took = std::round(uniform01(rng) * 200.0) / 10.0 + 0.5;
      std::string obs = st.call.name + " finished in " + text::fmt_num(took) + " s";
      obs += facts.empty() ? "." : "; " + text::join(facts, ", ") + ".";
      t.observation = obs;
    }
    ep.turns.push_back(t);
    last_tool = st.call.name;
    d = wf.advance(vars);
  }
  ep.success = !ep.turns.empty() && ep.turns.back().call.arguments.value("status", "") == "success";
  return ep;
}

}  // namespace russ

// Strict loading of the tool catalog and conversion back to JSON.
#include "reward/catalog.h"

#include "common/config.h"
#include "common/error.h"
#include "common/json_util.h"
#include "common/text.h"

namespace russ {

using nlohmann::json;

const char* match_kind_name(MatchKind m) {
  switch (m) {
    case MatchKind::Exact: return "exact";
    case MatchKind::Numeric: return "numeric";
    case MatchKind::Text: return "text";
  }
  return "exact";
}

const ScoredKey* ToolSpec::scored(const std::string& key) const {
  for (const auto& k : scoring)
    if (k.key == key) return &k;
  return nullptr;
}

const Schema* ToolSpec::parameter(const std::string& key) const {
  auto it = parameters.properties.find(key);
  return it == parameters.properties.end() ? nullptr : &it->second;
}

namespace {

ScoredKey read_scored_key(ConfigReader& r, const std::string& key, const ToolSpec& tool) {
  ScoredKey k;
  k.key = key;
  std::string match = "exact";
  r.optional("weight", k.weight);
  r.one_of("match", match, {"exact", "numeric", "text"});
  r.optional("tolerance", k.tolerance);
  r.optional("mentioned", k.mentioned);
  r.finish();
  k.match = match == "numeric" ? MatchKind::Numeric : match == "text" ? MatchKind::Text : MatchKind::Exact;
  if (!(k.weight > 0)) r.error("weight", "scoring weight of '" + key + "' must be > 0");
  if (k.tolerance < 0) r.error("tolerance", "tolerance of '" + key + "' must be >= 0");
  const Schema* p = tool.parameter(key);
  if (!p) r.error("", "scored key '" + key + "' is not a parameter of tool '" + tool.name + "'");
  if (k.match == MatchKind::Numeric && p->type != "number" && p->type != "integer")
    r.error("match", "numeric match on '" + key + "', whose type is '" + p->type + "'", "use exact or text");
  if (k.match != MatchKind::Numeric && r.has("tolerance"))
    r.error("tolerance", "a tolerance only applies to numeric matches");
  return k;
}

ObservationVar read_var(ConfigReader& r, const std::string& name) {
  ObservationVar v;
  v.name = name;
  if (r.has("enum")) {
    v.type = "enum";
    r.required("enum", v.values);
    if (v.values.empty()) r.error("enum", "an enum observation needs at least one value");
  } else {
    r.one_of("type", v.type, {"boolean", "number", "integer", "string"}, true);
  }
  r.finish();
  return v;
}

}  // namespace

ToolCatalog ToolCatalog::from_document(const Document& doc) {
  ToolCatalog cat;
  cat.source_ = doc.file;
  ConfigReader root(doc);
  root.required("catalog_version", cat.version_);
  root.accept("description");
  if (cat.version_ != 1) root.error("catalog_version", "unsupported catalog_version " + std::to_string(cat.version_), "this russ reads version 1");
  const json& tools = root.raw("tools");
  if (!tools.is_array() || tools.empty()) root.error("tools", "\"tools\" must be a non-empty array");
  root.finish();

  for (size_t i = 0; i < tools.size(); ++i) {
    const std::string tp = pointer_join("/tools", i);
    ConfigReader t(doc, tp);
    ToolSpec spec;
    std::string type;
    t.one_of("type", type, {"function"}, true);
    ConfigReader fn = t.child("function");
    fn.required("name", spec.name);
    fn.required("description", spec.description);
    spec.parameters_json = fn.raw("parameters");
    spec.parameters = Schema::parse(doc, pointer_join(pointer_join(tp, "function"), "parameters"));
    fn.finish();
    if (spec.parameters.type != "object") fn.error("parameters", "tool parameters must be a schema of type object");
    if (spec.name.empty()) fn.error("name", "tool name must not be empty");
    if (cat.find(spec.name)) fn.error("name", "duplicate tool name '" + spec.name + "'");

    if (t.has("scoring")) {
      ConfigReader sc = t.child("scoring");
      for (auto it = sc.document().value.at(json::json_pointer(sc.pointer())).begin();
           it != sc.document().value.at(json::json_pointer(sc.pointer())).end(); ++it) {
        ConfigReader kr = sc.child(it.key());
        spec.scoring.push_back(read_scored_key(kr, it.key(), spec));
      }
      sc.finish();
    }
    if (t.has("observes")) {
      ConfigReader ob = t.child("observes");
      const json& obj = doc.value.at(json::json_pointer(ob.pointer()));
      for (auto it = obj.begin(); it != obj.end(); ++it) {
        ConfigReader vr = ob.child(it.key());
        ObservationVar v = read_var(vr, it.key());
        auto existing = cat.vars_.find(v.name);
        if (existing != cat.vars_.end() && (existing->second.type != v.type || existing->second.values != v.values))
          vr.error("", "observation '" + v.name + "' is declared with another type by a different tool");
        cat.vars_[v.name] = v;
        spec.observes[v.name] = v;
      }
      ob.finish();
    }
    t.optional("terminal", spec.terminal);
    t.finish();
    cat.tools_.push_back(std::move(spec));
  }
  bool any_terminal = false;
  for (const auto& t : cat.tools_) any_terminal = any_terminal || t.terminal;
  if (!any_terminal) fail(doc.at("/tools"), "no tool is marked \"terminal\": true", "the catalog needs a finish tool");
  return cat;
}

ToolCatalog ToolCatalog::load(const std::string& path) { return from_document(load_document(path)); }

const ToolSpec* ToolCatalog::find(const std::string& name) const {
  for (const auto& t : tools_)
    if (t.name == name) return &t;
  return nullptr;
}

const ToolSpec& ToolCatalog::get(const std::string& name) const {
  const ToolSpec* t = find(name);
  if (!t) fail("unknown tool '" + text::clip(name) + "'" + text::did_you_mean(name, names()) + "; known tools: " + text::join(names(), ", "));
  return *t;
}

std::vector<std::string> ToolCatalog::names() const {
  std::vector<std::string> n;
  for (const auto& t : tools_) n.push_back(t.name);
  return n;
}

std::vector<SchemaViolation> ToolCatalog::validate(const ToolCall& call) const {
  const ToolSpec* t = find(call.name);
  if (!t) return {{"", "unknown tool '" + text::clip(call.name) + "'" + text::did_you_mean(call.name, names())}};
  return validate_schema(t->parameters, call.arguments);
}

json ToolCatalog::openai_tools() const {
  json out = json::array();
  for (const auto& t : tools_) {
    out.push_back({{"type", "function"},
                   {"function", {{"name", t.name}, {"description", t.description}, {"parameters", t.parameters_json}}}});
  }
  return out;
}

json ToolCatalog::to_json() const {
  json tools = openai_tools();
  for (size_t i = 0; i < tools_.size(); ++i) {
    const auto& t = tools_[i];
    json sc = json::object();
    for (const auto& k : t.scoring) {
      json e = {{"weight", k.weight}, {"match", match_kind_name(k.match)}};
      if (k.match == MatchKind::Numeric) e["tolerance"] = k.tolerance;
      if (k.mentioned) e["mentioned"] = true;
      sc[k.key] = e;
    }
    json ob = json::object();
    for (const auto& kv : t.observes) {
      ob[kv.first] = kv.second.type == "enum" ? json{{"enum", kv.second.values}} : json{{"type", kv.second.type}};
    }
    tools[i]["scoring"] = sc;
    tools[i]["observes"] = ob;
    if (t.terminal) tools[i]["terminal"] = true;
  }
  return {{"catalog_version", version_}, {"tools", tools}};
}

}  // namespace russ

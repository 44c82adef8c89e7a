// ToolCatalog — the tools the agent may call (OpenAI function-calling form), each with the scoring
// metadata of the dense reward (scored keys K, weights w_k, exact / numeric-with-tolerance / text match)
// and the observation variables its results report (used by guideline conditions). Loaded from
// guidelines/handbook/tools.json and validated strictly on load.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/source_map.h"
#include "reward/schema.h"
#include "reward/tool_call.h"

namespace russ {

enum class MatchKind { Exact, Numeric, Text };
const char* match_kind_name(MatchKind m);

struct ScoredKey {
  std::string key;
  double weight = 1.0;
  MatchKind match = MatchKind::Exact;
  double tolerance = 0.0;  // numeric: |pred - ref| <= tolerance counts as correct
  bool mentioned = false;  // the value must be stated in the guideline step text (handbook check)
};

// A variable a tool's structured result sets, e.g. contact ∈ {good, poor, none}, organ_visible: boolean.
struct ObservationVar {
  std::string name;
  std::string type;                 // "boolean" | "number" | "integer" | "string" | "enum"
  std::vector<std::string> values;  // for "enum"
};

struct ToolSpec {
  std::string name;
  std::string description;
  nlohmann::json parameters_json;  // the JSON schema exactly as written in the catalog
  Schema parameters;
  std::vector<ScoredKey> scoring;
  std::map<std::string, ObservationVar> observes;
  bool terminal = false;

  const ScoredKey* scored(const std::string& key) const;
  // The schema of one parameter, or nullptr.
  const Schema* parameter(const std::string& key) const;
};

class ToolCatalog {
 public:
  static ToolCatalog load(const std::string& path);
  static ToolCatalog from_document(const Document& doc);

  const ToolSpec* find(const std::string& name) const;
  const ToolSpec& get(const std::string& name) const;  // throws russ::Error naming the known tools
  std::vector<std::string> names() const;
  const std::vector<ToolSpec>& tools() const { return tools_; }
  // Union of the observation variables of all tools (a name has one type across the catalog).
  const std::map<std::string, ObservationVar>& observation_vars() const { return vars_; }

  // Violations of a call: unknown tool, or its arguments against the tool's schema.
  std::vector<SchemaViolation> validate(const ToolCall& call) const;

  // [{"type": "function", "function": {"name", "description", "parameters"}}, ...] — what an
  // OpenAI-compatible server or a chat template receives.
  nlohmann::json openai_tools() const;
  // Everything, scoring and observations included (what `russ tools --json` prints).
  nlohmann::json to_json() const;

  int version() const { return version_; }
  const std::string& source() const { return source_; }

 private:
  std::vector<ToolSpec> tools_;
  std::map<std::string, ObservationVar> vars_;
  int version_ = 0;
  std::string source_;
};

}  // namespace russ

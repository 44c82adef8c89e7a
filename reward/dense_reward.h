// DenseArgumentReward — the paper's eq. 1–4, exactly:
//   r = -0.5                                  if the tool name is wrong (or nothing parseable was produced)
//   r = clip01(0.1 + 0.9 * s_args)            otherwise
//   s_args  = clip01(0.5 s_pres + 0.5 s_corr - 0.1 s_extra)
//   s_pres  = Σ_{k∈K} w_k 1[k ∈ Â] / Σ_{k∈K} w_k,   s_corr = Σ_{k∈K} w_k 1[â_k ≈ a_k] / Σ_{k∈K} w_k
//   s_extra = |Â \ A| / max(1, |Â|)
// K = the catalog's scored keys of the reference tool that the reference call contains (K ⊆ A).
// Edge cases (pinned by tests/reward): empty K gives s_pres = s_corr = 1 (nothing to get wrong); a string
// "10" never ≈ the number 10; exact match is deep JSON equality with numbers by value and key order ignored;
// numeric match is |â - a| <= tolerance (inclusive, with 1e-9 relative slack for float rounding); text
// match compares case-insensitively with whitespace collapsed.
#pragma once

#include <map>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "reward/catalog.h"
#include "reward/protocol.h"

namespace russ {

struct RewardBreakdown {
  double reward = -0.5;
  bool tool_match = false;
  // Present only when the tool matched (the argument terms are undefined otherwise).
  std::optional<double> s_pres, s_corr, s_extra, s_args;
  bool valid = false;           // the response parsed with status Ok (format and schema)
  std::string error;            // parse or schema problem, "" if valid
  std::map<std::string, bool> key_correct;  // per scored key: â_k ≈ a_k

  // {"reward", "tool_match", "s_pres", "s_corr", "s_extra", "valid", "error"} (+ "s_args", "keys").
  nlohmann::json to_json() const;
};

class DenseArgumentReward {
 public:
  explicit DenseArgumentReward(const ToolCatalog& catalog) : catalog_(&catalog) {}

  // Scores a parsed call against the reference. The reference must name a catalog tool (russ::Error if not).
  RewardBreakdown score_call(const ToolCall& reference, const ToolCall& predicted) const;
  // Parses raw model text and scores it; an unparseable response scores -0.5 and is invalid.
  RewardBreakdown score_text(const ToolCall& reference, const std::string& response) const;

  // â ≈ a for one key under the key's match rule.
  static bool values_match(const nlohmann::json& predicted, const nlohmann::json& reference, const ScoredKey& key);

 private:
  const ToolCatalog* catalog_;
};

}  // namespace russ

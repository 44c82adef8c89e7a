// Implementation of the dense argument reward (paper eq. 1–4).
#include "reward/dense_reward.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "common/json_util.h"
#include "common/text.h"

namespace russ {

using nlohmann::json;

static double clip01(double x) { return std::min(1.0, std::max(0.0, x)); }

json RewardBreakdown::to_json() const {
  auto opt = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
  json keys = json::object();
  for (const auto& kv : key_correct) keys[kv.first] = kv.second;
  return {{"reward", reward}, {"tool_match", tool_match}, {"s_pres", opt(s_pres)},   {"s_corr", opt(s_corr)},
          {"s_extra", opt(s_extra)}, {"s_args", opt(s_args)}, {"valid", valid}, {"error", error.empty() ? json(nullptr) : json(error)},
          {"keys", keys}};
}

bool DenseArgumentReward::values_match(const json& pred, const json& ref, const ScoredKey& key) {
  switch (key.match) {
    case MatchKind::Numeric: {
      if (!pred.is_number() || !ref.is_number()) return false;
      const double p = pred.get<double>(), r = ref.get<double>();
      if (!std::isfinite(p) || !std::isfinite(r)) return false;
      return std::fabs(p - r) <= key.tolerance + 1e-9 * std::max(1.0, std::fabs(r));
    }
    case MatchKind::Text:
      if (!pred.is_string() || !ref.is_string()) return json_equal(pred, ref);
      return text::lower(text::squash_spaces(pred.get<std::string>())) ==
             text::lower(text::squash_spaces(ref.get<std::string>()));
    case MatchKind::Exact:
      return json_equal(pred, ref);
  }
  return false;
}

RewardBreakdown DenseArgumentReward::score_call(const ToolCall& reference, const ToolCall& predicted) const {
  const ToolSpec& tool = catalog_->get(reference.name);
  RewardBreakdown b;
  b.valid = true;
  if (predicted.name != reference.name) {
    b.reward = -0.5;
    b.tool_match = false;
    return b;
  }
  b.tool_match = true;
  const json& A = reference.arguments;
  const json& P = predicted.arguments;

  double w_total = 0, w_pres = 0, w_corr = 0;
  for (const auto& k : tool.scoring) {
    if (!A.contains(k.key)) continue;  // K ⊆ A
    w_total += k.weight;
    const bool present = P.contains(k.key);
    const bool correct = present && values_match(P[k.key], A[k.key], k);
    if (present) w_pres += k.weight;
    if (correct) w_corr += k.weight;
    b.key_correct[k.key] = correct;
  }
  size_t extra = 0;
  for (auto it = P.begin(); it != P.end(); ++it)
    if (!A.contains(it.key())) ++extra;

  b.s_pres = w_total > 0 ? w_pres / w_total : 1.0;
  b.s_corr = w_total > 0 ? w_corr / w_total : 1.0;
  b.s_extra = static_cast<double>(extra) / static_cast<double>(std::max<size_t>(1, P.size()));
  b.s_args = clip01(0.5 * *b.s_pres + 0.5 * *b.s_corr - 0.1 * *b.s_extra);
  b.reward = clip01(0.1 + 0.9 * *b.s_args);
  return b;
}

RewardBreakdown DenseArgumentReward::score_text(const ToolCall& reference, const std::string& response) const {
  catalog_->get(reference.name);  // the reference must be a catalog tool
  const ParsedResponse parsed = parse_response(response, catalog_);
  RewardBreakdown b;
  if (!parsed.call) {
    b.reward = -0.5;
    b.valid = false;
    b.error = parsed.error;
    return b;
  }
  b = score_call(reference, *parsed.call);
  b.valid = parsed.valid();
  b.error = parsed.error;
  return b;
}

}  // namespace russ

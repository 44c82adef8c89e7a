// Evaluation metrics of the paper and their reporting: step-wise accuracy (tool right and every scored
// argument ≈ the reference), overall success rate (closed-loop episodes), structured-output validity, each
// with a Wilson 95% interval; per-guideline and per-tool breakdowns; a tool confusion matrix with NO_CALL
// and INVALID; latency p50/p95. Torch-free: any policy's results can be scored here.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "reward/catalog.h"
#include "reward/tool_call.h"

namespace russ {

struct Interval {
  double lo = 0, hi = 0;
};
// Wilson score interval for k successes out of n at z (the 97.5% normal quantile = 95% two-sided); n = 0 gives [0, 1].
Interval wilson_interval(size_t k, size_t n, double z = 1.959963984540054);

// Scoring of one response against the reference call of its step.
// Percentile bootstrap interval (95%) of sum(k) / sum(n) over clusters resampled with replacement — for
// step-wise accuracy the clusters are episodes, whose steps share a history and are not independent
// (research/eval_anchors.md §4.1). Deterministic for a seed; `resamples` draws; no clusters gives [0, 1].
Interval cluster_bootstrap_interval(const std::vector<std::pair<size_t, size_t>>& clusters_k_n, size_t resamples = 4000,
                                    uint64_t seed = 20261213);

struct StepResult {
  std::string guideline;
  std::string episode;
  size_t step = 0;
  std::string reference_tool;
  std::string predicted_tool;  // a tool name, "NO_CALL" (nothing parseable) or "INVALID" (parsed, but invalid)
  bool correct = false;        // tool matches and every scored argument ≈ reference
  bool valid = false;          // format and schema
  double reward = 0;           // dense reward, for reference
  double latency_s = 0;
  std::string response;        // raw text (kept for error analysis)
};
StepResult score_step(const ToolCatalog& catalog, const ToolCall& reference, const std::string& response);

struct EpisodeResult {
  std::string guideline;
  uint64_t seed = 0;
  bool success = false;
  size_t steps = 0;
  std::string failure;  // "" when successful
  bool visualized = false;                 // the target organ was visualised in the final sweep (part of success)
  std::vector<std::string> missing_steps;  // required guideline steps no valid call matched (part of success)
  std::vector<std::string> tools;  // the tool called at each step ("<unparsed>" where no call was parsed)
};

struct Rate {
  size_t k = 0, n = 0;
  double value() const { return n ? static_cast<double>(k) / static_cast<double>(n) : 0.0; }
  Interval ci() const { return wilson_interval(k, n); }
  nlohmann::json to_json() const;
};

struct EvalSummary {
  std::string split;
  Rate step_accuracy, validity, success;
  Rate visualized;  // diagnostic: closed-loop episodes whose final sweep shows the target, whatever the calls
  Interval step_accuracy_by_episode_ci{0, 1};  // cluster_bootstrap_interval over the step-wise episodes
  std::map<std::string, Rate> step_accuracy_by_guideline, success_by_guideline, step_accuracy_by_tool;
  // confusion[reference][predicted] counts; predicted includes NO_CALL and INVALID
  std::map<std::string, std::map<std::string, size_t>> confusion;
  double latency_p50_s = 0, latency_p95_s = 0;
  double mean_reward = 0;

  nlohmann::json to_json() const;  // eval.json: split, step_accuracy, success_rate, validity, n_steps, n_episodes, intervals, …
  std::string markdown() const;    // the headline table plus per-guideline rows
  std::string steps_csv(const std::vector<StepResult>& steps) const;
};

EvalSummary summarize(const std::string& split, const std::vector<StepResult>& steps, const std::vector<EpisodeResult>& episodes);

// Value at quantile q in [0, 1] (linear interpolation); 0 for an empty list.
double quantile(std::vector<double> v, double q);

}  // namespace russ

// Implementation of the evaluation metrics and their JSON / markdown / CSV forms.
#include "eval/metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>

#include "common/text.h"
#include "reward/dense_reward.h"
#include "reward/protocol.h"

namespace russ {

using nlohmann::json;

Interval wilson_interval(size_t k, size_t n, double z) {
  if (n == 0) return {0.0, 1.0};
  const double nn = static_cast<double>(n), p = static_cast<double>(k) / nn, z2 = z * z;
  const double denom = 1.0 + z2 / nn;
  const double centre = (p + z2 / (2 * nn)) / denom;
  const double half = z * std::sqrt(p * (1 - p) / nn + z2 / (4 * nn * nn)) / denom;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(pos));
  const size_t j = std::min(v.size() - 1, i + 1);
  return v[i] + (pos - static_cast<double>(i)) * (v[j] - v[i]);
}

StepResult score_step(const ToolCatalog& catalog, const ToolCall& reference, const std::string& response) {
  StepResult r;
  r.reference_tool = reference.name;
  r.response = response;
  const ParsedResponse p = parse_response(response, &catalog);
  r.valid = p.valid();
  const DenseArgumentReward reward(catalog);
  const RewardBreakdown b = reward.score_text(reference, response);
  r.reward = b.reward;
  if (!p.call) {
    r.predicted_tool = "NO_CALL";
    return r;
  }
  r.predicted_tool = p.status == ParseStatus::UnknownTool ? "INVALID" : p.call->name;
  r.correct = b.tool_match;
  for (const auto& kv : b.key_correct) r.correct = r.correct && kv.second;
  return r;
}

json Rate::to_json() const {
  const Interval c = ci();
  return {{"value", value()}, {"k", k}, {"n", n}, {"ci95", {c.lo, c.hi}}};
}

Interval cluster_bootstrap_interval(const std::vector<std::pair<size_t, size_t>>& clusters, size_t resamples, uint64_t seed) {
  if (clusters.empty() || resamples == 0) return {0, 1};
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<size_t> pick(0, clusters.size() - 1);
  std::vector<double> stats;
  stats.reserve(resamples);
  for (size_t b = 0; b < resamples; ++b) {
    size_t k = 0, n = 0;
    for (size_t i = 0; i < clusters.size(); ++i) {
      const auto& c = clusters[pick(rng)];
      k += c.first;
      n += c.second;
    }
    stats.push_back(n ? static_cast<double>(k) / static_cast<double>(n) : 0.0);
  }
  return {quantile(stats, 0.025), quantile(stats, 0.975)};
}

EvalSummary summarize(const std::string& split, const std::vector<StepResult>& steps, const std::vector<EpisodeResult>& episodes) {
  EvalSummary s;
  s.split = split;
  std::vector<double> lat;
  double reward_sum = 0;
  for (const auto& st : steps) {
    auto add = [&](Rate& r, bool ok) {
      ++r.n;
      r.k += ok;
    };
    add(s.step_accuracy, st.correct);
    add(s.validity, st.valid);
    add(s.step_accuracy_by_guideline[st.guideline], st.correct);
    add(s.step_accuracy_by_tool[st.reference_tool], st.correct);
    ++s.confusion[st.reference_tool][st.predicted_tool];
    lat.push_back(st.latency_s);
    reward_sum += st.reward;
  }
  std::map<std::string, std::pair<size_t, size_t>> by_episode;  // guideline/episode -> (correct, steps)
  for (const auto& st : steps) {
    auto& c = by_episode[st.guideline + "/" + st.episode];
    c.first += st.correct;
    ++c.second;
  }
  std::vector<std::pair<size_t, size_t>> clusters;
  for (const auto& kv : by_episode) clusters.push_back(kv.second);
  s.step_accuracy_by_episode_ci = cluster_bootstrap_interval(clusters);
  for (const auto& e : episodes) {
    ++s.success.n;
    s.success.k += e.success;
    ++s.visualized.n;
    s.visualized.k += e.visualized;
    ++s.success_by_guideline[e.guideline].n;
    s.success_by_guideline[e.guideline].k += e.success;
  }
  s.latency_p50_s = quantile(lat, 0.5);
  s.latency_p95_s = quantile(lat, 0.95);
  s.mean_reward = steps.empty() ? 0.0 : reward_sum / static_cast<double>(steps.size());
  return s;
}

json EvalSummary::to_json() const {
  auto rates = [](const std::map<std::string, Rate>& m) {
    json j = json::object();
    for (const auto& kv : m) j[kv.first] = kv.second.to_json();
    return j;
  };
  json conf = json::object();
  for (const auto& [ref, row] : confusion)
    for (const auto& [pred, n] : row) conf[ref][pred] = n;
  return {{"split", split},
          {"step_accuracy", step_accuracy.value()},
          {"success_rate", success.value()},
          {"validity", validity.value()},
          {"n_steps", step_accuracy.n},
          {"n_episodes", success.n},
          {"visualized_rate", visualized.value()},
          {"intervals", {{"step_accuracy", {step_accuracy.ci().lo, step_accuracy.ci().hi}},
                         {"success_rate", {success.ci().lo, success.ci().hi}},
                         {"validity", {validity.ci().lo, validity.ci().hi}},
                         {"visualized_rate", {visualized.ci().lo, visualized.ci().hi}},
                         {"method", "Wilson score, 95%"},
                         {"step_accuracy_by_episode", {step_accuracy_by_episode_ci.lo, step_accuracy_by_episode_ci.hi}},
                         {"step_accuracy_by_episode_method", "percentile bootstrap over episodes (steps of one episode share its history), 95%, 4000 resamples"}}},
          {"mean_reward", mean_reward},
          {"latency_s", {{"p50", latency_p50_s}, {"p95", latency_p95_s}}},
          {"by_guideline", {{"step_accuracy", rates(step_accuracy_by_guideline)}, {"success_rate", rates(success_by_guideline)}}},
          {"by_tool", {{"step_accuracy", rates(step_accuracy_by_tool)}}},
          {"confusion", conf}};
}

static std::string pct(const Rate& r) {
  char buf[96];
  const Interval c = r.ci();
  std::snprintf(buf, sizeof buf, "%.3f [%.3f, %.3f] (%zu/%zu)", r.value(), c.lo, c.hi, r.k, r.n);
  return buf;
}

std::string EvalSummary::markdown() const {
  std::string md = "| metric (" + split + ") | value [95% CI] (k/n) |\n|---|---|\n";
  md += "| step-wise accuracy | " + pct(step_accuracy) + " |\n";
  {
    char b[96];
    std::snprintf(b, sizeof b, "| step-wise accuracy, 95%% CI clustered by episode (bootstrap) | [%.3f, %.3f] |\n",
                  step_accuracy_by_episode_ci.lo, step_accuracy_by_episode_ci.hi);
    md += b;
  }
  md += "| overall success rate | " + pct(success) + " |\n";
  md += "| output validity | " + pct(validity) + " |\n";
  md += "| target visualised in the final sweep (diagnostic; success also needs every required step) | " + pct(visualized) + " |\n";
  char buf[128];
  std::snprintf(buf, sizeof buf, "| latency per step p50 / p95 | %.3f s / %.3f s |\n", latency_p50_s, latency_p95_s);
  md += buf;
  md += "\n| guideline | step accuracy | success rate |\n|---|---|---|\n";
  std::set<std::string> gs;
  for (const auto& kv : step_accuracy_by_guideline) gs.insert(kv.first);
  for (const auto& kv : success_by_guideline) gs.insert(kv.first);
  for (const auto& g : gs) {
    auto a = step_accuracy_by_guideline.find(g);
    auto b = success_by_guideline.find(g);
    md += "| " + g + " | " + (a == step_accuracy_by_guideline.end() ? "-" : pct(a->second)) + " | " +
          (b == success_by_guideline.end() ? "-" : pct(b->second)) + " |\n";
  }
  md += "\n| tool | step accuracy |\n|---|---|\n";
  for (const auto& kv : step_accuracy_by_tool) md += "| " + kv.first + " | " + pct(kv.second) + " |\n";
  return md;
}

static std::string csv_field(const std::string& s) {
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string EvalSummary::steps_csv(const std::vector<StepResult>& steps) const {
  std::string out = "guideline,episode,step,reference_tool,predicted_tool,correct,valid,reward,latency_s\n";
  for (const auto& s : steps) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.4f,%.4f", s.reward, s.latency_s);
    out += csv_field(s.guideline) + "," + csv_field(s.episode) + "," + std::to_string(s.step) + "," + csv_field(s.reference_tool) + "," +
           csv_field(s.predicted_tool) + "," + (s.correct ? "1" : "0") + "," + (s.valid ? "1" : "0") + "," + buf + "\n";
  }
  return out;
}

}  // namespace russ

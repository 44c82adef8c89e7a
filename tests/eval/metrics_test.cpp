// Tests of the evaluation metrics: Wilson intervals against reference values, step scoring classes,
// summary aggregation, and the report files (markdown, CSV, PNG plots).
#include <gtest/gtest.h>

#include <filesystem>

#include "common/files.h"
#include "eval/metrics.h"
#include "eval/plots.h"
#include "reward/protocol.h"

using namespace russ;
using nlohmann::json;

namespace {
const ToolCatalog& catalog() {
  static const ToolCatalog c = ToolCatalog::load(std::string(RUSS_DEFAULT_HANDBOOK) + "/tools.json");
  return c;
}
const ToolCall kRef{"execute_robot", {{"target", "trajectory"}, {"purpose", "scan"}, {"speed_mm_s", 10}, {"force_n", 8}}};
}  // namespace

TEST(Metrics, WilsonIntervalMatchesReferenceValues) {
  // reference: the Wilson formula in Python with z = norm.ppf(0.975), as statsmodels proportion_confint(method="wilson")
  const Interval a = wilson_interval(8, 10);
  EXPECT_NEAR(a.lo, 0.4901625, 1e-6);
  EXPECT_NEAR(a.hi, 0.9433178, 1e-6);
  const Interval b = wilson_interval(0, 20);
  EXPECT_NEAR(b.lo, 0.0, 1e-12);
  EXPECT_NEAR(b.hi, 0.1611251, 1e-6);
  const Interval c = wilson_interval(20, 20);
  EXPECT_NEAR(c.lo, 0.8388749, 1e-6);
  EXPECT_NEAR(c.hi, 1.0, 1e-12);
  const Interval e = wilson_interval(0, 0);
  EXPECT_EQ(e.lo, 0.0);
  EXPECT_EQ(e.hi, 1.0);
}

TEST(Metrics, StepScoringDistinguishesCorrectWrongInvalidAndNoCall) {
  EXPECT_TRUE(score_step(catalog(), kRef, render_response("x", kRef)).correct);
  ToolCall off = kRef;
  off.arguments["force_n"] = 12;
  const StepResult w = score_step(catalog(), kRef, render_response("x", off));
  EXPECT_FALSE(w.correct);
  EXPECT_TRUE(w.valid);
  EXPECT_EQ(w.predicted_tool, "execute_robot");
  ToolCall close = kRef;
  close.arguments["speed_mm_s"] = 11.5;  // within ±2
  EXPECT_TRUE(score_step(catalog(), kRef, render_response("x", close)).correct);
  const StepResult u = score_step(catalog(), kRef, render_response("x", ToolCall{"teleport", json::object()}));
  EXPECT_EQ(u.predicted_tool, "INVALID");
  EXPECT_FALSE(u.valid);
  const StepResult n = score_step(catalog(), kRef, "no idea");
  EXPECT_EQ(n.predicted_tool, "NO_CALL");
  EXPECT_DOUBLE_EQ(n.reward, -0.5);
}

TEST(Metrics, SummaryAggregatesRatesBreakdownsConfusionAndLatency) {
  std::vector<StepResult> steps;
  for (int i = 0; i < 10; ++i) {
    StepResult s = score_step(catalog(), kRef, i < 7 ? render_response("x", kRef) : "garbage");
    s.guideline = i < 5 ? "a" : "b";
    s.latency_s = 0.1 * (i + 1);
    steps.push_back(s);
  }
  std::vector<EpisodeResult> eps = {{"a", 1, true, 5, ""}, {"a", 2, false, 9, "step limit"}, {"b", 1, true, 4, ""}};
  const EvalSummary s = summarize("heldout", steps, eps);
  EXPECT_EQ(s.step_accuracy.k, 7u);
  EXPECT_EQ(s.step_accuracy.n, 10u);
  EXPECT_EQ(s.success.k, 2u);
  EXPECT_EQ(s.success_by_guideline.at("a").k, 1u);
  EXPECT_EQ(s.step_accuracy_by_guideline.at("b").k, 2u);
  EXPECT_EQ(s.confusion.at("execute_robot").at("NO_CALL"), 3u);
  EXPECT_NEAR(s.latency_p50_s, 0.55, 1e-9);
  EXPECT_NEAR(s.latency_p95_s, 0.955, 1e-9);
  const json j = s.to_json();
  for (const char* k : {"split", "step_accuracy", "success_rate", "validity", "n_steps", "n_episodes", "intervals"}) EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_NEAR(j["success_rate"].get<double>(), 2.0 / 3.0, 1e-12);
  EXPECT_NE(s.markdown().find("| step-wise accuracy | 0.700"), std::string::npos) << s.markdown();
  const std::string csv = s.steps_csv(steps);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 11);
}

TEST(Plots, WritesPngFilesForChartsConfusionAndMetricsJsonl) {
  const auto dir = std::filesystem::temp_directory_path() / "russ_plots_test";
  std::filesystem::remove_all(dir);
  write_line_chart((dir / "line.png").string(), "loss", "step", {{"train", {0, 1, 2, 3}, {2.0, 1.5, 1.2, 1.1}}, {"val", {0, 3}, {2.1, 1.3}}});
  write_confusion_png((dir / "conf.png").string(), "confusion", {{"finish", {{"finish", 5}, {"NO_CALL", 1}}}, {"plan_trajectory", {{"plan_trajectory", 3}, {"finish", 2}}}});
  write_file_atomic((dir / "m.jsonl").string(), "{\"step\": 1, \"loss\": 2.0}\n{\"step\": 2, \"loss\": 1.5, \"lr\": 0.001}\n");
  const auto written = plot_metrics_jsonl((dir / "m.jsonl").string(), dir.string(), {"loss", "lr", "missing"}, "sft_");
  EXPECT_EQ(written.size(), 2u);
  for (const char* f : {"line.png", "conf.png", "sft_loss.png", "sft_lr.png"}) {
    const std::string data = read_file((dir / f).string());
    EXPECT_GT(data.size(), 1000u) << f;
    EXPECT_EQ(data.substr(1, 3), "PNG") << f;
  }
  write_file_atomic((dir / "bad.jsonl").string(), "{\"step\": 1}\nnot json\n");
  try {
    plot_metrics_jsonl((dir / "bad.jsonl").string(), dir.string(), {"loss"}, "x_");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.where().line, 2);
  }
}

TEST(Metrics, EpisodeClusteredIntervalIsWiderWhenStepsOfAnEpisodeAgree) {
  // 20 episodes of 10 steps, 100 of 200 correct either way: spread evenly (5 per episode) the clustered interval
  // is narrow; all-or-nothing episodes (10 right, 10 wrong) carry the information of 20 items, not 200.
  std::vector<std::pair<size_t, size_t>> even(20, {5, 10}), lumped;
  for (int i = 0; i < 20; ++i) lumped.push_back({i % 2 ? 10u : 0u, 10u});
  const Interval a = cluster_bootstrap_interval(even), b = cluster_bootstrap_interval(lumped);
  EXPECT_NEAR(a.lo, 0.5, 1e-12);
  EXPECT_NEAR(a.hi, 0.5, 1e-12);
  EXPECT_LT(b.lo, 0.35);
  EXPECT_GT(b.hi, 0.65);
  EXPECT_GT(b.lo, 0.15);  // about the Wilson interval of 10/20: [0.30, 0.70]
  const Interval again = cluster_bootstrap_interval(lumped);
  EXPECT_EQ(b.lo, again.lo);
  EXPECT_EQ(b.hi, again.hi);
  const Interval none = cluster_bootstrap_interval({});
  EXPECT_EQ(none.lo, 0.0);
  EXPECT_EQ(none.hi, 1.0);
}

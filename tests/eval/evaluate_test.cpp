// Grader self-test: the expert as the policy scores 1.0 on step-wise accuracy and validity on held-out
// guidelines, and its closed-loop success equals the simulator's own expert scans; a policy that never calls a
// tool scores 0 with every prediction NO_CALL.
#include <gtest/gtest.h>

#include "eval/evaluate.h"
#include "runtime/expert.h"
#include "runtime/scan.h"

namespace russ {
namespace {

const Handbook& handbook() {
  static const Handbook hb = Handbook::load(RUSS_DEFAULT_HANDBOOK);
  return hb;
}

EvalOptions small_options() {
  EvalOptions o;
  o.guidelines = {handbook().split("heldout").at(0)->id};
  o.step_seeds = 1;
  o.success_seeds = 2;
  return o;
}

TEST(Evaluate, ExpertAsThePolicyScoresOneOnStepAccuracyAndValidity) {
  rt::ExpertPolicy expert;
  const EvalRun run = evaluate_policy(handbook(), expert, small_options());
  ASSERT_GT(run.summary.step_accuracy.n, 3u);
  EXPECT_EQ(run.summary.step_accuracy.k, run.summary.step_accuracy.n);
  EXPECT_EQ(run.summary.validity.k, run.summary.validity.n);
  for (const auto& s : run.steps) EXPECT_EQ(s.predicted_tool, s.reference_tool);
  // Closed loop: exactly what the expert scans themselves give on those seeds.
  ASSERT_EQ(run.episodes.size(), 2u);
  const Guideline& g = handbook().get(small_options().guidelines[0]);
  for (const auto& e : run.episodes)
    EXPECT_EQ(e.success, rt::run_sim_scan(handbook(), g, e.seed).success.success) << e.seed;
  const nlohmann::json j = run.summary.to_json();
  for (const char* k : {"split", "step_accuracy", "success_rate", "validity", "n_steps", "n_episodes"}) EXPECT_TRUE(j.contains(k)) << k;
}

class SilentPolicy : public rt::Policy {
 public:
  std::string name() const override { return "silent"; }
  std::string respond(const rt::History&) override { return "I would rather not."; }
};

TEST(Evaluate, APolicyThatNeverCallsScoresZero) {
  SilentPolicy p;
  EvalOptions o = small_options();
  o.success_seeds = 1;
  const EvalRun run = evaluate_policy(handbook(), p, o);
  ASSERT_GT(run.summary.step_accuracy.n, 0u);
  EXPECT_EQ(run.summary.step_accuracy.k, 0u);
  EXPECT_EQ(run.summary.validity.k, 0u);
  EXPECT_EQ(run.summary.success.k, 0u);
  for (const auto& s : run.steps) EXPECT_EQ(s.predicted_tool, "NO_CALL");
}

}  // namespace
}  // namespace russ

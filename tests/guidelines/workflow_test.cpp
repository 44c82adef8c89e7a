// Tests of the guideline workflow state machine (when/then/goto/max semantics) on the kidney guideline.
#include <gtest/gtest.h>

#include <random>

#include "guidelines/handbook.h"
#include "guidelines/workflow.h"

using namespace russ;
using nlohmann::json;

namespace {
const Guideline& kidney() {
  static const Handbook hb = Handbook::load(RUSS_DEFAULT_HANDBOOK);
  return hb.get("kidney_right_flank");
}
std::string id(const Guideline& g, const StepDecision& d) { return d.step < 0 ? "<end>" : g.steps[static_cast<size_t>(d.step)].id; }
}  // namespace

TEST(Workflow, HappyPathSkipsConditionalStepsAndEndsWithSuccess) {
  const Guideline& g = kidney();
  GuidelineWorkflow w(g);
  ObservationVars v;
  std::vector<std::string> path{id(g, w.start(v))};
  auto step = [&](ObservationVars update) {
    for (auto& kv : update) v[kv.first] = kv.second;
    path.push_back(id(g, w.advance(v)));
  };
  step({{"captured_views", 3}});                                   // capture -> plan
  step({{"planned", true}});                                       // plan -> sweep
  step({{"patient_moved", false}, {"frames", 40}});                // sweep -> (still skipped) contact
  step({{"contact", "good"}, {"contact_adjusted", false}});        // contact -> refine
  step({{"organ_visible", true}, {"trajectory_refined", false}});  // refine -> (reposition skipped) done
  step({});                                                        // done is terminal
  EXPECT_EQ(path, (std::vector<std::string>{"capture", "plan", "sweep", "contact", "refine", "done", "<end>"}));
  EXPECT_TRUE(w.finished());
}

TEST(Workflow, ContactRetryLoopsBackUntilMaxThenContinues) {
  const Guideline& g = kidney();
  GuidelineWorkflow w(g);
  ObservationVars v{{"patient_moved", false}};
  w.start(v);
  w.advance(v);  // -> plan
  w.advance(v);  // -> sweep
  EXPECT_EQ(id(g, w.advance(v)), "contact");
  v["contact_adjusted"] = true;
  for (int attempt = 1; attempt <= 3; ++attempt) {
    const StepDecision back = w.advance(v);  // contact -> sweep (jump)
    EXPECT_EQ(id(g, back), "sweep");
    EXPECT_TRUE(back.via_jump);
    EXPECT_EQ(back.jump_count, attempt);
    EXPECT_EQ(back.jump_max, 3);
    const StepDecision c = w.advance(v);  // sweep -> still skipped -> contact
    EXPECT_EQ(id(g, c), "contact");
    ASSERT_EQ(c.skipped.size(), 1u);
    EXPECT_EQ(g.steps[static_cast<size_t>(c.skipped[0])].id, "still");
  }
  const StepDecision after = w.advance(v);  // max reached: falls through to refine
  EXPECT_EQ(id(g, after), "refine");
  EXPECT_TRUE(after.jump_exhausted);
  EXPECT_EQ(w.visits()[static_cast<size_t>(g.step_index("sweep"))], 4);
}

TEST(Workflow, NotVisibleRepositionsThenGivesUpAfterOneRestart) {
  const Guideline& g = kidney();
  GuidelineWorkflow w(g);
  ObservationVars v{{"patient_moved", false}, {"contact_adjusted", false}, {"trajectory_refined", false}, {"organ_visible", false}};
  w.start(v);
  for (int i = 0; i < 4; ++i) w.advance(v);  // capture plan sweep contact -> refine
  EXPECT_EQ(id(g, StepDecision{w.current()}), "refine");
  EXPECT_EQ(id(g, w.advance(v)), "reposition");
  EXPECT_EQ(id(g, w.advance(v)), "capture");
  for (int i = 0; i < 4; ++i) w.advance(v);
  EXPECT_EQ(id(g, w.advance(v)), "reposition");
  const StepDecision end = w.advance(v);  // restart used up; done skipped (not visible)
  EXPECT_EQ(id(g, end), "give_up");
  EXPECT_TRUE(end.jump_exhausted);
  EXPECT_EQ(id(g, w.advance(v)), "<end>");
}

// Kidney: capture, plan, then the sweep loop with still ×2, contact ×3 and refine ×2 jumps back to the sweep,
// and one restart from the capture. Longest walk (by hand): 2 + still passes 2×2 + contact passes 3×3 +
// refine passes 2×4 + sweep…reposition 5 + capture, plan 2 + sweep…reposition, done 6 = 36.
TEST(Workflow, WorstCaseStepsIsTheLongestWalkTheAnnotationsAllow) {
  const Guideline& g = kidney();
  EXPECT_EQ(worst_case_steps(g), 36);
  // No walk with any observations gets longer: random variable assignments at every step.
  std::mt19937 rng(7);
  int longest = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    GuidelineWorkflow w(g);
    auto coin = [&] { return json(std::uniform_int_distribution<int>(0, 1)(rng) == 1); };
    auto vars = [&] {
      return ObservationVars{{"patient_moved", coin()}, {"contact_adjusted", coin()}, {"trajectory_refined", coin()},
                             {"organ_visible", coin()}};
    };
    int steps = w.start(vars()).step >= 0 ? 1 : 0;
    while (w.advance(vars()).step >= 0) ++steps;
    longest = std::max(longest, steps);
    ASSERT_LE(steps, worst_case_steps(g));
  }
  EXPECT_GE(longest, 20);  // the random walks do reach long loops
}

// Tests of the expert rationale writer: step-specific, states the deciding observation and the values, varies.
#include <gtest/gtest.h>

#include <set>

#include "datasets/rationale.h"
#include "guidelines/handbook.h"
#include "reward/protocol.h"

using namespace russ;
using nlohmann::json;

namespace {
const Handbook& hb() {
  static const Handbook h = Handbook::load(RUSS_DEFAULT_HANDBOOK);
  return h;
}
}  // namespace

TEST(Rationale, JumpBackNamesTheReasonAndTheAttempt) {
  const Guideline& g = hb().get("kidney_right_flank");
  GuidelineWorkflow w(g);
  ObservationVars v{{"patient_moved", false}};
  w.start(v);
  w.advance(v);
  w.advance(v);
  w.advance(v);  // at contact
  v["contact_adjusted"] = true;
  v["contact"] = "poor";
  const StepDecision d = w.advance(v);  // back to sweep
  std::mt19937 rng(1);
  const std::string r = write_rationale({&g, d, g.steps[static_cast<size_t>(d.step)].call, &v, "adjust_contact"}, rng);
  EXPECT_NE(r.find("the contact had to be adjusted"), std::string::npos) << r;
  EXPECT_NE(r.find("repeat 1 of 3"), std::string::npos) << r;
  EXPECT_NE(r.find("speed_mm_s 10"), std::string::npos) << r;
  EXPECT_NE(r.find("force_n 8"), std::string::npos) << r;
  EXPECT_NO_THROW(render_response(r, g.steps[static_cast<size_t>(d.step)].call)) << "no protocol tags inside";
}

TEST(Rationale, SkippedStepsAreExplained) {
  const Guideline& g = hb().get("kidney_right_flank");
  GuidelineWorkflow w(g);
  ObservationVars v{{"patient_moved", false}};
  w.start(v);
  w.advance(v);
  w.advance(v);
  const StepDecision d = w.advance(v);  // sweep -> skips still -> contact
  std::mt19937 rng(2);
  const std::string r = write_rationale({&g, d, g.steps[static_cast<size_t>(d.step)].call, &v, "execute_robot"}, rng);
  EXPECT_NE(r.find("Step 4"), std::string::npos) << r;
  EXPECT_NE(r.find("the patient kept still"), std::string::npos) << r;
  EXPECT_NE(r.find("0.55"), std::string::npos) << r;
}

TEST(Rationale, PhrasingVariesAcrossSeedsButIsDeterministic) {
  const Guideline& g = hb().get("kidney_right_flank");
  GuidelineWorkflow w(g);
  ObservationVars v;
  const StepDecision d = w.start(v);
  std::set<std::string> seen;
  for (unsigned s = 0; s < 20; ++s) {
    std::mt19937 a(s), b(s);
    const std::string ra = write_rationale({&g, d, g.steps[0].call, &v, ""}, a);
    EXPECT_EQ(ra, write_rationale({&g, d, g.steps[0].call, &v, ""}, b));
    seen.insert(ra);
  }
  EXPECT_GE(seen.size(), 4u);
}

TEST(Rationale, EveryStepOfEveryTrainingGuidelineGetsARationale) {
  for (const Guideline* g : hb().split("all")) {
    for (size_t i = 0; i < g->steps.size(); ++i) {
      StepDecision d;
      d.step = static_cast<int>(i);
      const ObservationVars v;
      std::mt19937 rng(static_cast<unsigned>(i));
      const std::string r = write_rationale({g, d, g->steps[i].call, &v, i ? "x" : ""}, rng);
      EXPECT_GT(r.size(), 20u) << g->id << " step " << i;
      EXPECT_EQ(r.find('?'), std::string::npos) << g->id << " step " << i << ": " << r;
    }
  }
}

TEST(Rationale, ValuesAreListedInTheCatalogsRequiredOrderWhenItHasOne) {
  // The refinement step states the off-centre tolerance before the largest shift, and so does the catalog's
  // "required" list; alphabetically max_shift_mm would come first and a model copying the step's first
  // distance into the first key would swap them.
  const Guideline& g = hb().get("aorta_abdominal");
  size_t refine = 0, plan = 0;
  for (size_t i = 0; i < g.steps.size(); ++i) {
    if (g.steps[i].id == "refine") refine = i;
    if (g.steps[i].id == "plan") plan = i;
  }
  ASSERT_GT(refine, 0u);
  ASSERT_GT(plan, 0u);
  const ObservationVars v;
  for (size_t i : {refine, plan}) {
    StepDecision d;
    d.step = static_cast<int>(i);
    const ToolCall& call = g.steps[i].call;
    std::mt19937 a(3), b(3);
    const std::string ordered = write_rationale({&g, d, call, &v, "x", &hb().catalog}, a);
    const std::string plain = write_rationale({&g, d, call, &v, "x"}, b);
    const auto& required = hb().catalog.get(call.name).parameters.required;
    ASSERT_GE(required.size(), 2u);
    size_t last = 0;
    for (const auto& key : required) {
      const size_t at = ordered.find(key + " ");
      ASSERT_NE(at, std::string::npos) << key << " in " << ordered;
      EXPECT_GE(at, last) << key << " out of the catalog's order: " << ordered;
      last = at;
    }
    // without a catalog the keys stay alphabetical (the synthetic base corpus and earlier traces read so)
    EXPECT_LT(plain.find(call.name == "refine_trajectory" ? "max_shift_mm " : "end "),
              plain.find(call.name == "refine_trajectory" ? "tolerance_mm " : "start "))
        << plain;
    EXPECT_NE(ordered, plain);
  }
}

TEST(Rationale, TheExpertWritesItsTracesInTheCatalogsOrder) {
  const Guideline& g = hb().get("aorta_abdominal");
  size_t refine = 0;
  for (size_t i = 0; i < g.steps.size(); ++i)
    if (g.steps[i].id == "refine") refine = i;
  ASSERT_GT(refine, 0u);
  // replaying to the refinement step: capture, plan, the optional voice steps, sweep, contact checked good
  rt::History h;
  GuidelineWorkflow w(g);
  ObservationVars v{{"patient_moved", false}, {"contact", "good"}, {"contact_adjusted", false}};
  StepDecision d = w.start(v);
  while (d.step >= 0 && static_cast<size_t>(d.step) != refine) {
    rt::StepRecord rec;
    rec.call = g.steps[static_cast<size_t>(d.step)].call;
    rec.result = json{{"status", "ok"}, {"observes", json(v)}};
    h.steps.push_back(rec);
    d = w.advance(v);
  }
  ASSERT_EQ(static_cast<size_t>(d.step), refine);
  const std::string r = WorkflowRationale(7, &hb().catalog).write(g, d.step, h);
  EXPECT_LT(r.find("tolerance_mm "), r.find("max_shift_mm ")) << r;
}

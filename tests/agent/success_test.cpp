// Success criterion, required steps: a conditional step is required when its condition holds at the moment the
// guideline's workflow reaches it (not on the episode's final observations), a step done early counts, and each
// round of a `then` loop needs its own calls. Episodes are written by hand: calls and the observations they made.
#include <gtest/gtest.h>

#include "common/source_map.h"
#include "agent/success.h"
#include "tests/support/handbook.h"

using namespace russ;
using namespace russ::rt;
using nlohmann::json;

namespace {
const Handbook& handbook() { return russ::testing::default_handbook(); }

// capture → reassure (optional) → sweep → refine → reposition (only when the organ is not visible; then back to capture, once) →
// done (when visible) → give_up.
const Guideline& flip_guideline() {
  static const Guideline g = [] {
    const std::string text = R"(id: flip_test
split: train
title: Test bladder sweep with a reposition branch
organ: bladder
side: midline
patient_position: supine
queries: [scan the bladder, image the urinary bladder, bladder ultrasound please]
steps:
  - id: capture
    text: Move to the overview pose (rgbd_overview) at 30 mm/s.
    call: {tool: execute_robot, arguments: {target: pose, pose: rgbd_overview, purpose: rgbd_capture, speed_mm_s: 30}}
  - id: reassure
    optional: true
    text: Optionally ask the patient to keep still (hold_still).
    call: {tool: voice_guidance, arguments: {instruction: hold_still, message: "Please keep still."}}
  - id: sweep
    text: Sweep at 15 mm/s with 6 N.
    call: {tool: execute_robot, arguments: {target: trajectory, purpose: scan, speed_mm_s: 15, force_n: 6}}
  - id: refine
    text: Segment the bladder; if it lies more than 12 mm off centre shift the trajectory by at most 30 mm.
    call: {tool: refine_trajectory, arguments: {organ: bladder, tolerance_mm: 12, max_shift_mm: 30}}
  - id: reposition
    when: organ_visible == false
    text: If the bladder is not visible, ask the patient to turn onto the left side (turn_left) and start again.
    call: {tool: voice_guidance, arguments: {instruction: turn_left, message: "Please roll onto your left side."}}
    then: {goto: capture, max: 1}
  - id: done
    when: organ_visible == true
    text: Finish with success.
    call: {tool: finish, arguments: {status: success}}
  - id: give_up
    text: Otherwise finish as failed.
    call: {tool: finish, arguments: {status: failed}}
)";
    std::vector<Diagnostic> diags;
    std::optional<Guideline> parsed = parse_guideline(parse_yaml_document(text, "flip_test.yaml"), handbook().catalog, diags);
    std::string all;
    for (const Diagnostic& d : diags) all += d.str() + "\n";
    if (!parsed || !diags.empty()) ADD_FAILURE() << all;
    return parsed ? *parsed : Guideline{};
  }();
  return g;
}

// One valid, executed call of step `id` (its reference call) that reported `observes`.
StepRecord did(const std::string& id, const json& observes = json::object()) {
  const Guideline& g = flip_guideline();
  StepRecord r;
  r.call = g.steps.at(size_t(g.step_index(id))).call;
  r.valid = true;
  r.result = {{"status", "ok"}, {"tool", r.call->name}, {"observes", observes}};
  return r;
}

Episode episode(std::vector<StepRecord> steps) {
  Episode ep;
  for (size_t i = 0; i < steps.size(); ++i) steps[i].step = int(i);
  ep.history.steps = std::move(steps);
  ep.end = EpisodeEnd::Finished;
  ep.finish_status = "success";
  return ep;
}

std::vector<std::string> missing(const Episode& ep) {
  return missing_required_steps(flip_guideline(), ep, handbook().catalog);
}
using Ids = std::vector<std::string>;
}  // namespace

TEST(RequiredSteps, AConditionThatHeldWhenTheWorkflowReachedTheStepMakesItRequiredEvenIfFalseAtTheEnd) {
  // The refinement found no bladder, so the guideline asks to reposition; the policy swept again instead and the
  // bladder showed — the final observations say visible, but the reposition step was due and never done.
  const Episode ep = episode({did("capture"), did("sweep"), did("refine", {{"organ_visible", false}}), did("sweep"),
                              did("refine", {{"organ_visible", true}}), did("done")});
  EXPECT_EQ(missing(ep), Ids{"reposition"});
}

TEST(RequiredSteps, AConditionThatBecameTrueOnlyAfterTheStepWasPassedDoesNotDemandIt) {
  // The bladder was visible when the workflow reached the reposition step (skipped); a later refinement that lost
  // it does not make the reposition step required after the fact.
  const Episode ep = episode({did("capture"), did("sweep"), did("refine", {{"organ_visible", true}}),
                              did("refine", {{"organ_visible", false}}), did("done")});
  EXPECT_EQ(missing(ep), Ids{});
}

TEST(RequiredSteps, TheBranchTakenInFullLeavesNothingMissingAndEachLoopRoundNeedsItsOwnCalls) {
  const Episode full = episode({did("capture"), did("sweep"), did("refine", {{"organ_visible", false}}), did("reposition"),
                                did("capture"), did("sweep"), did("refine", {{"organ_visible", true}}), did("done")});
  EXPECT_EQ(missing(full), Ids{});
  // The reposition's jump back to capture needs a second capture and sweep: the first round's calls are used up.
  const Episode short_loop = episode({did("capture"), did("sweep"), did("refine", {{"organ_visible", false}}),
                                      did("reposition"), did("refine", {{"organ_visible", true}}), did("done")});
  EXPECT_EQ(missing(short_loop), (Ids{"capture", "sweep", "refine"}));
}

TEST(RequiredSteps, AnOptionalStepMayBeDoneOrLeftOut) {
  // Every episode above leaves the optional reassurance out; doing it (before or after the sweep) is fine too.
  EXPECT_EQ(missing(episode({did("capture"), did("reassure"), did("sweep"), did("refine", {{"organ_visible", true}}),
                             did("done")})),
            Ids{});
  EXPECT_EQ(missing(episode({did("capture"), did("sweep"), did("reassure"), did("refine", {{"organ_visible", true}}),
                             did("done")})),
            Ids{});
}

TEST(RequiredSteps, AStepDoneEarlyCountsAndCallsThatMatchNoStepAreIgnored) {
  // Sweeping before the capture (out of order) still does the sweep; an invalid call and a wrong-argument call
  // match nothing and change nothing.
  StepRecord invalid = did("refine");
  invalid.valid = false;
  StepRecord wrong = did("refine");
  wrong.call->arguments["organ"] = "liver";
  const Episode ep = episode({did("sweep"), invalid, did("capture"), wrong, did("refine", {{"organ_visible", true}}), did("done")});
  EXPECT_EQ(missing(ep), Ids{});
  // Without the refinement the walk stops there: it and nothing conditional after it are missing.
  const Episode no_refine = episode({did("capture"), did("sweep"), wrong, did("done")});
  EXPECT_EQ(missing(no_refine), Ids{"refine"});
}

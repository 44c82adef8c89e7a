// GuidelineWorkflow — the annotation semantics of guidelines/handbook/README.md as a state machine: given
// the latest observation variables it says which step comes next, which steps were skipped and why, and
// whether a `then` jump was taken. The expert policy, the dataset's rationales and the evaluation's step
// bookkeeping all walk guidelines through this one implementation.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "guidelines/guideline.h"

namespace russ {

using ObservationVars = std::map<std::string, nlohmann::json>;

// Why the workflow arrived at a step.
struct StepDecision {
  int step = -1;                 // index into Guideline::steps; -1 = the workflow is over
  std::vector<int> skipped;      // steps passed over because their `when` was false
  bool via_jump = false;         // reached through the previous step's `then`
  int jump_from = -1;            // the step whose `then` jumped here
  int jump_count = 0;            // how many times that jump has now been taken (1-based)
  int jump_max = 0;              // its `max`
  bool jump_exhausted = false;   // the previous step's jump condition held but its max was reached
};

class GuidelineWorkflow {
 public:
  explicit GuidelineWorkflow(const Guideline& g);

  // The first step to perform, given the variables known at the start (usually none).
  StepDecision start(const ObservationVars& vars);
  // After the current step's call ran and `vars` holds the updated observation variables: the next step.
  StepDecision advance(const ObservationVars& vars);
  // Leave the current step without performing it (an optional step nobody did): the next step, no `then`.
  StepDecision pass_over(const ObservationVars& vars);

  const Guideline& guideline() const { return *g_; }
  int current() const { return current_; }
  bool finished() const { return current_ < 0; }
  // Times each step has been performed so far.
  const std::vector<int>& visits() const { return visits_; }

 private:
  StepDecision settle(int from, const ObservationVars& vars, StepDecision d);

  const Guideline* g_;
  int current_ = -1;
  std::vector<int> jumps_taken_;  // per step with `then`
  std::vector<int> visits_;
};

// The most steps any walk of the annotations can take (each performed step counts once, terminal included):
// the longest path over (step, jumps taken per step) when every `when` may hold or not and every conditional
// `then` may fire or not up to its `max`. An episode limit at least this large never cuts off a policy that
// follows the guideline (the expert's step limit defaults to it).
int worst_case_steps(const Guideline& g);

}  // namespace russ

// Implementation of the guideline workflow state machine.
#include "guidelines/workflow.h"

namespace russ {

GuidelineWorkflow::GuidelineWorkflow(const Guideline& g)
    : g_(&g), jumps_taken_(g.steps.size(), 0), visits_(g.steps.size(), 0) {}

StepDecision GuidelineWorkflow::settle(int from, const ObservationVars& vars, StepDecision d) {
  int i = from;
  const int n = static_cast<int>(g_->steps.size());
  while (i >= 0 && i < n) {
    const GuidelineStep& s = g_->steps[static_cast<size_t>(i)];
    if (!s.when || s.when->eval(vars)) break;
    d.skipped.push_back(i);
    ++i;
  }
  current_ = (i >= 0 && i < n) ? i : -1;
  d.step = current_;
  if (current_ >= 0) ++visits_[static_cast<size_t>(current_)];
  return d;
}

StepDecision GuidelineWorkflow::start(const ObservationVars& vars) {
  std::fill(jumps_taken_.begin(), jumps_taken_.end(), 0);
  std::fill(visits_.begin(), visits_.end(), 0);
  return settle(0, vars, StepDecision{});
}

StepDecision GuidelineWorkflow::advance(const ObservationVars& vars) {
  StepDecision d;
  if (current_ < 0) return d;
  const GuidelineStep& s = g_->steps[static_cast<size_t>(current_)];
  if (s.terminal) {  // the workflow is over
    current_ = -1;
    return d;
  }
  if (s.then && (!s.then->when || s.then->when->eval(vars))) {
    int& taken = jumps_taken_[static_cast<size_t>(current_)];
    if (taken < s.then->max) {
      ++taken;
      d.via_jump = true;
      d.jump_from = current_;
      d.jump_count = taken;
      d.jump_max = s.then->max;
      return settle(g_->step_index(s.then->step), vars, d);
    }
    d.jump_exhausted = true;
    d.jump_from = current_;
    d.jump_max = s.then->max;
    d.jump_count = taken;
  }
  return settle(current_ + 1, vars, d);
}

}  // namespace russ

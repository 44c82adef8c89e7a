// Implementation of the guideline workflow state machine.
#include "guidelines/workflow.h"

#include <algorithm>
#include <map>
#include <utility>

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

StepDecision GuidelineWorkflow::pass_over(const ObservationVars& vars) {
  if (current_ < 0) return StepDecision{};
  return settle(current_ + 1, vars, StepDecision{});
}

namespace {

// Longest walk from arriving at step `i` (before its `when` is checked) with `jumps` taken so far. The state
// strictly grows (the index moves forward or a jump count rises), so the recursion terminates.
int longest_walk(const Guideline& g, int i, std::vector<int>& jumps, std::map<std::pair<int, std::vector<int>>, int>& memo) {
  const int n = static_cast<int>(g.steps.size());
  if (i < 0 || i >= n) return 0;
  const auto key = std::make_pair(i, jumps);
  if (auto it = memo.find(key); it != memo.end()) return it->second;
  const GuidelineStep& s = g.steps[static_cast<size_t>(i)];
  int best = 0;
  if (s.when) best = longest_walk(g, i + 1, jumps, memo);  // skipped
  int performed = 1;
  if (!s.terminal) {
    const bool can_jump = s.then && jumps[static_cast<size_t>(i)] < s.then->max;
    const bool must_jump = can_jump && !s.then->when;
    int after = must_jump ? 0 : longest_walk(g, i + 1, jumps, memo);
    if (can_jump) {
      ++jumps[static_cast<size_t>(i)];
      after = std::max(after, longest_walk(g, g.step_index(s.then->step), jumps, memo));
      --jumps[static_cast<size_t>(i)];
    }
    performed += after;
  }
  best = std::max(best, performed);
  memo[key] = best;
  return best;
}

}  // namespace

int worst_case_steps(const Guideline& g) {
  std::vector<int> jumps(g.steps.size(), 0);
  std::map<std::pair<int, std::vector<int>>, int> memo;
  return longest_walk(g, 0, jumps, memo);
}

}  // namespace russ

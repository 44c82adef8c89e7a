// Ground-truth success check of a simulated examination (see success.h).
#include "agent/success.h"

#include <algorithm>
#include <optional>

#include "guidelines/workflow.h"
#include "reward/dense_reward.h"
#include "sim/anatomy.h"

namespace russ::rt {

nlohmann::json SuccessReport::to_json() const {
  return {{"success", success}, {"visualized", visualized}, {"required_done", required_done}, {"finished", finished},
          {"best_visible_mm2", best_visible_mm2}, {"best_fraction", best_fraction}, {"best_section_mm2", best_section_mm2}, {"missing_steps", missing_steps},
          {"failure", failure}};
}

namespace {
bool call_matches(const ToolCall& ref, const ToolCall& got, const ToolCatalog& cat) {
  if (ref.name != got.name) return false;
  const ToolSpec& spec = cat.get(ref.name);
  for (const ScoredKey& k : spec.scoring) {
    if (!ref.arguments.contains(k.key)) continue;
    if (!got.arguments.contains(k.key)) return false;
    if (!DenseArgumentReward::values_match(got.arguments.at(k.key), ref.arguments.at(k.key), k)) return false;
  }
  return true;
}
}  // namespace

// The walk of success.h. A step's condition is judged with the observation
// variables of the moment the walk reaches it (GuidelineWorkflow::advance, the expert's semantics); the walk
// leaves a step once a valid call matching it has been made — that step's own call, or an earlier one not yet
// used for another step (the policy may do a step early); each call counts for one visit only, so a `then`
// loop back to the sweep needs a sweep per round. An optional step nobody does is passed over as soon as a call
// that is not its own arrives. The walk stops at the terminal step (success) or at a required step whose call
// never came: that step and every unconditional, non-optional step after it are the missing ones.
std::vector<std::string> missing_required_steps(const Guideline& g, const Episode& ep, const ToolCatalog& cat) {
  const std::vector<StepRecord>& recs = ep.history.steps;
  std::vector<bool> used(recs.size(), false);
  auto matches = [&](size_t i, int step) {
    const StepRecord& rec = recs[i];
    return rec.valid && rec.call && call_matches(g.steps[size_t(step)].call, *rec.call, cat);
  };
  GuidelineWorkflow wf(g);
  ObservationVars vars;
  // Moves the walk on as far as the first `seen` records allow; `newest` (or none) is the record just made.
  auto walk = [&](size_t seen, std::optional<size_t> newest) {
    while (!wf.finished() && !g.steps[size_t(wf.current())].terminal) {
      const int c = wf.current();
      size_t k = 0;
      while (k < seen && (used[k] || !matches(k, c))) ++k;
      if (k < seen) {
        used[k] = true;
        wf.advance(vars);
      } else if (g.steps[size_t(c)].optional && (!newest || !used[*newest])) {
        wf.pass_over(vars);
      } else {
        return;
      }
    }
  };
  wf.start(vars);
  for (size_t i = 0; i < recs.size(); ++i) {
    const StepRecord& rec = recs[i];
    if (rec.result.is_object() && rec.result.value("status", "") == "ok" && rec.result.contains("observes") &&
        rec.result.at("observes").is_object())
      for (const auto& [k, v] : rec.result.at("observes").items()) vars[k] = v;
    walk(i + 1, i);
  }
  walk(recs.size(), std::nullopt);  // the episode is over: optional steps left are passed over
  std::vector<std::string> missing;
  if (wf.finished() || g.steps[size_t(wf.current())].terminal) return missing;
  missing.push_back(g.steps[size_t(wf.current())].id);
  for (size_t i = size_t(wf.current()) + 1; i < g.steps.size(); ++i) {
    const GuidelineStep& s = g.steps[i];
    if (!s.when && !s.optional && !s.terminal && !cat.get(s.call.name).terminal) missing.push_back(s.id);
  }
  return missing;
}

SuccessReport evaluate_success(const Guideline& g, const Episode& ep, const ToolCatalog& catalog, const SimBackend& sim,
                               const ExamState& state) {
  SuccessReport r;
  const sim::Organ target = sim.target();
  const double min_area = sim::visibility_min_area_mm2(target);
  for (const UltrasoundFrame& f : state.last_sweep) {
    const sim::OrganSection& s = sim.truth(f.id);
    const double frac = s.area_mm2 > 0 ? s.visible_mm2 / s.area_mm2 : 0;
    r.best_section_mm2 = std::max(r.best_section_mm2, s.area_mm2);
    if (s.visible_mm2 > r.best_visible_mm2) r.best_visible_mm2 = s.visible_mm2, r.best_fraction = frac;
    // Large organs seen through an intercostal window: a big unshadowed section counts even if ribs hide
    // more than 40 % of the plane's cross-section.
    if (s.visible_mm2 >= min_area && (sim::organ_is_bone(target) || frac >= 0.6 || s.visible_mm2 >= 1.5 * min_area))
      r.visualized = true;
  }
  r.finished = ep.end == EpisodeEnd::Finished;
  r.missing_steps = missing_required_steps(g, ep, catalog);
  r.required_done = r.missing_steps.empty();
  r.success = r.visualized && r.required_done && r.finished && ep.finish_status == "success";
  if (!r.finished) r.failure = std::string("episode ended by ") + episode_end_name(ep.end);
  else if (!r.visualized)
    r.failure = std::string(sim::organ_name(target)) + " not visualised in the final sweep (best " +
                std::to_string(int(r.best_visible_mm2)) + " mm² unshadowed, need " + std::to_string(int(min_area)) + ")";
  else if (!r.required_done) r.failure = "required steps not done: " + r.missing_steps.front();
  else if (ep.finish_status != "success") r.failure = "the policy finished with status " + ep.finish_status;
  return r;
}

}  // namespace russ::rt

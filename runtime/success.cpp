// Ground-truth success check of a simulated examination (see success.h).
#include "runtime/success.h"

#include <algorithm>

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
  r.required_done = true;
  for (const GuidelineStep& s : g.steps) {
    const ToolSpec& spec = catalog.get(s.call.name);
    if (s.optional || spec.terminal) continue;
    if (s.when && !s.when->eval(ep.history.vars)) continue;
    bool done = false;
    for (const StepRecord& rec : ep.history.steps)
      if (rec.valid && rec.call && call_matches(s.call, *rec.call, catalog)) done = true;
    if (!done) r.required_done = false, r.missing_steps.push_back(s.id);
  }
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

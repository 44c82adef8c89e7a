// End-to-end simulated examination (see scan.h).
#include "agent/scan.h"

#include <cstdio>

#include "common/files.h"
#include "agent/confidence_map.h"
#include "agent/segmentation.h"
#include "agent/sim_backend.h"
#include "sim/anatomy.h"
#include "sim/image_io.h"

namespace russ::rt {

using nlohmann::json;

ScanOutcome run_sim_scan(const Handbook& hb, const Guideline& g, uint64_t seed, Policy* policy, const std::string& out_dir,
                         const EpisodeOptions& options, const std::string& task_in, bool diagnose) {
  SimBackend sim(seed, g.patient_position, g.organ, g.side);
  sim.keep_labels(diagnose);
  ToolBox tools(hb.catalog, sim.devices(), population_atlas(), g.patient_position);
  ExpertPolicy expert;
  Policy& pol = policy ? *policy : expert;
  EpisodeOptions opt = options;
  if (!out_dir.empty()) {
    make_dirs(out_dir);
    opt.log_path = out_dir + "/episode.jsonl";
  }
  const std::string task = !task_in.empty() ? task_in : g.queries.empty() ? g.title : g.queries.front();
  ScanOutcome out;
  out.episode = run_episode(pol, tools, hb.catalog, g, task, opt);
  out.success = evaluate_success(g, out.episode, hb.catalog, sim, tools.state());
  const ExpertDecision replay = expert_decide(g, out.episode.history);  // best-effort for any policy
  out.branches = replay.branches;
  out.off_guideline = replay.off_guideline;
  json toolnames = json::array(), branches = json::array();
  for (const StepRecord& s : out.episode.history.steps) toolnames.push_back(s.call ? s.call->name : "<unparsed>");
  for (const BranchEvent& b : out.branches) branches.push_back(b.key());
  out.summary = {{"guideline", g.id},
                 {"seed", seed},
                 {"policy", pol.name()},
                 {"success", out.success.success},
                 {"steps", out.episode.history.steps.size()},
                 {"tools", toolnames},
                 {"branches", branches},
                 {"off_guideline", out.off_guideline},
                 {"failure", out.success.success ? json(nullptr) : json(out.success.failure)},
                 {"end", episode_end_name(out.episode.end)},
                 {"finish_status", out.episode.finish_status},
                 {"visible_mm2", int(out.success.best_visible_mm2)},
                 {"section_mm2", int(out.success.best_section_mm2)},
                 {"wall_ms", out.episode.wall_ms}};
  if (diagnose) {
    json diag = json::array();
    const std::vector<Detection> seen = tools.detect_in_sweep(g.organ);
    const std::vector<std::vector<Detection>> cands = tools.sweep_candidates(g.organ);
    for (size_t fi = 0; fi < tools.state().last_sweep.size(); ++fi) {
      const UltrasoundFrame& f = tools.state().last_sweep[fi];
      const Detection& d = seen[fi];
      const sim::OrganSection& t = sim.truth(f.id);
      const std::vector<uint8_t>* lab = sim.labels(f.id);
      std::string under = "-";
      if (d.found && lab && d.line >= 0 && d.sample >= 0)
        under = sim::organ_name(sim::Organ((*lab)[size_t(d.line) * f.samples + d.sample]));
      // Where the target's nearest shape (with the respiratory shift at the frame's time) lies relative to
      // the image plane: signed elevation distance, in-plane lateral and depth (mm).
      const sim::World& w = sim.world();
      const sim::Rigid body = w.body_pose();
      const double shift = w.resp_shift(f.time_s);
      double best_el = 1e9, best_lat = 0, best_dep = 0;
      for (const sim::Shape& sh : w.patient().shapes()) {
        if (sh.organ != sim.target()) continue;
        const Vec3 c = body.apply(sh.e.center + Vec3(0, -sh.resp_gain * shift, 0)) - f.probe_pose.p;
        const double el = c.dot(f.probe_pose.R.col(1));
        if (std::abs(el) < std::abs(best_el))
          best_el = el, best_lat = c.dot(f.probe_pose.R.col(0)), best_dep = c.dot(f.probe_pose.R.col(2));
      }
      json all = json::array();  // every candidate: area, atlas distance, ground-truth label under it
      for (const Detection& c : cands[fi])
        if (c.found && lab && c.line >= 0 && c.sample >= 0)
          all.push_back({{"area_mm2", int(c.area_mm2)}, {"prior_mm", int(c.prior_mm)},
                         {"noise", std::round(c.noise_fraction * 100) / 100}, {"contrast", std::round(c.border_contrast * 1000) / 1000}, {"label", sim::organ_name(sim::Organ((*lab)[size_t(c.line) * f.samples + c.sample]))}});
      diag.push_back({{"frame", f.id}, {"candidates", all}, {"target_elevation_mm", int(std::lround(best_el * 1e3))},
                      {"target_lateral_mm", int(std::lround(best_lat * 1e3))}, {"target_depth_mm", int(std::lround(best_dep * 1e3))}, {"found", d.found}, {"area_mm2", int(d.area_mm2)}, {"lateral_mm", int(d.lateral_mm)},
                      {"depth_mm", int(d.depth_mm)}, {"prior_mm", int(d.prior_mm)}, {"label_under_centroid", under}, {"true_visible_mm2", int(t.visible_mm2)},
                      {"true_section_mm2", int(t.area_mm2)}, {"true_lateral_mm", int(t.lateral_mm)}, {"true_depth_mm", int(t.depth_mm)}});
    }
    out.summary["diagnosis"] = diag;
  }
  if (!out_dir.empty()) {
    write_file_atomic(out_dir + "/summary.json", out.summary.dump(2) + "\n");
    const auto& sweep = tools.state().last_sweep;
    for (size_t i = 0; i < sweep.size(); i += 3) {
      char name[64];
      std::snprintf(name, sizeof name, "/sweep_%03zu.png", i);
      sim::write_png(out_dir + name, sim::scan_convert(sweep[i].data, sim.probe_spec()));
    }
    if (!sweep.empty()) {  // the confidence map adjust_contact would compute for the middle frame
      const UltrasoundFrame& mid = sweep[sweep.size() / 2];
      sim::write_png(out_dir + "/confidence_mid.png",
                     sim::scan_convert(confidence_map(mid.data, mid.lines, mid.samples).value, sim.probe_spec()));
    }
  }
  return out;
}

}  // namespace russ::rt

// End-to-end simulated examination (see scan.h).
#include "runtime/scan.h"

#include <cstdio>

#include "common/files.h"
#include "runtime/confidence_map.h"
#include "runtime/sim_backend.h"
#include "sim/image_io.h"

namespace russ::rt {

using nlohmann::json;

ScanOutcome run_sim_scan(const Handbook& hb, const Guideline& g, uint64_t seed, Policy* policy, const std::string& out_dir,
                         const EpisodeOptions& options, const std::string& task_in) {
  SimBackend sim(seed, g.patient_position, g.organ, g.side);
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

// One simulated examination end to end: build the simulator backend for (guideline, seed), run the agent
// loop with a policy (the expert by default), check success against ground truth, and optionally write the
// episode log (JSONL), a summary and the final sweep's images. What `russ sim scan`, the coverage report,
// the tests and the benchmarks share.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "guidelines/handbook.h"
#include "agent/expert.h"
#include "agent/success.h"

namespace russ::rt {

struct ScanOutcome {
  Episode episode;
  SuccessReport success;
  std::vector<BranchEvent> branches;  // the annotation decisions over the episode (best-effort for non-expert policies)
  bool off_guideline = false;         // the policy's history went on past the guideline's terminal step
  nlohmann::json summary;             // {"guideline","seed","success","steps","tools","branches","failure",...}
};

// `policy` null: the expert. `out_dir` "": write nothing. `task` "": the guideline's first example query.
// `diagnose`: the summary gets "diagnosis", per frame of the final sweep the target's segmentation against the
// ground truth (the organ label under the detection's centroid, the true visible section) — for developers.
ScanOutcome run_sim_scan(const Handbook& hb, const Guideline& g, uint64_t seed, Policy* policy = nullptr,
                         const std::string& out_dir = "", const EpisodeOptions& options = {}, const std::string& task = "",
                         bool diagnose = false);

}  // namespace russ::rt

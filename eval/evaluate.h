// evaluate_policy(): the paper's evaluation of any rt::Policy on a split of the handbook (held-out by
// default). Step-wise accuracy is teacher-forced: expert episodes are run on each guideline, and at every step
// the policy answers the expert's history and is scored (score_step) against the expert's call. Overall
// success is closed loop: the policy drives the simulator (run_sim_scan) for `success_seeds` seeds per
// guideline and success is the world's ground-truth check. Torch-free: the model policy lives in
// model_policy.h (russ_eval); the expert as the policy is the grader's self-test.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "eval/metrics.h"
#include "guidelines/handbook.h"
#include "agent/episode.h"

namespace russ {

// A policy that answers several histories with one batched forward pass. evaluate_policy() batches the
// step-wise prompts and runs the closed-loop episodes in lockstep (one thread per live episode, one batched
// call per round) when the policy implements this; any other policy is asked one history at a time.
class BatchPolicy : public rt::Policy {
 public:
  virtual std::vector<std::string> respond_batch(const std::vector<const rt::History*>& histories) = 0;
};

// A policy that makes independent copies of itself on shared weights (each with its own caches).
// evaluate_policy() runs `workers` closed-loop episodes at once, one copy per worker thread.
class ForkablePolicy {
 public:
  virtual ~ForkablePolicy() = default;
  virtual std::unique_ptr<rt::Policy> fork() const = 0;
};

struct EvalOptions {
  std::string split = "heldout";
  std::vector<std::string> guidelines;  // subset by id; empty = the whole split
  int step_seeds = 2;                   // expert episodes per guideline for step-wise accuracy
  int max_steps_per_guideline = 0;      // 0 = every step of those episodes
  int success_seeds = 10;               // closed-loop episodes per guideline (0 = skip)
  uint64_t first_seed = 90000;          // seeds first_seed.. (step-wise) and first_seed + 1000.. (closed loop)
  int max_episode_steps = 40;          // step limit of an episode; 0 = the guideline's worst case (rt::EpisodeOptions)
  int batch_size = 20;  // lanes / live closed-loop episodes per batched call (BatchPolicy)
  // "parallel" = `workers` episodes at once on forks (ForkablePolicy; each step prefills only its new tokens),
  // for the step-wise episodes and the closed loop; "lockstep" = batch_size step-wise episodes (lanes) or live
  // closed-loop episodes answered by one batched call per round (BatchPolicy), split into `workers` groups on
  // forks when the policy can fork (one group's simulator steps overlap another's generation); a policy with
  // neither answers one history at a time.
  // Default: lockstep, 20 live episodes, one group. Measured (docs/performance.md "Evaluation"): on the same 60
  // steps + 20 episodes with byte-identical responses, lockstep 20 took 62.8 CPU-s against 78.9 for 2 parallel
  // workers and 68.8 for lockstep 8; two lockstep groups of 10 took 94.7 CPU-s against 63.1 for one group.
  std::string closed_loop = "lockstep";
  int workers = 1;
};

struct EvalRun {
  std::vector<StepResult> steps;
  std::vector<EpisodeResult> episodes;
  EvalSummary summary;
  double stepwise_s = 0, closed_loop_s = 0;  // wall time of the two parts
};

EvalRun evaluate_policy(const Handbook& hb, rt::Policy& policy, const EvalOptions& opt);

// eval.json, eval.md, steps.csv, episodes.jsonl and confusion.png into out_dir; training curves
// (loss.png, val_loss.png) when metrics_jsonl is given and exists.
void write_eval_outputs(const EvalRun& run, const std::string& out_dir, const std::string& metrics_jsonl = "",
                        const nlohmann::json& extra = nlohmann::json::object());

}  // namespace russ

// Run-directory plumbing the trainers share: the metrics JSONL (truncated to the resumed step on resume), the
// checkpoint directory names, the atomic publish of a checkpoint (written into .tmp-step-N, renamed, older ones
// pruned) and the torch CPU generator state.
#pragma once

#include <fstream>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace at { class Tensor; }
namespace torch::optim { class Optimizer; }

namespace russ::trainer {

// Appends JSON lines; on resume keeps only the lines up to the resumed step, so the file matches the run.
class MetricsLog {
 public:
  MetricsLog(const std::string& path, int resumed_step);
  void write(const nlohmann::json& j);

 private:
  std::ofstream out_;
};

// Nothing of an earlier run is lost or silently mixed (issue 22). Without resume: a directory that already holds
// a run (config.json or checkpoints) is refused unless force, which removes its checkpoints and starts over.
// With resume: the run's saved config.json must equal `config` except for the top-level keys in may_change
// (e.g. max_steps, to train longer); a changed config is refused, naming the keys, unless force.
void guard_run_dir(const std::string& out_dir, const nlohmann::json& config, bool resume, bool force,
                   const std::vector<std::string>& may_change);

// Epoch e of a data set of n items visits them in this permutation, fixed by (seed, e).
std::vector<size_t> epoch_order(size_t n, uint64_t seed, int64_t epoch);

std::string step_dir_name(int step);  // "step-000042"
// run_dir/checkpoints/.tmp-step-N, emptied and created.
std::string begin_checkpoint(const std::string& run_dir, int step);
// Renames the temporary directory to run_dir/checkpoints/step-N (its marker file written last by the caller) and
// keeps the newest `keep` checkpoints.
void publish_checkpoint(const std::string& run_dir, int step, int keep);
void save_rng_state(const std::string& path);
void load_rng_state(const std::string& path);
// Restores a checkpoint directory's trainable.pt into `params` (count and shapes checked, errors name the
// directory; `holder` says whose tensors: "model", "policy"), then optimizer.pt and rng.pt.
void restore_training_state(const std::string& dir, const std::vector<at::Tensor>& params, torch::optim::Optimizer& optim,
                            const std::string& holder);

}  // namespace russ::trainer

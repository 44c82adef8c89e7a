// Run-directory plumbing the trainers share: the metrics JSONL (truncated to the resumed step on resume), the
// checkpoint directory names, the atomic publish of a checkpoint (written into .tmp-step-N, renamed, older ones
// pruned) and the torch CPU generator state.
#pragma once

#include <fstream>
#include <cstdint>
#include <exception>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/error.h"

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

// The step-N checkpoints of run_dir that carry their marker (trainer_state.json), newest first.
std::vector<std::string> checkpoints_newest_first(const std::string& run_dir);
// Moves an unreadable checkpoint out of the way (checkpoints/corrupt-step-N, kept for inspection) and says so
// on stderr with the reason.
void set_aside_checkpoint(const std::string& dir, const std::string& why);
[[noreturn]] void fail_no_checkpoint(const std::string& run_dir, const std::string& last_error);

// Resumes from the newest checkpoint that restores: `restore(dir)` on each, newest first; one that throws
// while reading its files (truncated or damaged) is set aside and the previous one tried; russ::Error (e.g. a
// checkpoint of another shape) propagates. Fails naming the run when none restores.
template <class Restore>
auto restore_newest_checkpoint(const std::string& run_dir, Restore&& restore) -> decltype(restore(std::string())) {
  const std::vector<std::string> dirs = checkpoints_newest_first(run_dir);
  std::string last_error = "no checkpoint";
  for (const std::string& dir : dirs) {
    try {
      return restore(dir);
    } catch (const Error&) {
      throw;  // russ's own refusals (a checkpoint of another model shape) are not damage: nothing is set aside
    } catch (const std::exception& e) {  // unreadable files: truncated tensors, broken JSON
      last_error = e.what();
      set_aside_checkpoint(dir, last_error);
    }
  }
  fail_no_checkpoint(run_dir, last_error);
}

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

// train_sft(): supervised fine-tuning of the policy on packed trace episodes — the loop of the paper's SFT
// stage, reading top to bottom in one function (sft.cpp): build model → load data → loop (validate, step,
// log, checkpoint) → save. LoRA on a base model directory by default; full training for a model initialised
// from scratch (the embedded base). Loss on assistant tokens only; AdamW, linear warmup + cosine decay,
// gradient accumulation and clipping; NaN/inf stops the run with a message. Checkpoints hold everything an
// exact resume needs (trainable weights, optimizer, scheduler step, RNG, data position) and are written to a
// temporary directory renamed into place, so a kill at any moment loses at most the work since the last one.
// Data parallel: under torchrun (or RANK/WORLD_SIZE/MASTER_ADDR/MASTER_PORT set by hand, trainer/distributed.h)
// each rank takes every world_size-th micro-batch of the same global step and the gradients, losses and token
// counts are summed over the ranks, so N processes train exactly as one does with the same global batch
// (LoRA dropout > 0 draws other masks); rank 0 alone writes metrics, checkpoints, the progress bar and the
// final model; all ranks resume from the newest checkpoint.
//
// Run directory:
//   config.json              resolved SftConfig
//   metrics.jsonl            one line per logged step {"step","loss","lr","grad_norm","tokens_per_s",...}
//                            and per validation {"step","val_loss"}
//   checkpoints/step-NNNNNN/ trainable.pt optimizer.pt rng.pt trainer_state.json config.json + adapter/ or model/
//   adapter/                 final PEFT adapter (LoRA runs)
//   model/                   final HF model directory with tokenizer.model (LoRA runs: adapter merged)
#pragma once

#include <string>

#include "trainer/sft_config.h"

namespace russ::trainer {

struct TrainOptions {
  std::string out_dir;
  bool resume = false;       // continue from the newest checkpoint in out_dir/checkpoints (error if none)
  // Without resume: start over in a directory that holds a run (its checkpoints deleted); with resume: continue
  // under a config that differs from the run's (guard_run_dir, trainer/run_files.h). Refused otherwise.
  bool force = false;
  int stop_after_step = 0;   // > 0: return right after this step as a killed run would (tests, benchmarks)
  bool save_final = true;    // write adapter/ and model/ at the end
};

struct TrainResult {
  int steps = 0;               // optimiser steps done (including resumed ones)
  bool stopped_early = false;  // stop_after_step hit
  double last_loss = 0;        // training loss of the last step
  double val_loss = -1;        // last validation loss (-1: none)
  double wall_s = 0;           // this process's training time
  double cpu_s = 0;            // CPU seconds of this process (all its threads) over the same span
  double tokens_per_s = 0;     // sequence tokens (prompt + target) processed per second, all ranks together
  size_t train_episodes = 0, val_episodes = 0, truncated_episodes = 0;
  std::string model_dir;       // final model directory ("" when not saved)
};

TrainResult train_sft(const SftConfig& cfg, const TrainOptions& opt);

// Learning rate at optimiser step `step` (0-based): linear warmup to lr, cosine decay to lr · min_lr_ratio.
double lr_at(const SftConfig& cfg, int step);

// Newest complete checkpoint directory in run_dir/checkpoints ("" when none).
std::string latest_checkpoint(const std::string& run_dir);

}  // namespace russ::trainer

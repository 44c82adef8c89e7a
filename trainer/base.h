// prepare_base() + train_base(): the embedded *base* model — a small Qwen3-architecture model trained from
// scratch on generic, non-ultrasound synthetic tool-use tasks (datasets/synthetic_tasks.h) whose names,
// numbers and phrasings are drawn afresh for every episode, so it must learn the protocol and to copy values
// from the instructions. "Base" here means: a general tool caller that has never seen an ultrasound guideline;
// SFT (sft.h) then adds the domain. Steps: write the synthetic corpus as trace records, train the tokenizer
// on it plus the training traces (never held-out text: the leakage check runs on the whole corpus and a leak
// fails the build), then run the SFT loop with every weight trainable.
//
// Output directory: synthetic_train.jsonl, synthetic_val.jsonl, tokenizer.model, tokenizer_leakage.json,
// sft.json (the loop's resolved config) and the run files of sft.h (model/ is the base model directory).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "common/config.h"
#include "datasets/synthetic_tasks.h"
#include "trainer/sft.h"

namespace russ::trainer {

struct BaseConfig {
  SyntheticTaskConfig tasks;
  int train_episodes = 4000;         // each one a freshly drawn task
  int val_episodes = 64;
  uint64_t seed = 1;
  std::string trace_data;            // training traces added to the tokenizer corpus ("" = none)
  int vocab_size = 4000;
  std::string model_config;          // HF config.json of the architecture (vocab_size is set from the tokenizer)
  // Or continue a base: an HF model directory whose weights start the loop and whose tokenizer is kept (no
  // tokenizer training; trace_data and vocab_size are then unused). Exactly one of model_config / init_model.
  std::string init_model;
  nlohmann::json train = nlohmann::json::object();  // SftConfig keys for the loop (data/model keys are filled in)
};
void read_config(ConfigReader& r, BaseConfig& c);

// Writes the corpus and the tokenizer into out_dir and returns the SFT config of the loop.
SftConfig prepare_base(const BaseConfig& cfg, const std::string& handbook_dir, const std::string& out_dir);

}  // namespace russ::trainer

// SftConfig — every knob of one SFT run, read strictly from JSON (unknown keys rejected with file:line) and
// written back resolved into the run directory and every checkpoint. The same loop trains a LoRA adapter on
// a base model directory (the default) or all weights of a model initialised from a config.json (the
// from-scratch base). Does not hold paths decided on the command line (the run directory).
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "common/config.h"
#include "datasets/chat_template.h"
#include "model/transformer.h"

namespace russ::trainer {

struct SftConfig {
  // Model: either `base_model` (an HF model directory with tokenizer.model) or `init_config` (a config.json)
  // + `tokenizer` (a tokenizer.model) for a randomly initialised model (seeded by `seed`).
  std::string base_model;
  std::string init_config;
  std::string tokenizer;
  bool use_lora = true;             // false: train every weight
  model::LoraConfig lora;           // r 16, alpha 32, all linear layers

  // Data: per-step trace records (datasets/trace.h); the last record of each episode is packed into one
  // sequence with loss on every assistant turn.
  std::string train_data;
  std::string val_data;             // "" = no validation
  ChatTemplateConfig chat_template;
  int max_seq_len = 2048;           // longer episodes are cut (their later turns lose their loss)
  int val_max_episodes = 64;

  // Optimisation.
  int max_steps = 200;
  int batch_episodes = 1;           // episodes per micro-batch (padded to the longest)
  int grad_accum = 8;               // micro-batches per optimiser step
  double lr = 2e-3;
  double min_lr_ratio = 0.1;        // cosine floor as a share of lr
  int warmup_steps = 20;
  double weight_decay = 0.0;
  double beta1 = 0.9, beta2 = 0.999, eps = 1e-8;
  double grad_clip = 1.0;           // 0 = off
  bool bf16_autocast = true;        // CpuAutocastBf16: the fastest LoRA setting measured (docs/performance.md)
  uint64_t seed = 1;

  // Bookkeeping.
  int log_every = 1;
  int eval_every = 50;              // 0 = only at the end
  int checkpoint_every = 50;        // 0 = only at the end
  int keep_checkpoints = 2;
};

void read_config(ConfigReader& r, SftConfig& c);
nlohmann::json to_json(const SftConfig& c);
// Paths in the config are relative to the working directory (run from the repository root); the resolved
// config holds them absolute.
SftConfig load_sft_config(const std::string& path);

// Pieces every trainer config shares (the "lora" and "chat_template" sections, path resolution).
void read_lora_config(ConfigReader& r, model::LoraConfig& c);
// Refuses optimiser settings outside their domain (AdamW: beta1, beta2 in [0, 1), eps > 0, weight_decay >= 0,
// grad_clip >= 0 with 0 = off), each with the file:line and JSON pointer of the offending key.
void check_optimizer_config(const ConfigReader& r, double weight_decay, double beta1, double beta2, double eps, double grad_clip);
void read_chat_template_config(ConfigReader& r, ChatTemplateConfig& c);
nlohmann::json lora_to_json(const model::LoraConfig& c);
nlohmann::json chat_template_to_json(const ChatTemplateConfig& c);
std::string absolute_path(const std::string& p);  // "" stays ""

}  // namespace russ::trainer

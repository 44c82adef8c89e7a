// run_pipeline(): the whole method behind one command — dataset → base → SFT → PPO → evaluation (base, SFT,
// SFT+PPO and the expert as the ceiling) → report — over the module libraries, resumable after a kill.
//
// Each stage writes into the run directory and is recorded in RUN/state.json only once it has finished, so a
// restarted pipeline skips finished stages and resumes a killed training stage from its newest checkpoint.
// The resolved pipeline config is RUN/config.json; a restart with a different config is refused. Stage
// configs are the usual files (configs/dataset.json, configs/sft.json, ...); the pipeline fills in their
// data and model paths and saves the resolved copies next to the stage outputs.
//
// Run directory:
//   config.json state.json report.md
//   dataset/        train.jsonl val.jsonl stats.json manifest.json            (russ dataset build)
//   base/model/     HF layout: the committed base copied in, or trained here  (russ train base)
//   sft/            adapter/ model/ metrics.jsonl checkpoints/ config.json    (russ train sft)
//   ppo/            adapter/ model/ value_head.safetensors metrics.jsonl ...  (russ train ppo)
//   eval/<name>/    eval.json eval.md steps.csv episodes.jsonl *.png          (russ eval), name ∈ base sft ppo expert
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "common/config.h"
#include "eval/evaluate.h"
#include "model/tool_constraint.h"

namespace russ {

// The evaluation stage: russ eval's own options (the guideline subset stays the whole split) plus what the
// pipeline adds. Only the default episode length differs from `russ eval`'s.
struct EvalStageConfig {
  EvalOptions run = [] {
    EvalOptions o;
    o.max_episode_steps = 30;
    return o;
  }();
  int max_new_tokens = 200;
  int max_think_chars = 320;  // ModelPolicyOptions::max_think_chars (eval/model_policy.h)
  // ModelPolicyOptions::context_enum_keys / sorted_keys: decoding grounded in the retrieved guideline.
  std::vector<std::string> context_enums = model::default_context_keys();
  bool sorted_keys = true;
  bool one_step_values = true;  // ModelPolicyOptions::one_step_values
  bool expert = true;  // also evaluate the expert (the ceiling)
};
void read_config(ConfigReader& r, EvalStageConfig& c);

struct PipelineConfig {
  std::string out = "runs/default";
  std::string dataset;      // DatasetConfig JSON
  std::string base_model;   // HF directory of a base russ built earlier (copied in); "" = train from base_config
  std::string base_config;  // BaseConfig JSON (used when base_model is "")
  // Optional second base stage continuing the first (its init_model is set to RUN/base/model), e.g.
  // configs/base_copy.json — the committed models/base is made this way. Only with base_config.
  std::string base_continue_config;
  std::string sft;          // SftConfig JSON; base_model / train_data / val_data are filled in
  std::string ppo;          // PpoConfig JSON; policy_model / train_data / val_data are filled in; "" = no PPO
  EvalStageConfig eval;
};
void read_config(ConfigReader& r, PipelineConfig& c);
nlohmann::json to_json(const PipelineConfig& c);

struct PipelineOptions {
  std::string out;           // overrides the config's out when not ""
  std::string handbook_dir;  // the handbook every stage uses
  std::string config_file = "pipeline config";  // where the config came from, for messages
};

// Runs (or resumes) every stage; returns the run directory.
std::string run_pipeline(const PipelineConfig& cfg, const PipelineOptions& opt);

// RUN/report.md from whatever eval/*/eval.json and stage records exist (also `russ pipeline report`).
std::string write_pipeline_report(const std::string& run_dir);

}  // namespace russ

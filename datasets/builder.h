// Dataset builder — the SFT trace dataset of the paper: the expert policy (optionally a teacher LLM for the
// reasoning) over every training guideline × many simulated patients, each step recorded exactly as the
// model will see it (system prompt, query, retrieved guideline, history of calls and observations) with its
// reference response. Writes train.jsonl / val.jsonl (per-step chat records, see trace.h), the resolved
// config, stats.json and manifest.json (template version, counts, branch and tool coverage, teacher
// counts, the leakage report). Held-out guidelines never enter; the leakage check fails a leaking build.
// Deterministic for a config.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "common/config.h"
#include "datasets/augment.h"
#include "datasets/chat_template.h"
#include "datasets/openai_client.h"
#include "guidelines/handbook.h"

namespace russ {

struct TeacherConfig {
  bool enabled = false;
  OpenAIClientConfig client;
};
void read_config(ConfigReader& r, TeacherConfig& c);

struct DatasetConfig {
  std::string split = "train";      // which guidelines (never "heldout" unless allow_heldout for eval sets)
  std::vector<std::string> guidelines;  // optional subset of the split, by id
  int seeds_per_guideline = 40;
  uint64_t first_seed = 1000;       // seeds first_seed .. first_seed + seeds_per_guideline - 1
  double val_fraction = 0.1;        // share of seeds (per guideline) kept for validation
  int coverage_top_up_seeds = 100;  // further seeds scanned per guideline, keeping only episodes that take a
                                    // branch the dataset lacks, until every branch is covered (training split)
  bool only_successful = false;     // drop episodes the expert failed (their steps are still correct references)
  bool allow_heldout = false;       // build an evaluation trace set on held-out guidelines (never for training)
  int workers = 2;                  // threads scanning the base seeds (the output does not depend on it)
  AugmentConfig augment;            // redrawn argument values on a share of the training episodes
  int synthetic_episodes = 0;       // generic tool-use episodes (datasets/synthetic_tasks.h) mixed into train.jsonl
  uint64_t synthetic_seed = 7;      // their task draws (the embedded base's corpus used seed 1)
  ChatTemplateConfig chat_template;
  TeacherConfig teacher;
};
void read_config(ConfigReader& r, DatasetConfig& c);
nlohmann::json to_json(const DatasetConfig& c);

struct DatasetReport {
  size_t episodes = 0, train_records = 0, val_records = 0;
  nlohmann::json manifest;
};

// Builds the dataset into `out_dir` (created; files written atomically). Throws russ::Error when the
// leakage check fails or a guideline cannot be run.
DatasetReport build_dataset(const Handbook& hb, const DatasetConfig& cfg, const std::string& out_dir);

// Statistics of a dataset directory: records, episodes, characters / words, tool and branch distributions.
nlohmann::json dataset_stats(const std::string& dir);

}  // namespace russ

// Synthetic tool-use tasks — the generic, non-ultrasound corpus that teaches the embedded base model the
// protocol and, above all, to copy names and numbers from the instructions into tool arguments and to follow
// numbered steps with conditions and repeats. Every task is drawn afresh: a random domain (laboratory,
// warehouse, greenhouse, …) or invented words, random tools with random parameters (units map to key
// suffixes the way the ultrasound catalog does: mm/s → _mm_s, N → _n, mm → _mm, s → _s), random numbers,
// varied phrasings, and a random environment that answers each call. The tasks are real Guideline objects
// with annotations, walked by the same GuidelineWorkflow as the expert, so nothing here is ultrasound and
// nothing here could leak held-out text (checked anyway by the leakage check).
#pragma once

#include <cstdint>
#include <random>
#include <string>

#include "common/config.h"
#include "datasets/trace.h"
#include "guidelines/guideline.h"
#include "reward/catalog.h"

namespace russ {

struct SyntheticTaskConfig {
  int min_tools = 3, max_tools = 6;  // besides the terminal tool
  int min_steps = 4, max_steps = 11;
  double invented_word_rate = 0.4;   // share of names that are invented words (forces copying)
  double conditional_rate = 0.35;    // share of steps with a `when`
  double loop_rate = 0.3;            // share of steps with a `then` jump back
};
void read_config(ConfigReader& r, SyntheticTaskConfig& c);
nlohmann::json to_json(const SyntheticTaskConfig& c);

struct SyntheticTask {
  ToolCatalog catalog;
  nlohmann::json tools_openai;
  Guideline guideline;
  std::string query;
  // Outcome model of the environment: per observation variable, its possible values and their weights.
  struct Outcome {
    std::vector<nlohmann::json> values;
    std::vector<double> weights;
  };
  std::map<std::string, Outcome> outcomes;
};

class SyntheticTaskGenerator {
 public:
  explicit SyntheticTaskGenerator(SyntheticTaskConfig cfg) : cfg_(std::move(cfg)) {}
  SyntheticTask generate(std::mt19937_64& rng) const;
  // Runs the task's workflow against its random environment; rationales from the shared writer.
  TraceEpisode run_episode(const SyntheticTask& task, uint64_t seed, const std::string& id) const;

 private:
  SyntheticTaskConfig cfg_;
};

}  // namespace russ

// Copy probe — does a model copy names and numbers from its instructions into tool arguments? Scored on freshly
// drawn synthetic tool-use tasks (datasets/synthetic_tasks.h: invented tools, names and values, none of them in any
// training corpus drawn from another seed), teacher-forced at every step of each task's reference episode like the
// step-wise accuracy of evaluate.h: exact calls, tool choice, validity, and per argument kind (copied names =
// string arguments, copied numbers = numeric arguments) the share reproduced exactly when the tool is right.
// This is the measurement of the base's copying skill (issue 6): held-out guidelines are only reachable by copying.
// Torch-free: the policy is a callback.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "datasets/chat_template.h"
#include "datasets/synthetic_tasks.h"
#include "eval/metrics.h"

namespace russ {

struct CopyProbeOptions {
  int episodes = 40;             // freshly drawn tasks (one reference episode each)
  uint64_t seed = 7770001;       // task stream; training corpora use other seeds (configs/base.json: 1)
  SyntheticTaskConfig tasks;     // the task distribution (configs/base.json "tasks" for the base's own)
};

// Answers the prompts of one task (its tools are task.tools_openai), one response per prompt, in order.
using ProbeResponder = std::function<std::vector<std::string>(const SyntheticTask& task, const std::vector<PromptInput>& prompts)>;

struct CopyProbeResult {
  Rate exact;         // tool right and every argument ≈ the reference (score_step's "correct")
  Rate tool;          // tool right
  Rate validity;      // format and schema
  Rate name_args;     // string arguments reproduced, over steps whose tool was right
  Rate number_args;   // numeric arguments reproduced, over steps whose tool was right
  Rate exact_non_terminal;  // exact calls of steps that are not the terminal tool (the ones that need copying)
  std::vector<StepResult> steps;
  std::vector<nlohmann::json> reference_calls;  // per step, the reference call (for responses.jsonl)
  double seconds = 0;

  nlohmann::json to_json() const;  // probe.json
  std::string markdown() const;    // probe.md
};

// The probe's tasks and their reference episodes, drawn from opt.seed (deterministic).
struct ProbeTask {
  SyntheticTask task;
  TraceEpisode episode;
};
std::vector<ProbeTask> copy_probe_tasks(const CopyProbeOptions& opt);

CopyProbeResult run_copy_probe(const CopyProbeOptions& opt, const ProbeResponder& respond);

// Writes probe.json, probe.md and responses.jsonl (every step: reference call, response, scores) into out_dir.
void write_copy_probe(const CopyProbeResult& r, const CopyProbeOptions& opt, const std::string& out_dir,
                      const nlohmann::json& extra = nlohmann::json::object());

}  // namespace russ

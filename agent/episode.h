// The agent loop — one function every stage reuses (expert traces, PPO rollouts, evaluation, deployment):
// ask the Policy for the next response given the history, parse it (reward/protocol.h), validate and run
// the call through the ToolBox, append the observation, and stop on finish, the step limit or a safety
// abort. The structs below are the contract: plain data, documented, serialisable to one JSONL line per step.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "guidelines/guideline.h"
#include "reward/protocol.h"
#include "agent/tools.h"

namespace russ::rt {

// One executed step as the history holds it.
struct StepRecord {
  int step = 0;                       // 0-based
  std::string response;               // the policy's raw text
  ParseStatus parse = ParseStatus::Empty;
  std::optional<ToolCall> call;       // parsed call, if any
  bool valid = false;                 // parsed with status Ok and accepted by the catalog
  nlohmann::json result;              // ToolResult::to_json(), or {} when nothing ran
  std::string observation;            // the sentence appended to the prompt
  double policy_ms = 0, tool_ms = 0;
  nlohmann::json to_json() const;
};

// What a policy sees: the task, the guideline (a policy decides itself what of it to show a model), the
// steps so far, and the latest value of every observation variable (README "observation variables").
struct History {
  std::string task;                   // the user request
  const Guideline* guideline = nullptr;
  std::vector<StepRecord> steps;
  std::map<std::string, nlohmann::json> vars;
  // The prompt-visible transcript: [{"response", "observation"}, ...].
  nlohmann::json transcript() const;
};

class Policy {
 public:
  virtual ~Policy() = default;
  virtual std::string name() const = 0;
  // The next response text: `<think>…</think><tool>{…}</tool>`.
  virtual std::string respond(const History& history) = 0;
};

// Stopped: the stop check asked for it (emergency stop, operator) or a device was lost (DeviceLost).
enum class EpisodeEnd { Finished, StepLimit, SafetyAbort, Stopped };
const char* episode_end_name(EpisodeEnd e);

struct EpisodeOptions {
  // Step limit; 0 (the default) = the guideline's worst-case length from its annotations
  // (guidelines/workflow.h worst_case_steps), so that a policy following the guideline is never cut off.
  int max_steps = 0;
  int max_safety_refusals = 3;        // this many refused commands abort the episode
  std::string log_path;               // JSONL, one line per step; "" = no log
  // Called after every step with the record and the prompt-visible history before it (audit logs, consoles).
  std::function<void(const StepRecord&, const nlohmann::json& history)> on_step;
  // Asked before each policy call and after each tool: a non-empty reason ends the episode as Stopped.
  std::function<std::string()> stop_check;
};

struct Episode {
  History history;
  EpisodeEnd end = EpisodeEnd::StepLimit;
  std::string finish_status;          // "success" | "failed" | "" when not finished
  std::string stop_reason;            // why it ended as Stopped
  double wall_ms = 0;
};

Episode run_episode(Policy& policy, ToolBox& tools, const ToolCatalog& catalog, const Guideline& guideline,
                    const std::string& task, const EpisodeOptions& options = {});

}  // namespace russ::rt

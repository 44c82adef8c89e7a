// Trace episodes and their JSONL records — the SFT dataset format. An episode is one run of a guideline:
// the prompt-visible context (system prompt, query, retrieved guideline) and, per step, the reference
// response, its call and the observation that followed. It is written as one JSONL line per step, each
// line the conversation up to and including that step's assistant turn in the OpenAI / TRL chat form
// (assistant `tool_calls` with the reasoning as content, `tool` results), plus metadata (episode, guideline,
// step, seed, branch, source, template version). The last line of an episode holds the whole episode, so
// trainers that pack episodes read just that one.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "datasets/chat_template.h"
#include "reward/tool_call.h"

namespace russ {

struct TraceTurn {
  std::string response;        // `<think>…</think><tool>…</tool>`
  ToolCall call;               // the call in `response` (the reference for this step)
  std::string observation;     // the tool's sentence after the call ("" after a terminal call)
  std::string guideline_step;  // id of the guideline step this turn performs
  std::string branch;          // e.g. "contact_retry", "skip:still", "linear"
  std::string source;          // "expert" | "teacher" | "synthetic"
};

struct TraceEpisode {
  std::string id;              // unique, e.g. "kidney_right_flank/s17"
  std::string guideline;       // guideline id
  std::string split;           // "train" | "heldout" | "synthetic"
  uint64_t seed = 0;
  std::string query;
  std::string guideline_text;  // Guideline::render()
  nlohmann::json tools = nlohmann::json::array();  // OpenAI tools of the episode's catalog
  std::vector<TraceTurn> turns;
  bool success = false;
  nlohmann::json values_redrawn = nullptr;    // value augmentation: [{step, key, from, to}] (datasets/augment.h)
  nlohmann::json names_relabelled = nullptr;  // name augmentation: [{from, to}]
  nlohmann::json structure_changed = nullptr; // structure augmentation: ["dropped still", "borrowed arm from …"]

  PromptInput prompt_before(size_t turn) const;  // the context the model sees before `turn`
};

// One record per turn (see the file comment).
std::vector<nlohmann::json> episode_records(const TraceEpisode& ep, const ChatTemplate& tmpl);
// Reads a record back: the prompt input and the target response of its last assistant turn. Throws
// russ::Error naming the line on malformed input.
struct TraceExample {
  std::string episode_id;
  size_t step = 0;
  PromptInput prompt;
  std::string response;
  ToolCall call;
  nlohmann::json metadata;
};
TraceExample parse_record(const nlohmann::json& record, const std::string& where);

}  // namespace russ

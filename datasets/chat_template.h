// ChatTemplate — the one prompt format shared by dataset, rollout, evaluation and runtime. Two forms:
//   compact (default for the small embedded model): a short system prompt with one-line tool signatures
//     (`name(key, key, optional?); …`), the query and
//     the retrieved guideline in the first user turn, observations as `tool` turns — short, because
//     attention cost grows with the square of the length;
//   full (for large pretrained models such as Qwen3): the paper's prefix prompt plus the tool catalog in the
//     system prompt (Qwen3's "# Tools" layout), past turns with their reasoning, observations as
//     <tool_response> user turns.
// Both use ChatML framing (<|im_start|>role\n…<|im_end|>\n) and keep earlier responses verbatim, so an
// episode is one append-only sequence: the prompt of step k is a prefix of the prompt of step k+1 (SFT packs
// a whole episode into one sequence; the runtime keeps its KV cache across steps). Windowing the history
// (max_history_turns > 0) gives that up. The template version is recorded in datasets.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reward/tool_call.h"

namespace russ {

struct ChatMessage {
  std::string role;     // "system" | "user" | "assistant" | "tool"
  std::string content;  // for assistant: the <think> text (OpenAI form) or the full response (text form)
  std::optional<ToolCall> tool_call;  // assistant turns in OpenAI form
  std::string tool_call_id;           // tool turns in OpenAI form

  nlohmann::json to_openai() const;
  static ChatMessage from_openai(const nlohmann::json& j);  // throws russ::Error naming the field
};

// One step of history as the model saw it: its response text and the tool's observation sentence.
struct HistoryTurn {
  std::string response;     // raw `<think>…</think><tool>…</tool>` text
  std::string observation;  // one sentence from the tool
};

// Everything a prompt is made of.
struct PromptInput {
  std::string query;                 // the user's request
  std::string guideline;             // Guideline::render() of the retrieved guideline
  std::vector<HistoryTurn> history;  // earlier steps, oldest first
};

enum class TemplateKind { Compact, Full };

struct ChatTemplateConfig {
  std::string form = "compact";  // "compact" | "full"
  int max_history_turns = 0;     // 0 = all; otherwise only the most recent N turns are shown
};

class ChatTemplate {
 public:
  // tools_openai: ToolCatalog::openai_tools() (used by the full form).
  ChatTemplate(const ChatTemplateConfig& cfg, nlohmann::json tools_openai);

  TemplateKind kind() const { return kind_; }
  // "russ-compact-v1" / "russ-full-v1" (+ "-hN" when the history is windowed).
  std::string version() const;

  // Chat messages (text form: assistant content is the full response text).
  std::vector<ChatMessage> messages(const PromptInput& in) const;
  // Messages in OpenAI form for an OpenAI-compatible server (assistant tool_calls, tool results).
  nlohmann::json openai_messages(const PromptInput& in) const;
  // The prompt text, ending with the assistant generation prefix.
  std::string render_prompt(const PromptInput& in) const;
  // Any text-form messages (assistant content = full response text) framed the same way, plus the prefix.
  std::string render_chat(const std::vector<ChatMessage>& msgs) const;
  // The completion the model is trained to produce: response + end-of-turn marker.
  std::string render_target(const std::string& response) const;

  const std::string& system_prompt() const { return system_; }

  // Tokens the tokenizer must keep whole (user-defined symbols).
  static std::vector<std::string> special_tokens();
  static constexpr const char* kImStart = "<|im_start|>";
  static constexpr const char* kImEnd = "<|im_end|>";

 private:
  std::string render_message(const ChatMessage& m) const;

  TemplateKind kind_;
  int max_history_;
  nlohmann::json tools_;
  std::string system_;
};

}  // namespace russ

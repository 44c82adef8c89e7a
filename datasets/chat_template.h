// ChatTemplate — the one prompt format shared by dataset, rollout, evaluation and runtime. Two forms:
//   compact (default for the small embedded model): a short system prompt with one-line tool signatures
//     (`name(key, key, optional?); …`), the query and
//     the retrieved guideline in the first user turn, observations as `tool` turns — short, because
//     attention cost grows with the square of the length;
//   full (for large pretrained models such as Qwen3): the paper's prefix prompt plus the tool catalog in the
//     system prompt (Qwen3's "# Tools" layout), past turns with their reasoning, observations as
//     <tool_response> user turns.
// And three chat formats, the framing around those messages:
//   russ (default): our own ChatML rendering above, unchanged since v1;
//   smollm2 / qwen3: the pretrained model's own Jinja chat template, reproduced byte for byte as Hugging Face
//     transformers' apply_chat_template renders it (golden fixtures: tests/data/chat/, made by
//     scripts/make_chat_fixtures.py). Qwen3 answers either with the paper's protocol as its text or with its
//     own <tool_call> convention (tools in the system prompt), with thinking on or off.
// Every format keeps earlier responses verbatim, so an episode is one append-only sequence: the prompt of step
// k + its target is a prefix of the prompt of step k+1 (SFT packs a whole episode into one sequence; the
// runtime keeps its KV cache across steps). Windowing the history (max_history_turns > 0) gives that up. The
// template version is recorded in datasets and bundles.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reward/tool_call.h"

namespace russ {

class ConfigReader;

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
enum class ChatFormat { Russ, SmolLM2, Qwen3 };

struct ChatTemplateConfig {
  std::string form = "compact";        // "compact" | "full"
  int max_history_turns = 0;           // 0 = all; otherwise only the most recent N turns are shown
  std::string chat_format = "russ";    // "russ" | "smollm2" | "qwen3": whose chat template frames the messages
  std::string answer_format = "protocol";  // qwen3: "protocol" (<think>…</think><tool>…</tool> as the text) |
                                           //   "tool_calls" (Qwen3's <tool_call>; needs form "full")
  bool enable_thinking = true;         // qwen3: false = the empty think block of enable_thinking=False
};

// The "chat_template" config section: form, max_history_turns, chat_format, answer_format, enable_thinking.
void read_config(ConfigReader& r, ChatTemplateConfig& c);
// The same keys; the three chat-format keys only when they differ from the defaults, so configs and
// manifests written before they existed read back unchanged.
nlohmann::json to_json(const ChatTemplateConfig& c);
// Reads that object leniently (absent keys keep their defaults; used for manifests and run configs).
ChatTemplateConfig chat_template_config_from_json(const nlohmann::json& j);

// A message as a Hugging Face chat template reads it (the fields the supported templates use). Content is
// always a string: both templates fail in transformers on null content.
struct TemplateMessage {
  std::string role;     // "system" | "user" | "assistant" | "tool"
  std::string content;
  std::optional<std::string> reasoning_content;  // assistant (Qwen3); when set, content is not split at </think>
  std::vector<ToolCall> tool_calls;  // assistant (Qwen3); arguments: an object (tojson) or a string (verbatim)

  nlohmann::json to_json() const;  // {"role", "content", ["reasoning_content"], ["tool_calls": [{"type", "function"}]]}
  // Accepts the Hugging Face / OpenAI message form; tool_calls with or without the {"function": …} wrapper.
  static TemplateMessage from_json(const nlohmann::json& j);  // throws russ::Error naming the field
};

// apply_chat_template(messages, tokenize=False, add_generation_prompt=…) with SmolLM2-Instruct's template:
// ChatML for every role (tool turns as role "tool"), "You are a helpful AI assistant named SmolLM, trained by
// Hugging Face" as the system turn when the first message is not a system message; tool_calls are not rendered.
std::string render_smollm2_chat(const std::vector<TemplateMessage>& msgs, bool add_generation_prompt);
// apply_chat_template(messages, tools=tools or None, tokenize=False, add_generation_prompt=…,
// enable_thinking=…) with Qwen3's template. tools: an array of OpenAI tool schemas or null; objects render with
// their keys in sorted order (nlohmann::json keeps them sorted), i.e. as transformers renders key-sorted dicts.
std::string render_qwen3_chat(const std::vector<TemplateMessage>& msgs, const nlohmann::json& tools,
                              bool add_generation_prompt, bool enable_thinking = true);

class ChatTemplate {
 public:
  // tools_openai: ToolCatalog::openai_tools() (used by the full form and by Qwen3's tool_calls answer).
  ChatTemplate(const ChatTemplateConfig& cfg, nlohmann::json tools_openai);

  TemplateKind kind() const { return kind_; }
  ChatFormat format() const { return format_; }
  // "russ-compact-v1" / "russ-full-v1", then the model format ("-smollm2", "-qwen3", "-qwen3-tool-calls",
  // + "-no-think"), then "-hN" when the history is windowed: "russ-full-v1-qwen3-tool-calls-no-think-h4".
  std::string version() const;

  // Chat messages (text form: assistant content is the full response text).
  std::vector<ChatMessage> messages(const PromptInput& in) const;
  // Messages in OpenAI form for an OpenAI-compatible server (assistant tool_calls, tool results).
  nlohmann::json openai_messages(const PromptInput& in) const;
  // The prompt text, ending with the assistant generation prefix.
  std::string render_prompt(const PromptInput& in) const;
  // Any text-form messages (assistant content = full response text) framed the same way, plus the prefix.
  std::string render_chat(const std::vector<ChatMessage>& msgs) const;
  // The completion the model is trained to produce after render_prompt: russ: response + <|im_end|>; model
  // formats: exactly the bytes the model's template renders for the response after the generation prompt,
  // <|im_end|>\n included (Qwen3: "<think>\nR\n</think>\n\n<tool>…</tool><|im_end|>\n"; tool_calls answer:
  // "<think>\nR\n</think>\n\n<tool_call>\n{…}\n</tool_call><|im_end|>\n"; thinking off: no think block, as
  // the generation prompt holds it). render_prompt(in) + render_target(r) == the template's rendering of
  // model_messages(in) + model_assistant_message(r) without a generation prompt.
  std::string render_target(const std::string& response) const;

  // Model formats: the messages (Hugging Face form) and tools that the model's own template renders to
  // render_prompt(in) — apply_chat_template(model_messages(in), tools=model_tools() or None,
  // add_generation_prompt=True[, enable_thinking=False]) gives the same bytes. A response (protocol text)
  // becomes an assistant message with the response as its content (protocol answer) or with
  // reasoning_content + tool_calls (tool_calls answer). An empty reasoning (and every turn with thinking off)
  // gets reasoning_content "\n": Qwen3's template drops an empty think block from earlier turns but renders
  // "\n" as that same empty block, so each turn reads as it was generated and prompts stay append-only.
  std::vector<TemplateMessage> model_messages(const PromptInput& in) const;
  TemplateMessage model_assistant_message(const std::string& response) const;
  nlohmann::json model_tools() const;  // the catalog for Qwen3's tool_calls answer, else null
  // Generated text (what follows render_prompt) back to the protocol text parse_response reads: the tool_calls
  // answer's <tool_call>…</tool_call> become <tool>…</tool>, thinking off gets an empty <think></think> in
  // front; Qwen3's newlines around the blocks are whitespace the parser already skips. Identity for russ and
  // smollm2.
  std::string to_protocol(const std::string& generated) const;

  const std::string& system_prompt() const { return system_; }

  // Tokens the tokenizer must keep whole (user-defined symbols).
  static std::vector<std::string> special_tokens();
  static constexpr const char* kImStart = "<|im_start|>";
  static constexpr const char* kImEnd = "<|im_end|>";

 private:
  std::string render_message(const ChatMessage& m) const;
  TemplateMessage model_message(const ChatMessage& m) const;  // text-form message -> template message
  std::string render_model(const std::vector<TemplateMessage>& msgs, bool add_generation_prompt) const;

  TemplateKind kind_;
  ChatFormat format_ = ChatFormat::Russ;
  bool tool_calls_ = false;  // Qwen3's tool_calls answer
  bool thinking_ = true;
  int max_history_;
  nlohmann::json tools_;
  std::string system_;
};

}  // namespace russ

// OpenAIClient — a chat-completions client for any OpenAI-compatible server (vLLM, llama.cpp server,
// LM Studio, …): base URL, model and API key from config or environment; per-request timeout; retries with
// exponential backoff on connection errors, timeouts, 429 and 5xx; bounded concurrency for batches. Replies
// are normalised to the agent protocol text (`<think>…</think><tool>{…}</tool>`), whether the server
// answered in content or in OpenAI `tool_calls`. Never throws for a bad reply: the error is in the result.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/config.h"

namespace russ {

struct OpenAIClientConfig {
  std::string base_url = "http://127.0.0.1:8000/v1";
  std::string model = "Qwen3-30B-A3B-Instruct-2507";
  std::string api_key;        // "" -> $RUSS_TEACHER_API_KEY, then $OPENAI_API_KEY, then none
  double timeout_s = 120.0;   // per attempt (connect + read)
  int max_retries = 3;        // retries after the first attempt
  double backoff_s = 1.0;     // delay before the first retry; doubled each retry (+ up to 25% jitter)
  int concurrency = 4;        // requests in flight at once in chat_many
  double temperature = 0.2;
  int max_tokens = 512;
  bool send_tools = true;     // pass the catalog as OpenAI `tools`
};
void read_config(ConfigReader& r, OpenAIClientConfig& c);
nlohmann::json to_json(const OpenAIClientConfig& c);  // api_key is never written

struct ChatReply {
  bool ok = false;
  std::string text;        // normalised protocol text (when ok)
  std::string raw;         // raw response body of the last attempt (for debugging)
  std::string error;       // what went wrong (when !ok)
  int http_status = 0;     // of the last attempt; 0 = no HTTP response
  int attempts = 0;
  double latency_s = 0;    // wall time including retries
};

class OpenAIClient {
 public:
  explicit OpenAIClient(OpenAIClientConfig cfg);

  ChatReply chat(const nlohmann::json& messages, const nlohmann::json& tools = nlohmann::json()) const;
  // Runs every request with at most `concurrency` in flight; results in input order.
  std::vector<ChatReply> chat_many(const std::vector<nlohmann::json>& messages, const nlohmann::json& tools = nlohmann::json()) const;

  // Turns a chat-completions response body into protocol text; returns false with `error` set if malformed.
  static bool normalise_reply(const std::string& body, std::string& text, std::string& error);

  const OpenAIClientConfig& config() const { return cfg_; }

 private:
  OpenAIClientConfig cfg_;
  std::string scheme_host_port_;
  std::string path_prefix_;
  std::string api_key_;
};

}  // namespace russ

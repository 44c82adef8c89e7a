// OpenAI-compatible HTTP server (cpp-httplib) over a ChatEngine — what `russ serve` exposes so that agent
// code speaking this API (RUSSAgent's orchestrator among it) can use the tuned model:
//   GET  /v1/models             the one model
//   POST /v1/chat/completions   messages (+ tools) → the model's <think>/<tool> answer as `tool_calls`
//                               (content = the reasoning); "stream": true sends the same as SSE chunks
//   GET  /health
// Binds 127.0.0.1 unless told otherwise, optional API key (Authorization: Bearer), limits on request size,
// message count and max_tokens; concurrent clients are served by a thread pool and the engine is called
// under one FIFO lock (one model, serialised, first come first served). Malformed requests get a 4xx
// OpenAI-style error, never a crash; 500 only when russ itself fails.
// Hostile clients: a request's headers and body must arrive within `request_timeout_s` of its first byte
// (slow clients cannot hold a worker), bodies larger than `max_body_bytes` are refused with 413 whether sent
// with Content-Length or chunked (at most that much is read), and JSON nested deeper than kMaxJsonDepth,
// numbers beyond a double and ill-formed UTF-8 are 400 before anything recursive sees them.
// Torch-free: the model is behind ChatEngine (runtime/bundle_model.h implements it).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "datasets/chat_template.h"
#include "reward/catalog.h"

namespace russ::rt {

struct CompletionRequest {
  std::vector<ChatMessage> messages;  // text form: assistant content = full response text; system first
  int max_tokens = 320;
  bool constrained = true;            // tool-call constrained decoding
  double temperature = 0;             // 0 = greedy
  uint64_t seed = 0;
};

struct CompletionOutput {
  std::string text;                   // the response text (<think>…</think><tool>…</tool>)
  int prompt_tokens = 0, completion_tokens = 0;
  std::string finish_reason;          // eos | stop | length | constraint
};

class ChatEngine {
 public:
  virtual ~ChatEngine() = default;
  virtual std::string model_id() const = 0;
  virtual std::string system_prompt() const = 0;  // what the model was trained with
  virtual int context_tokens() const = 0;          // prompt + completion limit
  // May throw russ::Error for requests the model cannot take (e.g. too long): answered with 400.
  virtual CompletionOutput complete(const CompletionRequest& r) = 0;
};

struct ServerOptions {
  std::string host = "127.0.0.1";
  int port = 8000;                    // 0 = any free port
  std::string api_key;                // "" = no authentication
  size_t max_body_bytes = 1 << 20;    // larger requests: 413
  int max_messages = 256;
  int max_tokens_limit = 1024;        // larger max_tokens: 400
  int default_max_tokens = 320;
  int threads = 64;                   // connection workers (cheap while waiting; the model is one lock anyway)
  double request_timeout_s = 10;      // headers + body of one request must arrive within this; else closed
  double idle_timeout_s = 5;          // a kept-alive connection waits this long for its next request
  bool keep_client_system = false;    // false: the bundle's system prompt replaces the client's
};

class OpenAIServer {
 public:
  OpenAIServer(ChatEngine& engine, const ToolCatalog& catalog, ServerOptions opt);
  ~OpenAIServer();
  int bind();      // returns the bound port; throws russ::Error when the address is taken
  void serve();    // blocks until stop()
  void stop();
  // The chat-completions handler itself: (status, JSON body) for a request body (tests, bench).
  std::pair<int, nlohmann::json> chat(const std::string& body);
  // Milliseconds per answered completion (request parsed → validated tool call), in arrival order.
  std::vector<double> latencies_ms() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace russ::rt

// libFuzzer harness: the chat-completions handler (OpenAIServer::chat, the function every HTTP request body goes
// through) over a canned engine. Any body gets 200 or a 4xx with an OpenAI-style JSON error; a 500 (russ at
// fault), an exception or a crash is a finding. The socket layer (deadlines, 413) is covered by test_server.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "reward/catalog.h"
#include "runtime/openai_server.h"

namespace {
class CannedEngine : public russ::rt::ChatEngine {
 public:
  std::string model_id() const override { return "russ-fuzz"; }
  std::string system_prompt() const override { return "You are russ."; }
  int context_tokens() const override { return 4096; }
  russ::rt::CompletionOutput complete(const russ::rt::CompletionRequest&) override {
    return {"<think>ok</think><tool>{\"name\": \"finish\", \"arguments\": {\"status\": \"success\"}}</tool>", 1, 1, "eos"};
  }
};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const russ::ToolCatalog catalog = russ::ToolCatalog::load(std::string(RUSS_FUZZ_HANDBOOK) + "/tools.json");
  static CannedEngine engine;
  static russ::rt::OpenAIServer server(engine, catalog, russ::rt::ServerOptions{});
  const auto [status, body] = server.chat(std::string(reinterpret_cast<const char*>(data), size));
  if (status == 500 || !(status == 200 || (status >= 400 && status < 500))) std::abort();
  if (!body.is_object() || (status != 200 && !body.contains("error"))) std::abort();
  return 0;
}

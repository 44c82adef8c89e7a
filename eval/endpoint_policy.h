// EndpointPolicy — any LLM served behind an OpenAI-compatible chat-completions API (vLLM, llama.cpp's server,
// `russ serve`) as an evaluation policy, so `russ eval --endpoint URL --model NAME` puts a served model on the
// same table as the in-process rows. Each step sends the history as OpenAI messages (ChatTemplate::
// openai_messages: system prompt, task + retrieved guideline, earlier calls as assistant tool_calls and their
// observations as tool messages) with the catalog as `tools`, greedy; the reply — tool_calls or a
// <think>/<tool> text — is normalised to the protocol text the grader parses (datasets/openai_client.h).
// A reply the grader cannot use is the model's fault and scores as an invalid step; a server that cannot be
// reached, refuses the key or the model name, or keeps failing after the client's retries ends the evaluation
// with an error naming the URL — an outage must never read as a bad model. Torch-free (russ_eval_core).
#pragma once

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "datasets/chat_template.h"
#include "datasets/openai_client.h"
#include "eval/evaluate.h"

namespace russ {

struct EndpointPolicyOptions {
  OpenAIClientConfig client;          // base_url, model, api_key, timeout, retries, concurrency, max_tokens
  ChatTemplateConfig chat_template;   // which system prompt and message form the server is sent
};

class EndpointPolicy : public BatchPolicy {
 public:
  // tools_openai: ToolCatalog::openai_tools(). Temperature is forced to 0 (the evaluation is greedy).
  EndpointPolicy(const nlohmann::json& tools_openai, EndpointPolicyOptions opt);
  std::string name() const override;
  std::string respond(const rt::History& h) override;
  // At most client.concurrency requests in flight; replies in input order.
  std::vector<std::string> respond_batch(const std::vector<const rt::History*>& histories) override;
  // The OpenAI messages one history is sent as.
  nlohmann::json messages(const rt::History& h) const;
  // requests, malformed_replies (answered 200 but unusable: scored invalid), mean_latency_s.
  nlohmann::json stats() const;

 private:
  std::string take(const ChatReply& r);  // the reply's text, or "" for a malformed one; throws on outages

  EndpointPolicyOptions opt_;
  nlohmann::json tools_;
  ChatTemplate tmpl_;
  OpenAIClient client_;
  std::atomic<long> requests_{0}, malformed_{0};
  std::atomic<long long> latency_us_{0};
};

}  // namespace russ

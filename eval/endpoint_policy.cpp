// EndpointPolicy (see endpoint_policy.h).
#include "eval/endpoint_policy.h"

#include "common/error.h"

namespace russ {

namespace {

PromptInput prompt_of(const rt::History& h) {
  PromptInput in;
  in.query = h.task;
  if (h.guideline) in.guideline = h.guideline->render();
  for (const auto& s : h.steps) in.history.push_back({s.response, s.observation});
  return in;
}

OpenAIClientConfig greedy(OpenAIClientConfig c) {
  c.temperature = 0;
  return c;
}

}  // namespace

EndpointPolicy::EndpointPolicy(const nlohmann::json& tools_openai, EndpointPolicyOptions opt)
    : opt_(std::move(opt)),
      tools_(tools_openai),
      tmpl_(opt_.chat_template, tools_openai),
      client_(greedy(opt_.client)) {
  if (opt_.client.model.empty()) fail("an endpoint evaluation needs the served model's name", "pass --model NAME");
}

std::string EndpointPolicy::name() const { return "endpoint:" + opt_.client.base_url + " model " + opt_.client.model; }

nlohmann::json EndpointPolicy::messages(const rt::History& h) const { return tmpl_.openai_messages(prompt_of(h)); }

std::string EndpointPolicy::take(const ChatReply& r) {
  ++requests_;
  latency_us_ += static_cast<long long>(r.latency_s * 1e6);
  if (r.ok) return r.text;
  // Answered 200 with a body that is no usable reply: the model's output, scored as an invalid step.
  if (r.http_status == 200) {
    ++malformed_;
    return "";
  }
  fail(opt_.client.base_url + ": " + r.error + " (after " + std::to_string(r.attempts) + " attempt" +
           (r.attempts == 1 ? "" : "s") + ")",
       r.http_status == 401 ? "set the key's variable (--api-key-env)"
       : r.http_status == 404 ? "check --model against the server's GET /v1/models"
                              : "is the server up at that URL?");
}

std::string EndpointPolicy::respond(const rt::History& h) { return take(client_.chat(messages(h), tools_)); }

std::vector<std::string> EndpointPolicy::respond_batch(const std::vector<const rt::History*>& histories) {
  std::vector<nlohmann::json> msgs;
  msgs.reserve(histories.size());
  for (const rt::History* h : histories) msgs.push_back(messages(*h));
  const std::vector<ChatReply> replies = client_.chat_many(msgs, tools_);
  std::vector<std::string> out;
  out.reserve(replies.size());
  for (const ChatReply& r : replies) out.push_back(take(r));
  return out;
}

nlohmann::json EndpointPolicy::stats() const {
  const long n = requests_.load();
  return {{"requests", n},
          {"malformed_replies", malformed_.load()},
          {"mean_latency_s", n ? static_cast<double>(latency_us_.load()) * 1e-6 / static_cast<double>(n) : 0.0}};
}

}  // namespace russ

// EndpointPolicy against the real OpenAI-compatible server (russ serve's HTTP layer) on loopback, torch-free:
// a scripted engine answers as a function of the history it is sent, and the same function as an in-process
// policy must give the same evaluation — every response, step-wise accuracy, success and validity — so the
// messages carry the history faithfully both ways. Outages and a refused key end the evaluation with an error
// naming the URL instead of scoring as a bad model.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <memory>
#include <thread>

#include "common/error.h"
#include "eval/endpoint_policy.h"
#include "eval/evaluate.h"
#include "guidelines/handbook.h"
#include "runtime/openai_server.h"

using namespace russ;
using nlohmann::json;

namespace {

const Handbook& handbook() {
  static const Handbook hb = Handbook::load(RUSS_DEFAULT_HANDBOOK);
  return hb;
}

// Step k of an episode (k = the steps so far): k = 0 a text with no call (an invalid step), k = 1, 2 voice
// guidance for a breath hold, then finish.
std::string scripted(size_t k) {
  if (k == 0) return "I will start now.";
  if (k < 3) return "<think>breath</think><tool>{\"name\": \"voice_guidance\", \"arguments\": {\"instruction\": \"hold_breath\"}}</tool>";
  return "<think>done</think><tool>{\"name\": \"finish\", \"arguments\": {\"status\": \"success\"}}</tool>";
}

class ScriptedEngine : public rt::ChatEngine {
 public:
  std::string model_id() const override { return "scripted"; }
  std::string system_prompt() const override { return "You are russ."; }
  int context_tokens() const override { return 1 << 20; }
  rt::CompletionOutput complete(const rt::CompletionRequest& r) override {
    size_t k = 0;
    for (const auto& m : r.messages) k += m.role == "assistant";
    ++calls;
    if (r.messages.size() >= 2 && r.messages[1].content.rfind("Task: ", 0) != 0) ++bad_task;
    return {scripted(k), 10, 5, "eos"};
  }
  std::atomic<int> calls{0}, bad_task{0};
};

class ScriptedPolicy : public rt::Policy {
 public:
  std::string name() const override { return "scripted"; }
  std::string respond(const rt::History& h) override { return scripted(h.steps.size()); }
};

struct LiveServer {
  ScriptedEngine engine;
  std::unique_ptr<rt::OpenAIServer> server;
  std::thread thread;
  int port = 0;
  explicit LiveServer(rt::ServerOptions opt = {}) {
    opt.port = 0;
    server = std::make_unique<rt::OpenAIServer>(engine, handbook().catalog, opt);
    port = server->bind();
    thread = std::thread([this] { server->serve(); });
  }
  ~LiveServer() {
    server->stop();
    thread.join();
  }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port) + "/v1"; }
};

EndpointPolicyOptions options(const std::string& url, const std::string& key = "") {
  EndpointPolicyOptions o;
  o.client.base_url = url;
  o.client.model = "scripted";
  o.client.api_key = key;
  o.client.max_retries = 0;
  o.client.timeout_s = 10;
  return o;
}

EvalOptions small_eval() {
  EvalOptions e;
  e.guidelines = {handbook().split("heldout").front()->id};
  e.step_seeds = 1;
  e.success_seeds = 3;
  e.max_episode_steps = 8;
  e.batch_size = 3;
  return e;
}

}  // namespace

TEST(EndpointPolicy, ServedScriptGivesTheSameEvaluationAsTheSameScriptInProcess) {
  LiveServer live;
  EndpointPolicy served(handbook().catalog.openai_tools(), options(live.url()));
  ScriptedPolicy local;
  const EvalRun a = evaluate_policy(handbook(), served, small_eval());
  const EvalRun b = evaluate_policy(handbook(), local, small_eval());
  ASSERT_EQ(a.steps.size(), b.steps.size());
  ASSERT_GT(a.steps.size(), 3u);
  for (size_t i = 0; i < a.steps.size(); ++i) EXPECT_EQ(a.steps[i].response, b.steps[i].response) << "step " << i;
  ASSERT_EQ(a.episodes.size(), 3u);
  EXPECT_EQ(a.summary.step_accuracy.k, b.summary.step_accuracy.k);
  EXPECT_EQ(a.summary.validity.k, b.summary.validity.k);
  EXPECT_LT(a.summary.validity.k, a.summary.validity.n) << "the no-call step must score invalid";
  EXPECT_EQ(a.summary.success.k, b.summary.success.k);
  EXPECT_EQ(a.summary.to_json()["step_accuracy"], b.summary.to_json()["step_accuracy"]);
  EXPECT_EQ(live.engine.bad_task.load(), 0) << "the first user message carries the task and guideline";
  EXPECT_EQ(served.stats()["requests"].get<long>(), live.engine.calls.load());
  EXPECT_EQ(served.stats()["malformed_replies"].get<long>(), 0);
}

TEST(EndpointPolicy, AnUnreachableServerEndsTheEvaluationNamingTheUrl) {
  int port = 0;
  {  // a port that was just free and is closed again
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    socklen_t len = sizeof a;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    port = ntohs(a.sin_port);
    ::close(fd);
  }
  const std::string url = "http://127.0.0.1:" + std::to_string(port) + "/v1";
  EndpointPolicy served(handbook().catalog.openai_tools(), options(url));
  try {
    evaluate_policy(handbook(), served, small_eval());
    FAIL() << "an outage must not score as a model";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(url), std::string::npos) << e.what();
  }
}

TEST(EndpointPolicy, AKeyTheServerRefusesIsAnErrorNotAnInvalidStep) {
  rt::ServerOptions opt;
  opt.api_key = "sekret";
  LiveServer live(opt);
  EndpointPolicy wrong(handbook().catalog.openai_tools(), options(live.url(), "guess"));
  try {
    evaluate_policy(handbook(), wrong, small_eval());
    FAIL() << "a 401 must end the evaluation";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("401"), std::string::npos) << e.what();
  }
  EndpointPolicy right(handbook().catalog.openai_tools(), options(live.url(), "sekret"));
  EXPECT_GT(evaluate_policy(handbook(), right, small_eval()).steps.size(), 0u);
}

TEST(EndpointPolicy, NeedsTheServedModelName) {
  EndpointPolicyOptions o = options("http://127.0.0.1:1/v1");
  o.client.model.clear();
  EXPECT_THROW(EndpointPolicy(handbook().catalog.openai_tools(), o), Error);
}

// End-to-end tests of the teacher client over real HTTP: a cpp-httplib server on 127.0.0.1 started by the
// test plays an OpenAI-compatible endpoint (content replies, tool_calls replies, slow replies, 429/500
// followed by success, malformed bodies, auth), and the teacher judgement classifies what comes back.
#include <gtest/gtest.h>

#include <httplib.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "datasets/openai_client.h"
#include "datasets/teacher.h"
#include "reward/protocol.h"

using namespace russ;
using nlohmann::json;

namespace {

const ToolCatalog& catalog() {
  static const ToolCatalog c = ToolCatalog::load(std::string(RUSS_DEFAULT_HANDBOOK) + "/tools.json");
  return c;
}

const ToolCall kRef{"execute_robot", {{"target", "trajectory"}, {"purpose", "scan"}, {"speed_mm_s", 10}, {"force_n", 8}}};

json completion(const json& message) {
  return {{"id", "cmpl-1"}, {"object", "chat.completion"}, {"choices", json::array({{{"index", 0}, {"message", message}, {"finish_reason", "stop"}}})}};
}

// The fake endpoint: the request's "model" field selects the behaviour.
class FakeServer {
 public:
  FakeServer() {
    svr_.Post("/v1/chat/completions", [this](const httplib::Request& req, httplib::Response& res) {
      ++requests;
      const int now = ++in_flight;
      int prev = max_in_flight.load();
      while (now > prev && !max_in_flight.compare_exchange_weak(prev, now)) {}
      handle(req, res);
      --in_flight;
    });
    port_ = svr_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { svr_.listen_after_bind(); });
    while (!svr_.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ~FakeServer() {
    svr_.stop();
    thread_.join();
  }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/v1"; }

  std::atomic<int> requests{0}, in_flight{0}, max_in_flight{0}, flaky_count{0};
  std::string last_auth;
  json last_body;

 private:
  void handle(const httplib::Request& req, httplib::Response& res) {
    const json body = json::parse(req.body);
    last_body = body;
    last_auth = req.get_header_value("Authorization");
    const std::string mode = body["model"];
    if (mode == "content") {
      res.set_content(completion({{"role", "assistant"}, {"content", render_response("Contact is good, so I sweep.", kRef)}}).dump(), "application/json");
    } else if (mode == "tool_calls") {
      res.set_content(completion({{"role", "assistant"}, {"content", "The guideline asks for a sweep."},
                                  {"tool_calls", json::array({{{"id", "c1"}, {"type", "function"},
                                                               {"function", {{"name", "execute_robot"}, {"arguments", kRef.arguments.dump()}}}}})}})
                          .dump(),
                      "application/json");
    } else if (mode == "slow") {
      std::this_thread::sleep_for(std::chrono::milliseconds(700));
      res.set_content(completion({{"role", "assistant"}, {"content", "late"}}).dump(), "application/json");
    } else if (mode == "flaky500" || mode == "flaky429") {
      if (flaky_count++ < 2) {
        res.status = mode == "flaky500" ? 500 : 429;
        res.set_content("{\"error\": \"busy\"}", "application/json");
      } else {
        res.set_content(completion({{"role", "assistant"}, {"content", render_response("ok", kRef)}}).dump(), "application/json");
      }
    } else if (mode == "not_json") {
      res.set_content("<html>gateway</html>", "text/html");
    } else if (mode == "no_choices") {
      res.set_content("{\"object\": \"chat.completion\", \"choices\": []}", "application/json");
    } else if (mode == "bad_arguments") {
      res.set_content(completion({{"role", "assistant"}, {"content", nullptr},
                                  {"tool_calls", json::array({{{"function", {{"name", "execute_robot"}, {"arguments", "{speed: 10"}}}}})}})
                          .dump(),
                      "application/json");
    } else if (mode == "auth") {
      if (req.get_header_value("Authorization") != "Bearer secret") {
        res.status = 401;
        res.set_content("{\"error\": \"unauthorized\"}", "application/json");
        return;
      }
      res.set_content(completion({{"role", "assistant"}, {"content", render_response("ok", kRef)}}).dump(), "application/json");
    } else if (mode == "concurrency") {
      std::this_thread::sleep_for(std::chrono::milliseconds(60));
      res.set_content(completion({{"role", "assistant"}, {"content", render_response("ok", kRef)}}).dump(), "application/json");
    } else {
      res.status = 404;
    }
  }

  httplib::Server svr_;
  int port_ = 0;
  std::thread thread_;
};

OpenAIClientConfig config_for(const FakeServer& s, const std::string& mode) {
  OpenAIClientConfig c;
  c.base_url = s.url();
  c.model = mode;
  c.timeout_s = 2.0;
  c.max_retries = 3;
  c.backoff_s = 0.01;
  return c;
}

const json kMessages = json::array({{{"role", "user"}, {"content", "scan"}}});

}  // namespace

TEST(TeacherClient, ContentReplyIsReturnedAsProtocolText) {
  FakeServer s;
  const auto r = OpenAIClient(config_for(s, "content")).chat(kMessages, catalog().openai_tools());
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.http_status, 200);
  EXPECT_EQ(r.attempts, 1);
  EXPECT_TRUE(parse_response(r.text, &catalog()).valid());
  EXPECT_EQ(s.last_body["tools"].size(), catalog().tools().size()) << "the catalog is sent as OpenAI tools";
  EXPECT_EQ(s.last_body["messages"], kMessages);
}

TEST(TeacherClient, ToolCallsReplyIsNormalisedToProtocolText) {
  FakeServer s;
  const auto r = OpenAIClient(config_for(s, "tool_calls")).chat(kMessages);
  ASSERT_TRUE(r.ok) << r.error;
  const auto p = parse_response(r.text, &catalog());
  ASSERT_TRUE(p.valid()) << r.text;
  EXPECT_EQ(p.think, "The guideline asks for a sweep.");
  EXPECT_EQ(*p.call, kRef);
}

TEST(TeacherClient, TimeoutIsRetriedThenReported) {
  FakeServer s;
  auto cfg = config_for(s, "slow");
  cfg.timeout_s = 0.2;
  cfg.max_retries = 1;
  const auto t0 = std::chrono::steady_clock::now();
  const auto r = OpenAIClient(cfg).chat(kMessages);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.attempts, 2);
  EXPECT_EQ(r.http_status, 0);
  EXPECT_NE(r.error.find("failed"), std::string::npos) << r.error;
  EXPECT_LT(secs, 1.4) << "the timeout was not applied";
}

TEST(TeacherClient, ServerErrorsAndRateLimitsAreRetriedWithBackoff) {
  for (const char* mode : {"flaky500", "flaky429"}) {
    FakeServer s;
    const auto r = OpenAIClient(config_for(s, mode)).chat(kMessages);
    EXPECT_TRUE(r.ok) << mode << ": " << r.error;
    EXPECT_EQ(r.attempts, 3) << mode;
    EXPECT_EQ(s.requests.load(), 3) << mode;
  }
}

TEST(TeacherClient, MalformedRepliesAreErrorsNotCrashes) {
  FakeServer s;
  for (const char* mode : {"not_json", "no_choices", "bad_arguments"}) {
    const auto r = OpenAIClient(config_for(s, mode)).chat(kMessages);
    EXPECT_FALSE(r.ok) << mode;
    EXPECT_EQ(r.attempts, 1) << mode << ": malformed replies are not retried";
    EXPECT_FALSE(r.error.empty()) << mode;
  }
}

TEST(TeacherClient, ApiKeyIsSentAsBearerAndAuthFailuresAreNotRetried) {
  FakeServer s;
  auto cfg = config_for(s, "auth");
  const auto denied = OpenAIClient(cfg).chat(kMessages);
  EXPECT_FALSE(denied.ok);
  EXPECT_EQ(denied.http_status, 401);
  EXPECT_EQ(denied.attempts, 1);
  EXPECT_NE(denied.error.find("API key"), std::string::npos);
  cfg.api_key = "secret";
  EXPECT_TRUE(OpenAIClient(cfg).chat(kMessages).ok);
  EXPECT_EQ(s.last_auth, "Bearer secret");
}

TEST(TeacherClient, ConnectionRefusedIsReported) {
  OpenAIClientConfig c;
  c.base_url = "http://127.0.0.1:1/v1";
  c.max_retries = 1;
  c.backoff_s = 0.01;
  c.timeout_s = 0.5;
  const auto r = OpenAIClient(c).chat(kMessages);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.attempts, 2);
}

TEST(TeacherClient, BatchRespectsTheConcurrencyBound) {
  FakeServer s;
  auto cfg = config_for(s, "concurrency");
  cfg.concurrency = 3;
  const auto replies = OpenAIClient(cfg).chat_many(std::vector<json>(12, kMessages));
  ASSERT_EQ(replies.size(), 12u);
  for (const auto& r : replies) EXPECT_TRUE(r.ok) << r.error;
  EXPECT_LE(s.max_in_flight.load(), 3);
  EXPECT_GE(s.max_in_flight.load(), 2) << "requests were not concurrent";
}

TEST(TeacherClient, BadBaseUrlIsAClearError) {
  OpenAIClientConfig c;
  c.base_url = "localhost:8000";
  EXPECT_THROW(OpenAIClient{c}, Error);
}

TEST(TeacherJudge, ClassifiesAcceptedRepairedRejected) {
  const ToolCatalog& cat = catalog();
  EXPECT_EQ(judge_teacher_response(render_response("ok", kRef), kRef, cat).verdict, TeacherVerdict::Accepted);
  // right call, text after the block -> repaired, reasoning kept
  const auto rep = judge_teacher_response(render_response("sweep now", kRef) + " Hope this helps!", kRef, cat);
  EXPECT_EQ(rep.verdict, TeacherVerdict::Repaired);
  EXPECT_EQ(rep.response, render_response("sweep now", kRef));
  // 10.0 for 10 and force within tolerance -> repaired to the reference spelling
  ToolCall close = kRef;
  close.arguments["force_n"] = 8.5;
  EXPECT_EQ(judge_teacher_response(render_response("x", close), kRef, cat).verdict, TeacherVerdict::Repaired);
  // wrong value, wrong tool, garbage -> rejected
  ToolCall wrong = kRef;
  wrong.arguments["force_n"] = 12;
  EXPECT_EQ(judge_teacher_response(render_response("x", wrong), kRef, cat).verdict, TeacherVerdict::Rejected);
  EXPECT_EQ(judge_teacher_response(render_response("x", ToolCall{"finish", {{"status", "success"}}}), kRef, cat).verdict,
            TeacherVerdict::Rejected);
  EXPECT_EQ(judge_teacher_response("I am not sure.", kRef, cat).verdict, TeacherVerdict::Rejected);
  TeacherStats st;
  st.add(TeacherVerdict::Accepted);
  st.add(TeacherVerdict::Rejected);
  EXPECT_EQ(st.to_json()["accepted"], 1);
  EXPECT_EQ(st.to_json()["rejected"], 1);
}

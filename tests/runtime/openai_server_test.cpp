// Hostile-client tests of the OpenAI-compatible server (issue 22), torch-free: a canned ChatEngine behind the
// real HTTP server on loopback. One test per class — deep arguments (object and string), malformed bodies
// (400 with a JSON error body, never 500), oversized bodies (Content-Length and chunked: 413 without reading
// them), slow clients (dropped at the request deadline), unknown routes with bodies, and 50 hostile connections
// open while a valid request is answered within a second.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <thread>

#include "common/text.h"
#include "reward/catalog.h"
#include "runtime/openai_server.h"

using namespace russ;
using namespace russ::rt;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

const ToolCatalog& catalog() {
  static const ToolCatalog c = ToolCatalog::load(std::string(RUSS_DEFAULT_HANDBOOK) + "/tools.json");
  return c;
}

// Always answers the same finish call.
class CannedEngine : public ChatEngine {
 public:
  std::string model_id() const override { return "russ-canned"; }
  std::string system_prompt() const override { return "You are russ."; }
  int context_tokens() const override { return 4096; }
  CompletionOutput complete(const CompletionRequest& r) override {
    ++calls;
    return {"<think>done</think><tool>{\"name\": \"finish\", \"arguments\": {\"status\": \"success\"}}</tool>", 10, 5, "eos"};
  }
  std::atomic<int> calls{0};
};

struct LiveServer {
  CannedEngine engine;
  std::unique_ptr<OpenAIServer> server;
  std::thread thread;
  int port = 0;
  explicit LiveServer(ServerOptions opt = {}) {
    opt.port = 0;
    server = std::make_unique<OpenAIServer>(engine, catalog(), opt);
    port = server->bind();
    thread = std::thread([this] { server->serve(); });
  }
  ~LiveServer() {
    server->stop();
    thread.join();
  }
};

// A raw TCP connection to the server: what a hostile client can do that an HTTP library would not.
class RawClient {
 public:
  explicit RawClient(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~RawClient() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool connected() const { return connected_; }
  void shutdown() { ::shutdown(fd_, SHUT_RDWR); }
  // False once the server has closed (or reset) the connection.
  bool send(const std::string& s) {
    size_t off = 0;
    while (off < s.size()) {
      const ssize_t n = ::send(fd_, s.data() + off, s.size() - off, MSG_NOSIGNAL);
      if (n <= 0) return false;
      off += size_t(n);
    }
    return true;
  }
  // Everything the server sends until it closes or `timeout_s` passes.
  std::string receive(double timeout_s) {
    std::string out;
    const auto until = Clock::now() + std::chrono::duration<double>(timeout_s);
    char buf[65536];
    while (Clock::now() < until) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) break;
      out.append(buf, size_t(n));
      if (complete_response(out)) break;
    }
    return out;
  }
  // Has the server closed its side (EOF or reset) within `timeout_s`?
  bool closed_within(double timeout_s) {
    const auto until = Clock::now() + std::chrono::duration<double>(timeout_s);
    char buf[4096];
    while (Clock::now() < until) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      if (::recv(fd_, buf, sizeof buf, 0) <= 0) return true;
    }
    return false;
  }

 private:
  static bool complete_response(const std::string& r) {
    const size_t head = r.find("\r\n\r\n");
    if (head == std::string::npos) return false;
    const size_t cl = text::lower(r.substr(0, head)).find("content-length:");
    if (cl == std::string::npos) return false;
    return r.size() >= head + 4 + std::stoul(r.substr(cl + 15));
  }
  int fd_ = -1;
  bool connected_ = false;
};

int status_of(const std::string& response) {
  if (response.rfind("HTTP/1.1 ", 0) != 0) return -1;
  return std::stoi(response.substr(9, 3));
}

json body_of(const std::string& response) {
  const size_t head = response.find("\r\n\r\n");
  return head == std::string::npos ? json() : json::parse(response.substr(head + 4), nullptr, false);
}

std::string post(const std::string& body, const std::string& extra_headers = "") {
  return "POST /v1/chat/completions HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: " +
         std::to_string(body.size()) + "\r\n" + extra_headers + "\r\n" + body;
}

// One request on a fresh connection: status and JSON body.
std::pair<int, json> ask(int port, const std::string& body, double timeout_s = 10) {
  RawClient c(port);
  if (!c.connected() || !c.send(post(body))) return {-1, json()};
  const std::string r = c.receive(timeout_s);
  return {status_of(r), body_of(r)};
}

json valid_request() {
  return {{"messages", {{{"role", "user"}, {"content", "Scan the left kidney."}}}}};
}

std::string nested(const std::string& open, const std::string& close, size_t depth) {
  std::string s;
  for (size_t i = 0; i < depth; ++i) s += open;
  s += "1";
  for (size_t i = 0; i < depth; ++i) s += close;
  return s;
}

json with_assistant_arguments(const json& arguments) {
  json r = valid_request();
  r["messages"].push_back({{"role", "assistant"},
                           {"tool_calls", {{{"id", "c1"}, {"type", "function"}, {"function", {{"name", "finish"}, {"arguments", arguments}}}}}}});
  r["messages"].push_back({{"role", "tool"}, {"tool_call_id", "c1"}, {"content", "ok"}});
  r["messages"].push_back({{"role", "user"}, {"content", "again"}});
  return r;
}

void expect_json_error(int status, const json& body, int want, const std::string& what) {
  EXPECT_EQ(status, want) << what << " -> " << body.dump().substr(0, 300);
  ASSERT_TRUE(body.is_object() && body.contains("error")) << what;
  EXPECT_FALSE(body["error"]["message"].get<std::string>().empty()) << what;
}

}  // namespace

TEST(ServerHostile, ArgumentsNestedSixtyThousandDeepAre400AndTheServerStaysUp) {
  LiveServer s;
  // as an object: the body itself is too deep
  const std::string deep_object = nested("{\"a\":", "}", 60000);
  const std::string as_object = with_assistant_arguments(json::object()).dump();
  const std::string body_object = as_object.substr(0, as_object.find("\"arguments\":{}")) + "\"arguments\":" + deep_object +
                                  as_object.substr(as_object.find("\"arguments\":{}") + 14);
  ASSERT_LT(body_object.size(), size_t(1) << 20);
  auto [st1, b1] = ask(s.port, body_object);
  expect_json_error(st1, b1, 400, "object");
  // as a JSON string: only the message reader would parse it
  auto [st2, b2] = ask(s.port, with_assistant_arguments(deep_object).dump());
  expect_json_error(st2, b2, 400, "string");
  EXPECT_NE(b2["error"]["message"].get<std::string>().find("nesting deeper than"), std::string::npos) << b2.dump();
  auto [st3, b3] = ask(s.port, valid_request().dump());
  EXPECT_EQ(st3, 200) << b3.dump();
}

TEST(ServerHostile, EveryMalformedBodyIs400WithAJsonErrorNever500) {
  LiveServer s;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"invalid UTF-8", "{\"messages\": [{\"role\": \"user\", \"content\": \"\xff\xfe\"}]}"},
      {"lone surrogate", "{\"messages\": [{\"role\": \"user\", \"content\": \"\\udc00\"}]}"},
      {"1e309", "{\"messages\": [{\"role\": \"user\", \"content\": \"x\"}], \"temperature\": 1e309}"},
      {"10000 digits", "{\"messages\": [{\"role\": \"user\", \"content\": \"x\"}], \"seed\": " + std::string(10000, '3') + "}"},
      {"tool_calls [1]", "{\"messages\": [{\"role\": \"user\", \"content\": \"x\"}, {\"role\": \"assistant\", \"tool_calls\": [1]}]}"},
      {"tool_calls [[]]", "{\"messages\": [{\"role\": \"user\", \"content\": \"x\"}, {\"role\": \"assistant\", \"tool_calls\": [[]]}]}"},
      {"messages [1]", "{\"messages\": [1]}"},
      {"assistant only", "{\"messages\": [{\"role\": \"assistant\", \"content\": \"hello\"}]}"},
      {"system + tool only", "{\"messages\": [{\"role\": \"system\", \"content\": \"s\"}, {\"role\": \"tool\", \"content\": \"t\"}]}"},
      {"tools type 5", "{\"messages\": [{\"role\": \"user\", \"content\": \"x\"}], \"tools\": [{\"type\": 5}]}"},
      {"content parts [1]", "{\"messages\": [{\"role\": \"user\", \"content\": [1]}]}"},
      {"arguments 1e999 string", with_assistant_arguments("{\"status\": 1e999}").dump()},
      {"arguments array", with_assistant_arguments(json::array({1})).dump()},
      {"max_tokens 2^64", "{\"messages\": [{\"role\": \"user\", \"content\": \"x\"}], \"max_tokens\": 18446744073709551615}"},
      {"truncated", "{\"messages\": [{\"role\": \"user\", \"content\": \"x\"}"},
      {"empty", ""},
  };
  for (const auto& [what, body] : cases) {
    auto [status, b] = ask(s.port, body);
    expect_json_error(status, b, 400, what);
  }
  EXPECT_EQ(s.engine.calls.load(), 0);
  // the same through the handler entry point
  for (const auto& [what, body] : cases) EXPECT_EQ(s.server->chat(body).first, 400) << what;
  EXPECT_EQ(ask(s.port, valid_request().dump()).first, 200);
}

TEST(ServerHostile, ContentLengthOverTheLimitIs413WithoutWaitingForTheBody) {
  ServerOptions opt;
  opt.max_body_bytes = 64 * 1024;
  LiveServer s(opt);
  RawClient c(s.port);
  ASSERT_TRUE(c.send("POST /v1/chat/completions HTTP/1.1\r\nHost: x\r\nContent-Length: 1073741824\r\n\r\n"));
  const auto t0 = Clock::now();
  const std::string r = c.receive(5);
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 2.0);
  expect_json_error(status_of(r), body_of(r), 413, "content-length");
}

TEST(ServerHostile, ChunkedBodyOverTheLimitIs413AfterReadingAtMostTheLimit) {
  ServerOptions opt;
  opt.max_body_bytes = 64 * 1024;
  LiveServer s(opt);
  RawClient c(s.port);
  ASSERT_TRUE(c.send("POST /v1/chat/completions HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n"));
  // offer 1 GB in 64 KB chunks; the server must answer and stop reading long before
  const std::string chunk = "10000\r\n" + std::string(0x10000, 'a') + "\r\n";
  size_t sent = 0;
  std::thread writer([&] {
    while (sent < (size_t(1) << 30) && c.send(chunk)) sent += chunk.size();
  });
  const std::string r = c.receive(10);
  c.shutdown();
  expect_json_error(status_of(r), body_of(r), 413, "chunked");
  writer.join();
  EXPECT_LT(sent, size_t(64) << 20) << "the server kept reading";
}

TEST(ServerHostile, SmallChunkedBodiesAreStillAccepted) {
  LiveServer s;
  const std::string body = valid_request().dump();
  std::string req = "POST /v1/chat/completions HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n";
  for (size_t i = 0; i < body.size(); i += 7) {
    const std::string part = body.substr(i, 7);
    char len[16];
    std::snprintf(len, sizeof len, "%zx", part.size());
    req += std::string(len) + "\r\n" + part + "\r\n";
  }
  req += "0\r\n\r\n";
  RawClient c(s.port);
  ASSERT_TRUE(c.send(req));
  const std::string r = c.receive(10);
  EXPECT_EQ(status_of(r), 200) << r.substr(0, 300);
}

TEST(ServerHostile, ASlowClientIsDroppedAtTheRequestDeadline) {
  ServerOptions opt;
  opt.request_timeout_s = 1;
  opt.threads = 2;
  LiveServer s(opt);
  RawClient slow(s.port);
  ASSERT_TRUE(slow.send("POST /v1/chat/completions HTTP/1.1\r\n"));
  // one header line every 300 ms: each read is quick, the request as a whole is not
  const auto t0 = Clock::now();
  bool dropped = false;
  for (int i = 0; i < 20 && !dropped; ++i) {
    if (!slow.send("X-Slow-" + std::to_string(i) + ": 1\r\n")) dropped = true;
    else dropped = slow.closed_within(0.3);
  }
  EXPECT_TRUE(dropped);
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 3.0);
}

TEST(ServerHostile, ABodyForAnotherRouteIsRefusedUnread) {
  LiveServer s;
  RawClient c(s.port);
  ASSERT_TRUE(c.send("POST /v1/models HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\n10000\r\n" + std::string(0x10000, 'b') + "\r\n"));
  const std::string r = c.receive(5);
  expect_json_error(status_of(r), body_of(r), 404, "post elsewhere");
  RawClient put(s.port);
  ASSERT_TRUE(put.send("PUT /v1/chat/completions HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\n\r\nhello"));
  const std::string r2 = put.receive(5);
  expect_json_error(status_of(r2), body_of(r2), 405, "put");
}

TEST(ServerHostile, AValidRequestIsAnsweredWithinASecondWhileFiftyHostileConnectionsAreOpen) {
  ServerOptions opt;
  opt.max_body_bytes = 256 * 1024;
  LiveServer s(opt);
  std::vector<std::unique_ptr<RawClient>> hostile;
  std::atomic<bool> stop{false};
  std::vector<std::thread> feeders;
  const std::string deep = post(nested("[", "]", 60000));
  for (int i = 0; i < 50; ++i) {
    hostile.push_back(std::make_unique<RawClient>(s.port));
    RawClient& h = *hostile.back();
    ASSERT_TRUE(h.connected());
    switch (i % 5) {
      case 0: h.send("POST /v1/chat/completions HTTP/1.1\r\nHost: x\r\n"); break;                        // slow: never finishes
      case 1: h.send(deep.substr(0, deep.size() / 2)); break;                                            // deep, half sent
      case 2: h.send("POST /v1/chat/completions HTTP/1.1\r\nContent-Length: 200000\r\n\r\n" + std::string(1000, 'x')); break;  // huge, stalled
      case 3:                                                                                             // chunked, endless
        h.send("POST /v1/chat/completions HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n");
        feeders.emplace_back([&h, &stop] {
          while (!stop && h.send("1\r\nx\r\n")) std::this_thread::sleep_for(std::chrono::milliseconds(20));
        });
        break;
      case 4: h.send("GARBAGE\r\n\r\n\x01\x02"); break;                                                // malformed
    }
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto t0 = Clock::now();
  auto [status, body] = ask(s.port, valid_request().dump(), 5);
  const double took = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_EQ(status, 200) << body.dump();
  EXPECT_LT(took, 1.0);
  stop = true;
  for (auto& f : feeders) f.join();
  hostile.clear();
  EXPECT_EQ(ask(s.port, valid_request().dump()).first, 200);  // still up afterwards
}

TEST(ServerHostile, AStopBeforeServeStartsListeningIsNotLost) {
  CannedEngine engine;
  for (int round = 0; round < 20; ++round) {  // stop() racing a starting serve(), and stop() before serve()
    ServerOptions opt;
    opt.port = 0;
    OpenAIServer server(engine, catalog(), opt);
    server.bind();
    if (round % 2) server.stop();
    std::thread t([&] { server.serve(); });
    server.stop();
    t.join();  // hangs if either stop() was lost
  }
  SUCCEED();
}

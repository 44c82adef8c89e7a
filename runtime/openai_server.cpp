// The OpenAI-compatible server (see openai_server.h).
#include "runtime/openai_server.h"

#include <httplib.h>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <set>
#include <thread>

#include "common/error.h"
#include "common/json_util.h"
#include "common/text.h"
#include "reward/protocol.h"

namespace russ::rt {

using nlohmann::json;

namespace {

// A request the client got wrong: answered with `status` and an OpenAI-style error body.
struct BadRequest {
  int status;
  std::string message, param, code;
};

// Response bodies: the model's text may hold ill-formed UTF-8 (a token split inside a character); never throw on it.
std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

json error_body(const std::string& message, const std::string& type, const std::string& param, const std::string& code) {
  return {{"error", {{"message", message}, {"type", type}, {"param", param.empty() ? json(nullptr) : json(param)},
                     {"code", code.empty() ? json(nullptr) : json(code)}}}};
}

int int_field(const json& req, const char* key, int def, int lo, int hi) {
  if (!req.contains(key) || req[key].is_null()) return def;
  if (!req[key].is_number_integer()) throw BadRequest{400, std::string("'") + key + "' must be an integer", key, "invalid_type"};
  const long long v = req[key].get<long long>();
  if (v < lo || v > hi)
    throw BadRequest{400, std::string("'") + key + "' must be between " + std::to_string(lo) + " and " + std::to_string(hi), key, "out_of_range"};
  return int(v);
}

std::string new_id(const char* prefix) {
  static std::atomic<uint64_t> counter{0};
  const auto t = std::chrono::system_clock::now().time_since_epoch().count();
  char buf[64];
  std::snprintf(buf, sizeof buf, "%s%llx%04llx", prefix, static_cast<unsigned long long>(t) & 0xffffffffffULL,
                static_cast<unsigned long long>(counter++ & 0xffff));
  return buf;
}

// A FIFO lock: clients get the model in the order they asked for it (std::mutex lets one starve).
class TicketLock {
 public:
  void lock() {
    std::unique_lock<std::mutex> l(mu_);
    const uint64_t mine = next_++;
    cv_.wait(l, [&] { return serving_ == mine; });
  }
  void unlock() {
    std::lock_guard<std::mutex> l(mu_);
    ++serving_;
    cv_.notify_all();
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  uint64_t next_ = 0, serving_ = 0;
};

// ---- connections with deadlines -------------------------------------------------------------------------
//
// cpp-httplib's own socket stream times out each read separately, so a client that sends one header line every
// few seconds holds a worker for as long as it likes, and a chunked body is read without limit. The server below
// runs each connection through a DeadlineStream instead: every read of one request (request line, headers, body)
// must complete before that request's deadline, and no request may read more than a byte budget.

using Clock = std::chrono::steady_clock;

struct ConnectionLimits {
  double request_timeout_s = 10;
  double idle_timeout_s = 5;
  double write_timeout_s = 10;
  size_t request_byte_budget = 0;  // headers + body (with chunk framing) of one request
  size_t keep_alive_max = 20;     // requests per connection
};

class DeadlineStream : public httplib::Stream {
 public:
  // `listening` is the server's socket: INVALID_SOCKET once the server stops, which ends every wait.
  DeadlineStream(int sock, const ConnectionLimits& lim, const std::atomic<socket_t>& listening)
      : sock_(sock), lim_(lim), listening_(listening) {}

  // Waits (at most the idle timeout) for the first byte of the next request, then starts its deadline.
  bool next_request() {
    if (start_ == end_ && !wait(POLLIN, Clock::now() + seconds(lim_.idle_timeout_s))) return false;
    deadline_ = Clock::now() + seconds(lim_.request_timeout_s);
    read_bytes_ = 0;
    close_after_ = false;
    routed_ = false;
    return true;
  }
  // The response must not be followed by another request on this connection (body left unread).
  void close_after_response() { close_after_ = true; }
  // The request line and headers were read and parsed (the pre-routing handler ran). A request that never gets
  // there timed out, ran over its byte budget or was malformed: its connection is closed after the answer.
  void mark_routed() { routed_ = true; }
  bool keep_open() const { return routed_ && !close_after_; }

  bool is_readable() const override { return start_ < end_ || wait(POLLIN, deadline_); }
  bool is_writable() const override { return wait(POLLOUT, Clock::now() + seconds(lim_.write_timeout_s)); }

  ssize_t read(char* ptr, size_t size) override {
    if (start_ == end_) {
      if (read_bytes_ >= lim_.request_byte_budget || !wait(POLLIN, deadline_)) return -1;
      ssize_t n;
      do n = ::recv(sock_, buf_, sizeof buf_, 0);
      while (n < 0 && errno == EINTR);
      if (n <= 0) return n;
      start_ = 0;
      end_ = static_cast<size_t>(n);
      read_bytes_ += static_cast<size_t>(n);
    }
    const size_t k = std::min(size, end_ - start_);
    std::memcpy(ptr, buf_ + start_, k);
    start_ += k;
    return static_cast<ssize_t>(k);
  }

  ssize_t write(const char* ptr, size_t size) override {
    if (!is_writable()) return -1;
    ssize_t n;
    do n = ::send(sock_, ptr, size, MSG_NOSIGNAL);
    while (n < 0 && errno == EINTR);
    return n;
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override { address(true, ip, port); }
  void get_local_ip_and_port(std::string& ip, int& port) const override { address(false, ip, port); }
  socket_t socket() const override { return sock_; }

 private:
  static Clock::duration seconds(double s) {
    return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
  }
  bool wait(short events, Clock::time_point until) const {
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()).count();
      if (left <= 0 || listening_ == INVALID_SOCKET) return false;
      pollfd p{sock_, events, 0};
      const int rc = ::poll(&p, 1, static_cast<int>(std::min<long long>(left, 250)));
      if (rc < 0 && errno == EINTR) continue;
      if (rc < 0) return false;
      if (rc > 0) return (p.revents & (events | POLLHUP | POLLERR)) != 0;
    }
  }
  void address(bool remote, std::string& ip, int& port) const {
    sockaddr_storage a{};
    socklen_t len = sizeof a;
    const int rc = remote ? ::getpeername(sock_, reinterpret_cast<sockaddr*>(&a), &len)
                          : ::getsockname(sock_, reinterpret_cast<sockaddr*>(&a), &len);
    if (rc != 0) return;
    char host[INET6_ADDRSTRLEN] = "";
    if (a.ss_family == AF_INET) {
      const auto* v4 = reinterpret_cast<const sockaddr_in*>(&a);
      ::inet_ntop(AF_INET, &v4->sin_addr, host, sizeof host);
      port = ntohs(v4->sin_port);
    } else if (a.ss_family == AF_INET6) {
      const auto* v6 = reinterpret_cast<const sockaddr_in6*>(&a);
      ::inet_ntop(AF_INET6, &v6->sin6_addr, host, sizeof host);
      port = ntohs(v6->sin6_port);
    }
    ip = host;
  }

  int sock_;
  const ConnectionLimits& lim_;
  const std::atomic<socket_t>& listening_;
  Clock::time_point deadline_ = Clock::now();
  size_t read_bytes_ = 0;
  bool close_after_ = false, routed_ = false;
  char buf_[16384];
  size_t start_ = 0, end_ = 0;
};

// The connection being served on this worker thread (handlers use it to end the connection after a refusal).
thread_local DeadlineStream* current_connection = nullptr;

class GuardedServer : public httplib::Server {
 public:
  ConnectionLimits limits;

 private:
  bool process_and_close_socket(socket_t sock) override {
    DeadlineStream strm(sock, limits, svr_sock_);
    current_connection = &strm;
    bool ok = true, refused = false;
    for (size_t left = limits.keep_alive_max; left > 0 && svr_sock_ != INVALID_SOCKET && strm.next_request(); --left) {
      bool closed = false;
      ok = process_request(strm, left == 1, closed, nullptr);
      refused = !strm.keep_open();
      if (!ok || closed || refused) break;
    }
    current_connection = nullptr;
    if (refused) {
      // The body was left unread: half-close, then discard what the client still sends for a moment, so that it
      // reads the answer (closing with unread data resets the connection and can lose the response).
      ::shutdown(sock, SHUT_WR);
      char sink[16384];
      const auto until = Clock::now() + std::chrono::milliseconds(200);
      size_t drained = 0;
      while (Clock::now() < until && drained < (size_t(1) << 20)) {
        pollfd p{sock, POLLIN, 0};
        if (::poll(&p, 1, 50) <= 0) continue;
        const ssize_t n = ::recv(sock, sink, sizeof sink, 0);
        if (n <= 0) break;
        drained += static_cast<size_t>(n);
      }
    }
    ::shutdown(sock, SHUT_RDWR);
    ::close(sock);
    return ok;
  }
};

}  // namespace

struct OpenAIServer::Impl {
  ChatEngine& engine;
  const ToolCatalog& catalog;
  ServerOptions opt;
  GuardedServer svr;
  std::atomic<bool> stop_requested{false}, in_serve{false};  // stop() before listen() must not be lost
  TicketLock engine_mu;
  mutable std::mutex stats_mu;
  std::vector<double> latencies;
  std::set<std::string> tool_names;
  int port = -1;

  Impl(ChatEngine& e, const ToolCatalog& c, ServerOptions o) : engine(e), catalog(c), opt(std::move(o)) {
    for (const auto& t : catalog.openai_tools()) tool_names.insert(t["function"]["name"].get<std::string>());
  }

  // The validated request as the engine takes it, and whether tools are in play.
  CompletionRequest parse(const json& req, bool& tools_on, bool& stream) {
    if (!req.is_object()) throw BadRequest{400, "the request body must be a JSON object", "", "invalid_body"};
    if (req.contains("model") && !req["model"].is_null()) {
      if (!req["model"].is_string()) throw BadRequest{400, "'model' must be a string", "model", "invalid_type"};
      if (req["model"].get<std::string>() != engine.model_id())
        throw BadRequest{404, "the model '" + text::clip(req["model"].get<std::string>()) + "' does not exist; this server has '" + engine.model_id() + "'",
                         "model", "model_not_found"};
    }
    if (!req.contains("messages") || !req["messages"].is_array() || req["messages"].empty())
      throw BadRequest{400, "'messages' must be a non-empty array", "messages", "invalid_messages"};
    if (req["messages"].size() > size_t(opt.max_messages))
      throw BadRequest{400, "at most " + std::to_string(opt.max_messages) + " messages per request", "messages", "too_many_messages"};
    if (int_field(req, "n", 1, 1, 1) != 1) throw BadRequest{400, "only n = 1 is supported", "n", "unsupported"};
    stream = false;
    if (req.contains("stream") && !req["stream"].is_null()) {
      if (!req["stream"].is_boolean()) throw BadRequest{400, "'stream' must be a boolean", "stream", "invalid_type"};
      stream = req["stream"].get<bool>();
    }
    CompletionRequest r;
    r.max_tokens = int_field(req, "max_completion_tokens", int_field(req, "max_tokens", opt.default_max_tokens, 1, opt.max_tokens_limit),
                             1, opt.max_tokens_limit);
    if (req.contains("temperature") && !req["temperature"].is_null()) {
      if (!req["temperature"].is_number() || req["temperature"].get<double>() < 0 || req["temperature"].get<double>() > 2)
        throw BadRequest{400, "'temperature' must be a number in [0, 2]", "temperature", "out_of_range"};
      r.temperature = req["temperature"].get<double>();
    }
    if (req.contains("seed") && !req["seed"].is_null()) {
      if (!req["seed"].is_number_integer()) throw BadRequest{400, "'seed' must be an integer", "seed", "invalid_type"};
      r.seed = req["seed"].get<uint64_t>();
    }
    // Tools: absent = the bundle's catalog; present = a subset of it by name (the model knows no others).
    tools_on = true;
    if (req.contains("tools") && !req["tools"].is_null()) {
      if (!req["tools"].is_array()) throw BadRequest{400, "'tools' must be an array", "tools", "invalid_type"};
      for (size_t i = 0; i < req["tools"].size(); ++i) {
        const json& t = req["tools"][i];
        const std::string param = "tools[" + std::to_string(i) + "]";
        if (!t.is_object() || !t.contains("type") || t["type"] != "function" || !t.contains("function") ||
            !t["function"].is_object() || !t["function"].contains("name") || !t["function"]["name"].is_string())
          throw BadRequest{400, param + " must be {\"type\": \"function\", \"function\": {\"name\": ...}}", param, "invalid_tool"};
        const std::string name = t["function"]["name"].get<std::string>();
        if (!tool_names.count(name))
          throw BadRequest{400, param + ": the model was trained with no tool named '" + text::clip(name) + "'", param, "unknown_tool"};
      }
    }
    if (req.contains("tool_choice") && !req["tool_choice"].is_null()) {
      const json& c = req["tool_choice"];
      if (c == "none") tools_on = false;
      else if (c != "auto" && c != "required")
        throw BadRequest{400, "'tool_choice' must be \"auto\", \"required\" or \"none\"", "tool_choice", "unsupported"};
    }
    r.constrained = tools_on;
    bool system_seen = false, user_seen = false;
    for (size_t i = 0; i < req["messages"].size(); ++i) {
      const json& raw = req["messages"][i];
      const std::string where = "messages[" + std::to_string(i) + "]";
      check_tool_call_arguments(raw, where);
      ChatMessage m;
      try {
        m = ChatMessage::from_openai(raw);
        if (m.role == "assistant" && m.tool_call) {  // back to the protocol text the model wrote
          m.content = render_response(m.content, *m.tool_call);
          m.tool_call.reset();
        }
      } catch (const std::exception& e) {  // all of it is the client's input: any failure here is a bad request
        throw BadRequest{400, where + ": " + text::utf8_sanitize(e.what()), "messages", "invalid_message"};
      }
      if (m.role == "user") user_seen = true;
      if (m.role == "system") {
        system_seen = true;
        if (!opt.keep_client_system) continue;
      }
      r.messages.push_back(std::move(m));
    }
    if (!user_seen) throw BadRequest{400, "the messages need at least one user turn", "messages", "invalid_messages"};
    if (!opt.keep_client_system || !system_seen) r.messages.insert(r.messages.begin(), ChatMessage{"system", engine.system_prompt(), std::nullopt, ""});
    return r;
  }

  // Arguments sent as a JSON string are parsed again by the message reader: check them as untrusted text first
  // (the body's own nesting limit does not reach inside a string).
  static void check_tool_call_arguments(const json& message, const std::string& where) {
    if (!message.is_object() || !message.contains("tool_calls") || !message["tool_calls"].is_array()) return;
    const json& calls = message["tool_calls"];
    for (size_t k = 0; k < calls.size(); ++k) {
      const json& c = calls[k];
      if (!c.is_object() || !c.contains("function") || !c["function"].is_object()) continue;
      const json& f = c["function"];
      if (!f.contains("arguments") || !f["arguments"].is_string()) continue;
      if (const auto p = json_text_problem(f["arguments"].get_ref<const std::string&>()))
        throw BadRequest{400, where + ".tool_calls[" + std::to_string(k) + "].function.arguments: " + p->message, "messages",
                         "invalid_message"};
    }
  }

  json completion_body(const CompletionOutput& out, bool tools_on) {
    json message = {{"role", "assistant"}};
    std::string finish = out.finish_reason == "length" ? "length" : "stop";
    if (tools_on) {
      const ParsedResponse p = parse_response(out.text, &catalog);
      if (p.call) {
        message["content"] = p.think.empty() ? json(nullptr) : json(p.think);
        message["tool_calls"] = json::array({{{"id", new_id("call_")}, {"type", "function"},
                                              {"function", {{"name", p.call->name}, {"arguments", json_compact(p.call->arguments)}}}}});
        finish = "tool_calls";
      } else {
        message["content"] = out.text;
      }
    } else {
      message["content"] = out.text;
    }
    return {{"id", new_id("chatcmpl-")},
            {"object", "chat.completion"},
            {"created", std::chrono::duration_cast<std::chrono::seconds>(std::chrono::system_clock::now().time_since_epoch()).count()},
            {"model", engine.model_id()},
            {"choices", json::array({{{"index", 0}, {"message", message}, {"finish_reason", finish}}})},
            {"usage", {{"prompt_tokens", out.prompt_tokens}, {"completion_tokens", out.completion_tokens},
                       {"total_tokens", out.prompt_tokens + out.completion_tokens}}}};
  }

  std::pair<int, json> chat(const std::string& body, bool* stream_out) {
    const auto t0 = std::chrono::steady_clock::now();
    try {
      json req;
      std::string why;
      size_t at = 0;
      if (!json_try_parse(body, req, why, &at))
        throw BadRequest{400, "the request body is not valid JSON: " + why + " (byte " + std::to_string(at) + ")", "", "invalid_json"};
      bool tools_on = true, stream = false;
      const CompletionRequest r = parse(req, tools_on, stream);
      if (stream_out) *stream_out = stream;
      CompletionOutput out;
      {
        std::lock_guard<TicketLock> lock(engine_mu);
        try {
          out = engine.complete(r);
        } catch (const Error& e) {
          throw BadRequest{400, e.what(), "messages", "context_length_exceeded"};
        }
      }
      json j = completion_body(out, tools_on);
      {
        std::lock_guard<std::mutex> lock(stats_mu);
        latencies.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      }
      return {200, j};
    } catch (const BadRequest& b) {
      return {b.status, error_body(b.message, b.status == 404 ? "not_found_error" : "invalid_request_error", b.param, b.code)};
    } catch (const std::exception& e) {
      return {500, error_body("internal error: " + text::utf8_sanitize(e.what()), "server_error", "", "internal")};
    }
  }

  bool authorised(const httplib::Request& req, httplib::Response& res) {
    if (opt.api_key.empty()) return true;
    if (req.get_header_value("Authorization") == "Bearer " + opt.api_key) return true;
    res.status = 401;
    res.set_content(dump(error_body("missing or wrong API key (Authorization: Bearer ...)", "authentication_error", "", "invalid_api_key")),
                    "application/json");
    return false;
  }

  // The answer as server-sent events: role + reasoning, the tool call, the finish reason, [DONE].
  static std::string sse(const json& body) {
    const json& choice = body["choices"][0];
    const json& msg = choice["message"];
    json base = {{"id", body["id"]}, {"object", "chat.completion.chunk"}, {"created", body["created"]}, {"model", body["model"]}};
    std::string s;
    auto chunk = [&](const json& delta, const json& finish) {
      json c = base;
      c["choices"] = json::array({{{"index", 0}, {"delta", delta}, {"finish_reason", finish}}});
      s += "data: " + dump(c) + "\n\n";
    };
    chunk({{"role", "assistant"}, {"content", msg["content"]}}, nullptr);
    if (msg.contains("tool_calls")) {
      json tc = msg["tool_calls"];
      tc[0]["index"] = 0;
      chunk({{"tool_calls", tc}}, nullptr);
    }
    chunk(json::object(), choice["finish_reason"]);
    s += "data: [DONE]\n\n";
    return s;
  }

  // Refuses with `status` and leaves the rest of the request unread, so the connection ends after the answer.
  static void refuse(httplib::Response& res, int status, const std::string& message, const std::string& code) {
    res.status = status;
    res.set_content(dump(error_body(message, status == 404 ? "not_found_error" : "invalid_request_error", "", code)),
                    "application/json");
    if (current_connection) current_connection->close_after_response();
  }

  // The body of a POST, read to at most max_body_bytes whatever its framing (Content-Length or chunked); false
  // (with the refusal in `res`) when it is larger or does not arrive in time.
  bool read_body(const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader, std::string& body) {
    const std::string too_large = "the request body is larger than the server accepts (" + std::to_string(opt.max_body_bytes) + " bytes)";
    if (req.has_header("Content-Length")) {
      const std::string v = req.get_header_value("Content-Length");
      errno = 0;
      char* end = nullptr;
      const unsigned long long n = std::strtoull(v.c_str(), &end, 10);
      if (v.empty() || *end != '\0' || errno == ERANGE) {
        refuse(res, 400, "Content-Length is not a number", "invalid_length");
        return false;
      }
      if (n > opt.max_body_bytes) {
        refuse(res, 413, too_large, "413");
        return false;
      }
    }
    bool over = false;
    const bool complete = reader([&](const char* data, size_t len) {
      if (body.size() + len > opt.max_body_bytes) {
        over = true;
        return false;
      }
      body.append(data, len);
      return true;
    });
    if (over) {
      refuse(res, 413, too_large, "413");
      return false;
    }
    if (!complete) {
      refuse(res, 400, "the request body did not arrive complete (within " + text::fmt_num(opt.request_timeout_s) + " s)", "incomplete_body");
      return false;
    }
    return true;
  }

  void routes() {
    svr.set_payload_max_length(opt.max_body_bytes);
    svr.limits.request_timeout_s = opt.request_timeout_s;
    svr.limits.idle_timeout_s = opt.idle_timeout_s;
    svr.limits.write_timeout_s = opt.request_timeout_s;
    // headers, plus the body in chunks of a few bytes each (chunk-size lines cost up to ~6x the data)
    svr.limits.request_byte_budget = (size_t(64) << 10) + 8 * opt.max_body_bytes;
    const int threads = std::max(1, opt.threads);
    svr.new_task_queue = [threads] { return new httplib::ThreadPool(size_t(threads)); };
    svr.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
      std::string what = "unknown";
      try {
        if (ep) std::rethrow_exception(ep);
      } catch (const std::exception& e) {
        what = e.what();
      } catch (...) {
      }
      res.status = 500;
      res.set_content(dump(error_body("internal error: " + text::utf8_sanitize(what), "server_error", "", "internal")), "application/json");
    });
    svr.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty()) return;
      const std::string msg = res.status == 413 ? "the request body is larger than the server accepts"
                              : res.status == 404 ? "no route " + req.method + " " + text::clip(req.path)
                                                  : "request failed";
      res.set_content(dump(error_body(msg, res.status == 404 ? "not_found_error" : "invalid_request_error", "", std::to_string(res.status))),
                      "application/json");
    });
    // Before any body is read: a request with a body for anything but chat completions is refused unread
    // (cpp-httplib would otherwise read it whole, chunked bodies without limit, only to answer 404).
    svr.set_pre_routing_handler([](const httplib::Request& req, httplib::Response& res) {
      if (current_connection) current_connection->mark_routed();
      const bool chat_post = req.method == "POST" && req.path == "/v1/chat/completions";
      const bool body = (req.has_header("Content-Length") && req.get_header_value("Content-Length") != "0") ||
                        req.has_header("Transfer-Encoding");
      if (chat_post || (req.method == "GET" && !body)) return httplib::Server::HandlerResponse::Unhandled;
      refuse(res, req.method == "GET" || req.method == "POST" ? 404 : 405, "no route " + req.method + " " + text::clip(req.path),
             "not_found");
      return httplib::Server::HandlerResponse::Handled;
    });
    svr.Get("/health", [](const httplib::Request&, httplib::Response& res) { res.set_content("{\"status\": \"ok\"}", "application/json"); });
    svr.Get("/v1/models", [this](const httplib::Request& req, httplib::Response& res) {
      if (!authorised(req, res)) return;
      const json body = {{"object", "list"},
                         {"data", json::array({{{"id", engine.model_id()}, {"object", "model"}, {"created", 0}, {"owned_by", "russ"}}})}};
      res.set_content(dump(body), "application/json");
    });
    svr.Post("/v1/chat/completions", [this](const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
      if (!authorised(req, res)) {
        if (current_connection) current_connection->close_after_response();
        return;
      }
      std::string text;
      if (!read_body(req, res, reader, text)) return;
      bool stream = false;
      auto [status, body] = chat(text, &stream);
      res.status = status;
      if (status == 200 && stream) res.set_content(sse(body), "text/event-stream");
      else res.set_content(dump(body), "application/json");
    });
  }
};

OpenAIServer::OpenAIServer(ChatEngine& engine, const ToolCatalog& catalog, ServerOptions opt)
    : impl_(std::make_unique<Impl>(engine, catalog, std::move(opt))) {
  impl_->routes();
}

OpenAIServer::~OpenAIServer() { stop(); }

int OpenAIServer::bind() {
  Impl& I = *impl_;
  I.port = I.opt.port == 0 ? I.svr.bind_to_any_port(I.opt.host) : (I.svr.bind_to_port(I.opt.host, I.opt.port) ? I.opt.port : -1);
  if (I.port < 0) fail("cannot listen on " + I.opt.host + ":" + std::to_string(I.opt.port), "is the port in use? pick another with --port");
  return I.port;
}

void OpenAIServer::serve() {
  Impl& I = *impl_;
  if (I.port < 0) bind();
  I.in_serve = true;
  if (!I.stop_requested) I.svr.listen_after_bind();
  I.in_serve = false;
}

// httplib's stop() does nothing until listen() has started, so a stop() that races a starting serve() waits
// (bounded) for the server to run, and one before serve() makes serve() return at once. In that last case the
// socket bind() opened stays listening (httplib closes it only in its own stop()) until the process ends:
// connections made to it meanwhile wait for their timeout.
void OpenAIServer::stop() {
  Impl& I = *impl_;
  I.stop_requested = true;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (I.in_serve && !I.svr.is_running() && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  if (I.svr.is_running()) I.svr.stop();
}

std::pair<int, json> OpenAIServer::chat(const std::string& body) { return impl_->chat(body, nullptr); }

std::vector<double> OpenAIServer::latencies_ms() const {
  std::lock_guard<std::mutex> lock(impl_->stats_mu);
  return impl_->latencies;
}

}  // namespace russ::rt

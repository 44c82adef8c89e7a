// The OpenAI-compatible server (see openai_server.h).
#include "runtime/openai_server.h"

#include <httplib.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <set>

#include "common/error.h"
#include "common/json_util.h"
#include "reward/protocol.h"

namespace russ::rt {

using nlohmann::json;

namespace {

// A request the client got wrong: answered with `status` and an OpenAI-style error body.
struct BadRequest {
  int status;
  std::string message, param, code;
};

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

}  // namespace

struct OpenAIServer::Impl {
  ChatEngine& engine;
  const ToolCatalog& catalog;
  ServerOptions opt;
  httplib::Server svr;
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
        throw BadRequest{404, "the model '" + req["model"].get<std::string>() + "' does not exist; this server has '" + engine.model_id() + "'",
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
        if (!t.is_object() || t.value("type", "") != "function" || !t.contains("function") || !t["function"].is_object() ||
            !t["function"].contains("name") || !t["function"]["name"].is_string())
          throw BadRequest{400, param + " must be {\"type\": \"function\", \"function\": {\"name\": ...}}", param, "invalid_tool"};
        const std::string name = t["function"]["name"].get<std::string>();
        if (!tool_names.count(name))
          throw BadRequest{400, param + ": the model was trained with no tool named '" + name + "'", param, "unknown_tool"};
      }
    }
    if (req.contains("tool_choice") && !req["tool_choice"].is_null()) {
      const json& c = req["tool_choice"];
      if (c == "none") tools_on = false;
      else if (c != "auto" && c != "required")
        throw BadRequest{400, "'tool_choice' must be \"auto\", \"required\" or \"none\"", "tool_choice", "unsupported"};
    }
    r.constrained = tools_on;
    bool system_seen = false;
    for (size_t i = 0; i < req["messages"].size(); ++i) {
      ChatMessage m;
      try {
        m = ChatMessage::from_openai(req["messages"][i]);
        if (m.role == "assistant" && m.tool_call) {  // back to the protocol text the model wrote
          m.content = render_response(m.content, *m.tool_call);
          m.tool_call.reset();
        }
      } catch (const Error& e) {
        throw BadRequest{400, "messages[" + std::to_string(i) + "]: " + e.what(), "messages", "invalid_message"};
      }
      if (m.role == "system") {
        system_seen = true;
        if (!opt.keep_client_system) continue;
      }
      r.messages.push_back(std::move(m));
    }
    if (!opt.keep_client_system || !system_seen) r.messages.insert(r.messages.begin(), ChatMessage{"system", engine.system_prompt(), std::nullopt, ""});
    if (r.messages.size() < 2) throw BadRequest{400, "the messages need at least one user turn", "messages", "invalid_messages"};
    return r;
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
      try {
        req = json::parse(body);
      } catch (const json::parse_error& e) {
        throw BadRequest{400, std::string("the request body is not valid JSON: ") + e.what(), "", "invalid_json"};
      }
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
      return {500, error_body(std::string("internal error: ") + e.what(), "server_error", "", "internal")};
    }
  }

  bool authorised(const httplib::Request& req, httplib::Response& res) {
    if (opt.api_key.empty()) return true;
    if (req.get_header_value("Authorization") == "Bearer " + opt.api_key) return true;
    res.status = 401;
    res.set_content(error_body("missing or wrong API key (Authorization: Bearer ...)", "authentication_error", "", "invalid_api_key").dump(),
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
      s += "data: " + c.dump() + "\n\n";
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

  void routes() {
    svr.set_payload_max_length(opt.max_body_bytes);
    svr.set_read_timeout(30, 0);
    svr.set_write_timeout(30, 0);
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
      res.set_content(error_body("internal error: " + what, "server_error", "", "internal").dump(), "application/json");
    });
    svr.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty()) return;
      const std::string msg = res.status == 413 ? "the request body is larger than the server accepts"
                              : res.status == 404 ? "no route " + req.method + " " + req.path
                                                  : "request failed";
      res.set_content(error_body(msg, res.status == 404 ? "not_found_error" : "invalid_request_error", "", std::to_string(res.status)).dump(),
                      "application/json");
    });
    svr.Get("/health", [](const httplib::Request&, httplib::Response& res) { res.set_content("{\"status\": \"ok\"}", "application/json"); });
    svr.Get("/v1/models", [this](const httplib::Request& req, httplib::Response& res) {
      if (!authorised(req, res)) return;
      const json body = {{"object", "list"},
                         {"data", json::array({{{"id", engine.model_id()}, {"object", "model"}, {"created", 0}, {"owned_by", "russ"}}})}};
      res.set_content(body.dump(), "application/json");
    });
    svr.Post("/v1/chat/completions", [this](const httplib::Request& req, httplib::Response& res) {
      if (!authorised(req, res)) return;
      bool stream = false;
      auto [status, body] = chat(req.body, &stream);
      res.status = status;
      if (status == 200 && stream) res.set_content(sse(body), "text/event-stream");
      else res.set_content(body.dump(), "application/json");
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
  if (impl_->port < 0) bind();
  impl_->svr.listen_after_bind();
}

void OpenAIServer::stop() {
  if (impl_->svr.is_running()) impl_->svr.stop();
}

std::pair<int, json> OpenAIServer::chat(const std::string& body) { return impl_->chat(body, nullptr); }

std::vector<double> OpenAIServer::latencies_ms() const {
  std::lock_guard<std::mutex> lock(impl_->stats_mu);
  return impl_->latencies;
}

}  // namespace russ::rt

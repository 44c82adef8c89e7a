// Implementation of the OpenAI-compatible chat-completions client (cpp-httplib).
#include "datasets/openai_client.h"

#include <httplib.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <random>
#include <thread>

#include "common/error.h"
#include "common/json_util.h"
#include "common/text.h"
#include "reward/protocol.h"

namespace russ {

using nlohmann::json;

void read_config(ConfigReader& r, OpenAIClientConfig& c) {
  r.optional("base_url", c.base_url);
  r.optional("model", c.model);
  r.optional("api_key", c.api_key);
  r.optional("timeout_s", c.timeout_s);
  r.optional("max_retries", c.max_retries);
  r.optional("backoff_s", c.backoff_s);
  r.optional("concurrency", c.concurrency);
  r.optional("temperature", c.temperature);
  r.optional("max_tokens", c.max_tokens);
  r.optional("send_tools", c.send_tools);
  if (!(c.timeout_s > 0)) r.error("timeout_s", "timeout_s must be > 0");
  if (c.max_retries < 0) r.error("max_retries", "max_retries must be >= 0");
  if (c.concurrency < 1) r.error("concurrency", "concurrency must be >= 1");
  if (c.max_tokens < 1) r.error("max_tokens", "max_tokens must be >= 1");
}

json to_json(const OpenAIClientConfig& c) {
  return {{"base_url", c.base_url},       {"model", c.model},         {"timeout_s", c.timeout_s},
          {"max_retries", c.max_retries}, {"backoff_s", c.backoff_s}, {"concurrency", c.concurrency},
          {"temperature", c.temperature}, {"max_tokens", c.max_tokens}, {"send_tools", c.send_tools}};
}

OpenAIClient::OpenAIClient(OpenAIClientConfig cfg) : cfg_(std::move(cfg)) {
  const std::string& u = cfg_.base_url;
  const size_t scheme_end = u.find("://");
  if (scheme_end == std::string::npos || (u.compare(0, scheme_end, "http") != 0 && u.compare(0, scheme_end, "https") != 0))
    fail("teacher base_url '" + u + "' must start with http:// or https://", "e.g. http://127.0.0.1:8000/v1");
  const size_t path_start = u.find('/', scheme_end + 3);
  scheme_host_port_ = path_start == std::string::npos ? u : u.substr(0, path_start);
  path_prefix_ = path_start == std::string::npos ? "" : u.substr(path_start);
  while (!path_prefix_.empty() && path_prefix_.back() == '/') path_prefix_.pop_back();
  api_key_ = cfg_.api_key;
  if (api_key_.empty())
    if (const char* k = std::getenv("RUSS_TEACHER_API_KEY"); k && *k) api_key_ = k;
  if (api_key_.empty())
    if (const char* k = std::getenv("OPENAI_API_KEY"); k && *k) api_key_ = k;
}

bool OpenAIClient::normalise_reply(const std::string& body, std::string& text, std::string& error) {
  json j;
  try {
    j = json::parse(body);
  } catch (const json::parse_error&) {
    error = "the server's reply is not JSON";
    return false;
  }
  if (!j.is_object() || !j.contains("choices") || !j["choices"].is_array() || j["choices"].empty()) {
    error = j.is_object() && j.contains("error") ? "the server returned an error: " + j["error"].dump() : "the reply has no choices";
    return false;
  }
  const json& msg = j["choices"][0].value("message", json());
  if (!msg.is_object()) {
    error = "choices[0] has no message object";
    return false;
  }
  std::string content = msg.contains("content") && msg["content"].is_string() ? msg["content"].get<std::string>() : "";
  std::string reasoning = msg.contains("reasoning_content") && msg["reasoning_content"].is_string() ? msg["reasoning_content"].get<std::string>() : "";
  if (msg.contains("tool_calls") && msg["tool_calls"].is_array() && !msg["tool_calls"].empty()) {
    const json& f = msg["tool_calls"][0].value("function", json());
    if (!f.is_object() || !f.contains("name") || !f["name"].is_string()) {
      error = "tool_calls[0] has no function name";
      return false;
    }
    json args = json::object();
    if (f.contains("arguments")) {
      if (f["arguments"].is_string()) {
        try {
          args = json::parse(f["arguments"].get<std::string>());
        } catch (const json::parse_error&) {
          error = "tool_calls[0].function.arguments is not valid JSON";
          return false;
        }
      } else {
        args = f["arguments"];
      }
    }
    if (!args.is_object()) {
      error = "tool_calls[0].function.arguments is not a JSON object";
      return false;
    }
    // reasoning: explicit reasoning_content, else a <think> block in content, else the content itself
    std::string think = reasoning;
    const size_t a = content.find(kThinkOpen), b = content.find(kThinkClose);
    if (think.empty() && a != std::string::npos && b != std::string::npos && b > a) think = content.substr(a + 7, b - a - 7);
    else if (think.empty()) think = content;
    for (const char* tag : {kThinkOpen, kThinkClose, kToolOpen, kToolClose}) {
      size_t p;
      while ((p = think.find(tag)) != std::string::npos) think.erase(p, std::string(tag).size());
    }
    text = render_response(text::trim(think), ToolCall{f["name"].get<std::string>(), args});
    return true;
  }
  if (content.empty()) {
    error = "the reply has neither content nor tool_calls";
    return false;
  }
  if (!reasoning.empty() && content.find(kThinkOpen) == std::string::npos) content = std::string(kThinkOpen) + reasoning + kThinkClose + content;
  text = content;
  return true;
}

ChatReply OpenAIClient::chat(const json& messages, const json& tools) const {
  ChatReply r;
  const auto t0 = std::chrono::steady_clock::now();
  json req = {{"model", cfg_.model}, {"messages", messages}, {"temperature", cfg_.temperature}, {"max_tokens", cfg_.max_tokens}};
  if (cfg_.send_tools && tools.is_array() && !tools.empty()) req["tools"] = tools;
  const std::string body = req.dump();
  std::mt19937 rng(std::random_device{}());
  double delay = cfg_.backoff_s;
  for (int attempt = 0; attempt <= cfg_.max_retries; ++attempt) {
    if (attempt > 0) {
      std::uniform_real_distribution<double> jitter(0.0, 0.25 * delay);
      std::this_thread::sleep_for(std::chrono::duration<double>(delay + jitter(rng)));
      delay *= 2;
    }
    r.attempts = attempt + 1;
    httplib::Client cli(scheme_host_port_);
    const auto secs = static_cast<time_t>(cfg_.timeout_s);
    const auto usecs = static_cast<time_t>((cfg_.timeout_s - static_cast<double>(secs)) * 1e6);
    cli.set_connection_timeout(secs, usecs);
    cli.set_read_timeout(secs, usecs);
    cli.set_write_timeout(secs, usecs);
    httplib::Headers headers;
    if (!api_key_.empty()) headers.emplace("Authorization", "Bearer " + api_key_);
    auto res = cli.Post((path_prefix_ + "/chat/completions").c_str(), headers, body, "application/json");
    if (!res) {
      r.http_status = 0;
      r.error = "request to " + cfg_.base_url + " failed: " + httplib::to_string(res.error());
      continue;  // connection problems and timeouts are retried
    }
    r.http_status = res->status;
    r.raw = res->body;
    if (res->status == 429 || res->status >= 500) {
      r.error = "server answered HTTP " + std::to_string(res->status);
      continue;
    }
    if (res->status != 200) {
      r.error = "server answered HTTP " + std::to_string(res->status) + (res->status == 401 ? " (check the API key)" : "") +
                ": " + res->body.substr(0, 200);
      break;  // other client errors are not retried
    }
    std::string text, err;
    if (normalise_reply(res->body, text, err)) {
      r.ok = true;
      r.text = text;
      r.error.clear();
    } else {
      r.error = err;  // a malformed reply is reported, not retried
    }
    break;
  }
  r.latency_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

std::vector<ChatReply> OpenAIClient::chat_many(const std::vector<json>& messages, const json& tools) const {
  std::vector<ChatReply> out(messages.size());
  std::atomic<size_t> next{0};
  const size_t workers = std::min<size_t>(static_cast<size_t>(cfg_.concurrency), messages.size());
  std::vector<std::thread> pool;
  for (size_t w = 0; w < workers; ++w) {
    pool.emplace_back([&] {
      for (size_t i = next++; i < messages.size(); i = next++) out[i] = chat(messages[i], tools);
    });
  }
  for (auto& t : pool) t.join();
  return out;
}

}  // namespace russ

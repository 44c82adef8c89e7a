// The compact and full chat templates.
#include "datasets/chat_template.h"

#include <set>

#include "common/error.h"
#include "common/json_util.h"
#include "common/text.h"
#include "reward/protocol.h"

namespace russ {

using nlohmann::json;

json ChatMessage::to_openai() const {
  json j = {{"role", role}};
  if (role == "assistant" && tool_call) {
    j["content"] = content.empty() ? json(nullptr) : json(content);
    j["tool_calls"] = json::array({{{"id", tool_call_id.empty() ? "call_0" : tool_call_id},
                                    {"type", "function"},
                                    {"function", {{"name", tool_call->name}, {"arguments", json_compact(tool_call->arguments)}}}}});
  } else {
    j["content"] = content;
  }
  if (role == "tool") j["tool_call_id"] = tool_call_id.empty() ? "call_0" : tool_call_id;
  return j;
}

ChatMessage ChatMessage::from_openai(const json& j) {
  if (!j.is_object() || !j.contains("role") || !j["role"].is_string()) fail("a message needs a string \"role\"");
  ChatMessage m;
  m.role = j["role"].get<std::string>();
  if (m.role != "system" && m.role != "user" && m.role != "assistant" && m.role != "tool")
    fail("message role '" + m.role + "' is not one of system, user, assistant, tool");
  if (j.contains("content") && !j["content"].is_null()) {
    if (j["content"].is_string()) {
      m.content = j["content"].get<std::string>();
    } else if (j["content"].is_array()) {  // [{"type": "text", "text": ...}, ...]
      for (const auto& part : j["content"]) {
        if (part.is_object() && part.value("type", "") == "text" && part.contains("text") && part["text"].is_string())
          m.content += part["text"].get<std::string>();
        else
          fail("message content parts must be {\"type\": \"text\", \"text\": ...}");
      }
    } else {
      fail("message \"content\" must be a string, an array of text parts, or null");
    }
  }
  if (j.contains("tool_calls") && !j["tool_calls"].is_null()) {
    const json& tc = j["tool_calls"];
    if (!tc.is_array()) fail("\"tool_calls\" must be an array");
    if (!tc.empty()) {
      const json& f = tc[0].value("function", json());
      if (!f.is_object() || !f.contains("name") || !f["name"].is_string()) fail("tool_calls[0].function.name must be a string");
      ToolCall call;
      call.name = f["name"].get<std::string>();
      if (f.contains("arguments")) {
        const json& a = f["arguments"];
        if (a.is_string()) {
          try {
            call.arguments = a.get<std::string>().empty() ? json::object() : json::parse(a.get<std::string>());
          } catch (const json::parse_error&) {
            fail("tool_calls[0].function.arguments is not valid JSON");
          }
        } else {
          call.arguments = a;
        }
        if (!call.arguments.is_object()) fail("tool_calls[0].function.arguments must be a JSON object");
      }
      m.tool_call = call;
      if (tc[0].contains("id") && tc[0]["id"].is_string()) m.tool_call_id = tc[0]["id"].get<std::string>();
    }
  }
  if (j.contains("tool_call_id") && j["tool_call_id"].is_string()) m.tool_call_id = j["tool_call_id"].get<std::string>();
  return m;
}

namespace {

const char* kCompactSystem =
    "You are a robot agent. Follow the guideline step by step, one tool call per turn. Reply with "
    "<think>reasoning</think> then <tool>{\"name\": ..., \"arguments\": {...}}</tool>.";

// "name(required, keys, optional?); ..." — the catalog in a few tokens.
std::string compact_signatures(const json& tools) {
  std::string s;
  for (const auto& t : tools) {
    const json& f = t["function"];
    const json& params = f["parameters"];
    std::vector<std::string> req, opt;
    std::set<std::string> required;
    if (params.contains("required"))
      for (const auto& r : params["required"]) required.insert(r.get<std::string>());
    if (params.contains("properties"))
      for (auto it = params["properties"].begin(); it != params["properties"].end(); ++it)
        (required.count(it.key()) ? req : opt).push_back(required.count(it.key()) ? it.key() : it.key() + "?");
    req.insert(req.end(), opt.begin(), opt.end());
    if (!s.empty()) s += "; ";
    s += f["name"].get<std::string>() + "(" + text::join(req, ", ") + ")";
  }
  return s;
}

const char* kFullPrefix =
    "You are an autonomous robotic ultrasound agent. A robot arm holds a convex abdominal ultrasound probe and an "
    "RGB-D camera. Solve the scanning task step by step: read the retrieved scanning guideline, reason over the "
    "current state and the latest tool observations, and call exactly one tool per turn. Steps may be skipped, "
    "repeated or branched according to the guideline's conditions and the observations. Always answer with your "
    "reasoning inside <think></think> followed by exactly one tool call as JSON inside <tool></tool>: "
    "<think>...</think><tool>{\"name\": <tool-name>, \"arguments\": <args-json-object>}</tool>. Use only the tools "
    "and argument values the tool signatures allow, take every value from the guideline text, and call finish when "
    "the examination is complete or cannot be completed.";

}  // namespace

ChatTemplate::ChatTemplate(const ChatTemplateConfig& cfg, json tools_openai) : max_history_(cfg.max_history_turns), tools_(std::move(tools_openai)) {
  if (cfg.form == "compact") kind_ = TemplateKind::Compact;
  else if (cfg.form == "full") kind_ = TemplateKind::Full;
  else fail("chat template form '" + cfg.form + "' is not compact or full");
  if (max_history_ < 0) fail("max_history_turns must be >= 0");
  if (kind_ == TemplateKind::Compact) {
    system_ = std::string(kCompactSystem) + "\nTools: " + compact_signatures(tools_);
  } else {
    system_ = std::string(kFullPrefix) + "\n\n# Tools\n\nYou are provided with function signatures within <tools></tools> XML tags:\n<tools>";
    for (const auto& t : tools_) system_ += "\n" + t.dump();
    system_ += "\n</tools>";
  }
}

std::string ChatTemplate::version() const {
  std::string v = kind_ == TemplateKind::Compact ? "russ-compact-v1" : "russ-full-v1";
  if (max_history_ > 0) v += "-h" + std::to_string(max_history_);
  return v;
}

std::vector<std::string> ChatTemplate::special_tokens() {
  return {kImStart, kImEnd, kThinkOpen, kThinkClose, kToolOpen, kToolClose, "<tool_response>", "</tool_response>"};
}

std::vector<ChatMessage> ChatTemplate::messages(const PromptInput& in) const {
  std::vector<ChatMessage> out;
  out.push_back({"system", system_, std::nullopt, ""});
  out.push_back({"user", "Task: " + in.query + "\n\n" + in.guideline, std::nullopt, ""});
  size_t first = 0;
  if (max_history_ > 0 && in.history.size() > static_cast<size_t>(max_history_)) first = in.history.size() - max_history_;
  if (first > 0) out.back().content += "\n(" + std::to_string(first) + " earlier steps not shown)";
  for (size_t i = first; i < in.history.size(); ++i) {
    out.push_back({"assistant", in.history[i].response, std::nullopt, ""});
    out.push_back({"tool", in.history[i].observation, std::nullopt, ""});
  }
  return out;
}

json ChatTemplate::openai_messages(const PromptInput& in) const {
  json out = json::array();
  out.push_back({{"role", "system"}, {"content", kind_ == TemplateKind::Full ? std::string(kFullPrefix) : system_}});  // full: tools go separately
  out.push_back({{"role", "user"}, {"content", "Task: " + in.query + "\n\n" + in.guideline}});
  for (size_t i = 0; i < in.history.size(); ++i) {
    const std::string id = "call_" + std::to_string(i);
    const ParsedResponse p = parse_response(in.history[i].response);
    ChatMessage a{"assistant", p.think, p.call, id};
    if (!p.call) a.content = in.history[i].response;
    out.push_back(a.to_openai());
    out.push_back(ChatMessage{"tool", in.history[i].observation, std::nullopt, id}.to_openai());
  }
  return out;
}

std::string ChatTemplate::render_message(const ChatMessage& m) const {
  if (m.role == "tool") {
    if (kind_ == TemplateKind::Full)
      return std::string(kImStart) + "user\n<tool_response>\n" + m.content + "\n</tool_response>" + kImEnd + "\n";
    return std::string(kImStart) + "tool\n" + m.content + kImEnd + "\n";
  }
  return std::string(kImStart) + m.role + "\n" + m.content + kImEnd + "\n";
}

std::string ChatTemplate::render_prompt(const PromptInput& in) const { return render_chat(messages(in)); }

std::string ChatTemplate::render_chat(const std::vector<ChatMessage>& msgs) const {
  std::string s;
  for (const auto& m : msgs) s += render_message(m);
  s += std::string(kImStart) + "assistant\n";
  return s;
}

std::string ChatTemplate::render_target(const std::string& response) const { return response + kImEnd; }

}  // namespace russ

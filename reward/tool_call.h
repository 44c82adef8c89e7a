// ToolCall — the one structured tool call every module passes around: {"name": str, "arguments": object}.
// The parser, the reward, the datasets, the runtime and the server (OpenAI tool_calls) all use this struct.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace russ {

struct ToolCall {
  std::string name;
  nlohmann::json arguments = nlohmann::json::object();

  nlohmann::json to_json() const;
  // Strict: requires {"name": string, "arguments": object} and nothing else; throws russ::Error naming the field.
  static ToolCall from_json(const nlohmann::json& j, const std::string& where = "tool call");
  bool operator==(const ToolCall& o) const;
};

}  // namespace russ

// ToolCall JSON conversion.
#include "reward/tool_call.h"

#include "common/error.h"
#include "common/json_util.h"
#include "common/text.h"

namespace russ {

nlohmann::json ToolCall::to_json() const { return {{"name", name}, {"arguments", arguments}}; }

ToolCall ToolCall::from_json(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) fail(where + ": expected an object {\"name\", \"arguments\"}, found " + json_type_name(j));
  ToolCall c;
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.key() != "name" && it.key() != "arguments")
      fail(where + ": unknown key '" + text::clip(it.key()) + "' (a tool call has only \"name\" and \"arguments\")");
  }
  if (!j.contains("name") || !j["name"].is_string()) fail(where + ": \"name\" must be a string");
  c.name = j["name"].get<std::string>();
  if (j.contains("arguments")) {
    if (!j["arguments"].is_object()) fail(where + ": \"arguments\" must be an object");
    c.arguments = j["arguments"];
  }
  return c;
}

bool ToolCall::operator==(const ToolCall& o) const { return name == o.name && json_equal(arguments, o.arguments); }

}  // namespace russ

// Renderer and never-throwing parser of the <think>/<tool> response protocol.
#include "reward/protocol.h"

#include <algorithm>
#include <cctype>

#include "common/error.h"
#include "common/json_util.h"
#include "common/text.h"

namespace russ {

using nlohmann::json;

const char* parse_status_name(ParseStatus s) {
  switch (s) {
    case ParseStatus::Ok: return "ok";
    case ParseStatus::Empty: return "empty";
    case ParseStatus::NoToolBlock: return "no_tool_block";
    case ParseStatus::UnclosedToolBlock: return "unclosed_tool_block";
    case ParseStatus::InvalidJson: return "invalid_json";
    case ParseStatus::NotAnObject: return "not_an_object";
    case ParseStatus::MissingName: return "missing_name";
    case ParseStatus::BadArguments: return "bad_arguments";
    case ParseStatus::UnknownTool: return "unknown_tool";
    case ParseStatus::SchemaViolation: return "schema_violation";
    case ParseStatus::ExtraTopLevelKeys: return "extra_top_level_keys";
    case ParseStatus::MissingThink: return "missing_think";
    case ParseStatus::UnclosedThink: return "unclosed_think";
    case ParseStatus::TextOutsideBlocks: return "text_outside_blocks";
    case ParseStatus::TextAfterBlock: return "text_after_block";
    case ParseStatus::MultipleToolBlocks: return "multiple_tool_blocks";
  }
  return "unknown";
}

bool parse_status_fatal(ParseStatus s) {
  return s == ParseStatus::Empty || s == ParseStatus::NoToolBlock || s == ParseStatus::UnclosedToolBlock ||
         s == ParseStatus::InvalidJson || s == ParseStatus::NotAnObject || s == ParseStatus::MissingName ||
         s == ParseStatus::BadArguments;
}

std::string render_tool_block(const ToolCall& call) {
  json body = json::object();
  body["name"] = call.name;
  body["arguments"] = call.arguments.is_null() ? json::object() : call.arguments;
  // name first, then arguments: build by hand so the order is fixed regardless of the json map's order
  return std::string(kToolOpen) + "{\"name\": " + json(call.name).dump() + ", \"arguments\": " +
         json_spaced(body["arguments"]) + "}" + kToolClose;
}

std::string render_response(const std::string& think, const ToolCall& call) {
  for (const char* tag : {kThinkOpen, kThinkClose, kToolOpen, kToolClose}) {
    if (think.find(tag) != std::string::npos)
      fail(std::string("reasoning text contains the protocol tag ") + tag, "remove it from the <think> text");
  }
  return std::string(kThinkOpen) + think + kThinkClose + render_tool_block(call);
}

namespace {

bool blank(const std::string& s, size_t b, size_t e) {
  for (size_t i = b; i < e && i < s.size(); ++i)
    if (!std::isspace(static_cast<unsigned char>(s[i]))) return false;
  return true;
}

// Where the JSON value starting at or after `begin` (whitespace skipped) ends, strings skipped, so that a
// "</tool>" inside a string argument is not taken for the end of the block. `begin` itself when the text there
// is not a balanced object or array (the parser then reports what is wrong).
size_t json_value_end(const std::string& s, size_t begin) {
  size_t i = begin;
  while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
  if (i >= s.size() || (s[i] != '{' && s[i] != '[')) return begin;
  size_t depth = 0;
  for (; i < s.size(); ++i) {
    const char ch = s[i];
    if (ch == '"') {
      for (++i; i < s.size() && s[i] != '"'; ++i)
        if (s[i] == '\\') ++i;
      if (i >= s.size()) return begin;
    } else if (ch == '{' || ch == '[') {
      ++depth;
    } else if (ch == '}' || ch == ']') {
      if (--depth == 0) return i + 1;
    }
  }
  return begin;
}

struct Collector {
  ParsedResponse r;
  std::vector<std::pair<ParseStatus, std::string>> found;
  void add(ParseStatus s, const std::string& msg) { found.emplace_back(s, msg); }
  ParsedResponse finish() {
    if (found.empty()) {
      r.status = ParseStatus::Ok;
      return r;
    }
    std::stable_sort(found.begin(), found.end(), [](const auto& a, const auto& b) {
      return static_cast<int>(a.first) < static_cast<int>(b.first);
    });
    r.status = found.front().first;
    r.error = found.front().second;
    for (const auto& f : found) r.problems.push_back(std::string(parse_status_name(f.first)) + ": " + f.second);
    if (parse_status_fatal(r.status)) r.call.reset();
    return r;
  }
};

}  // namespace

ParsedResponse parse_response(const std::string& text, const ToolCatalog* catalog) {
  Collector c;
  if (blank(text, 0, text.size())) {
    c.add(ParseStatus::Empty, "the response is empty");
    return c.finish();
  }

  // <think> … </think>
  size_t cursor = 0;
  const size_t think_open = text.find(kThinkOpen);
  const size_t tool_open = text.find(kToolOpen);
  size_t think_end = std::string::npos;  // index just past </think>
  if (think_open != std::string::npos && (tool_open == std::string::npos || think_open < tool_open)) {
    if (!blank(text, 0, think_open)) c.add(ParseStatus::TextOutsideBlocks, "text before <think>");
    const size_t close = text.find(kThinkClose, think_open);
    if (close == std::string::npos || (tool_open != std::string::npos && close > tool_open)) {
      c.add(ParseStatus::UnclosedThink, "<think> is never closed with </think> before the tool block");
      const size_t body_end = tool_open == std::string::npos ? text.size() : tool_open;
      c.r.think = text::utf8_sanitize(text::trim(text.substr(think_open + 7, body_end - think_open - 7)));
      cursor = body_end;
    } else {
      c.r.think = text::utf8_sanitize(text::trim(text.substr(think_open + 7, close - think_open - 7)));
      think_end = close + 8;
      cursor = think_end;
    }
  } else {
    c.add(ParseStatus::MissingThink, "no <think>…</think> reasoning before the tool call");
  }

  if (tool_open == std::string::npos) {
    c.add(ParseStatus::NoToolBlock, "no <tool> block");
    return c.finish();
  }
  if (think_end != std::string::npos && !blank(text, think_end, tool_open))
    c.add(ParseStatus::TextOutsideBlocks, "text between </think> and <tool>");
  if (think_open == std::string::npos && !blank(text, cursor, tool_open))
    c.add(ParseStatus::TextOutsideBlocks, "text before <tool>");

  const size_t body_begin = tool_open + 6;
  // The block ends at the first </tool> after the JSON value, so a string argument may contain "</tool>".
  const size_t tool_close = text.find(kToolClose, json_value_end(text, body_begin));
  if (tool_close == std::string::npos) {
    c.add(ParseStatus::UnclosedToolBlock, "<tool> is never closed with </tool>");
    return c.finish();
  }
  const size_t after = tool_close + 7;
  if (text.find(kToolOpen, after) != std::string::npos)
    c.add(ParseStatus::MultipleToolBlocks, "more than one <tool> block; only the first is used");
  else if (!blank(text, after, text.size()))
    c.add(ParseStatus::TextAfterBlock, "text after </tool>");

  json j;
  std::string why;
  if (!json_try_parse(std::string_view(text).substr(body_begin, tool_close - body_begin), j, why)) {
    c.add(ParseStatus::InvalidJson, "the tool block is not valid JSON: " + why);
    return c.finish();
  }
  if (!j.is_object()) {
    c.add(ParseStatus::NotAnObject, "the tool block must be a JSON object, found " + json_type_name(j));
    return c.finish();
  }
  if (!j.contains("name") || !j["name"].is_string()) {
    c.add(ParseStatus::MissingName, "the tool call has no string \"name\"");
    return c.finish();
  }
  ToolCall call;
  call.name = j["name"].get<std::string>();
  if (j.contains("arguments")) {
    if (!j["arguments"].is_object()) {
      c.add(ParseStatus::BadArguments, "\"arguments\" must be a JSON object, found " + json_type_name(j["arguments"]));
      return c.finish();
    }
    call.arguments = j["arguments"];
  } else {
    c.add(ParseStatus::SchemaViolation, "the tool call has no \"arguments\" object");
  }
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.key() != "name" && it.key() != "arguments")
      c.add(ParseStatus::ExtraTopLevelKeys, "unexpected top-level key '" + text::clip(it.key()) + "' (only \"name\" and \"arguments\")");
  }
  if (catalog) {
    if (!catalog->find(call.name)) {
      c.add(ParseStatus::UnknownTool, "unknown tool '" + text::clip(call.name) + "'" + text::did_you_mean(call.name, catalog->names()));
    } else {
      for (const auto& v : catalog->validate(call)) c.add(ParseStatus::SchemaViolation, v.message);
    }
  }
  c.r.call = call;
  return c.finish();
}

}  // namespace russ

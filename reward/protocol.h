// The agent's output protocol: a response is `<think>reasoning</think><tool>{"name": ..., "arguments": {...}}</tool>`.
// One renderer and one parser, shared by datasets, rollout, evaluation, runtime and server. The parser never
// throws on any text: it extracts the call when it can and classifies what is wrong.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "reward/catalog.h"
#include "reward/tool_call.h"

namespace russ {

inline constexpr const char* kThinkOpen = "<think>";
inline constexpr const char* kThinkClose = "</think>";
inline constexpr const char* kToolOpen = "<tool>";
inline constexpr const char* kToolClose = "</tool>";

// Ordered from fatal (no call extracted) to cosmetic (call extracted, response still invalid).
enum class ParseStatus {
  Ok,
  // fatal: no usable call
  Empty,               // only whitespace
  NoToolBlock,         // no <tool> tag at all
  UnclosedToolBlock,   // <tool> without </tool>
  InvalidJson,         // the block is not JSON
  NotAnObject,         // JSON, but not an object
  MissingName,         // no string "name"
  BadArguments,        // "arguments" present but not an object
  // call extracted, but the response is invalid
  UnknownTool,         // name not in the catalog
  SchemaViolation,     // arguments break the tool's schema
  ExtraTopLevelKeys,   // keys besides "name" and "arguments"
  MissingThink,        // no <think>…</think> before the tool block
  UnclosedThink,       // <think> without </think>
  TextOutsideBlocks,   // non-whitespace text before <think>, between the blocks
  TextAfterBlock,      // non-whitespace text after </tool>
  MultipleToolBlocks,  // more than one <tool> block (the first is used)
};

const char* parse_status_name(ParseStatus s);
// True for the statuses where no call could be extracted.
bool parse_status_fatal(ParseStatus s);

struct ParsedResponse {
  ParseStatus status = ParseStatus::Empty;
  std::string think;                // reasoning text (trimmed), "" if none
  std::optional<ToolCall> call;     // present unless the status is fatal
  std::string error;                // human-readable description, "" when Ok
  std::vector<std::string> problems;  // every problem found, most severe first

  bool valid() const { return status == ParseStatus::Ok; }
};

// `<think>think</think><tool>{"name": "...", "arguments": {...}}</tool>` with ", " / ": " separators and
// the arguments' keys in sorted order. Reasoning text containing a protocol tag is rejected (russ::Error).
std::string render_response(const std::string& think, const ToolCall& call);
// The tool block alone: `<tool>{...}</tool>`.
std::string render_tool_block(const ToolCall& call);

// Parses any text. With a catalog, also checks the tool name and arguments against it.
ParsedResponse parse_response(const std::string& text, const ToolCatalog* catalog = nullptr);

}  // namespace russ

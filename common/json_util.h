// JSON helpers shared by the protocol, reward, configs and datasets: type names for messages, numeric-aware
// deep equality (1 == 1.0, key order irrelevant), a compact deterministic dump, and the limits every reader of
// untrusted JSON applies before nlohmann's parser runs (json_text_problem, json_try_parse).
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace russ {

using nlohmann::json;

// "string", "integer", "number", "boolean", "object", "array", "null".
std::string json_type_name(const json& v);
// Deep equality where all numbers compare by value (int 10 == float 10.0); strings, booleans, arrays
// and objects compare structurally (object key order never matters). A string never equals a number.
bool json_equal(const json& a, const json& b);
// One-line dump with sorted keys and no spaces after separators, UTF-8 kept as is.
std::string json_compact(const json& v);
// The same, but with ", " and ": " separators (what the protocol renders into model text).
std::string json_spaced(const json& v);

// Untrusted JSON text. nlohmann's parser is iterative, but copying, dumping, comparing and walking a value
// recurse once per nesting level, so a document nested tens of thousands deep would overflow the stack later.
// Every reader of untrusted text (configs, guidelines, predictions, the server, the robot bridge) therefore
// checks the text first with one linear, non-recursive pass.
inline constexpr int kMaxJsonDepth = 256;            // deeper arrays/objects are refused
inline constexpr size_t kMaxJsonNumberLength = 128;  // longer number tokens are refused (no value needs more)

struct JsonTextProblem {
  size_t offset = 0;    // byte offset of the offending character in the text
  std::string message;  // "nesting deeper than 256 levels", "number out of range: 1e999", ...
};

// The first thing in `text` that nlohmann would accept but russ cannot use safely: nesting deeper than
// `max_depth`, a number token longer than kMaxJsonNumberLength characters, or one beyond the range of a double
// (±1.8e308). Strings are skipped (escapes honoured); syntax errors are left to the parser.
std::optional<JsonTextProblem> json_text_problem(std::string_view text, int max_depth = kMaxJsonDepth);

// Parses untrusted JSON and never throws: json_text_problem first, then nlohmann's parser (syntax, ill-formed
// UTF-8 in strings). On failure returns false, with `error` (valid UTF-8, no input bytes echoed raw) and, if
// given, `offset` (byte offset of the problem).
bool json_try_parse(std::string_view text, json& out, std::string& error, size_t* offset = nullptr,
                    int max_depth = kMaxJsonDepth);

}  // namespace russ

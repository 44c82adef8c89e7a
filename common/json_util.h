// JSON helpers shared by the protocol, reward, configs and datasets: type names for messages, numeric-aware
// deep equality (1 == 1.0, key order irrelevant), and a compact deterministic dump.
#pragma once

#include <string>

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

}  // namespace russ

// Structured documents (JSON or YAML) loaded with a map from every JSON pointer to its line, so that any
// later check can report "file:line (pointer): problem" for human-edited files.
#pragma once

#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "common/error.h"

namespace russ {

struct Document {
  std::string file;            // path as given, used in messages
  nlohmann::json value;        // the parsed content (YAML is converted to the same JSON model)
  std::map<std::string, int> lines;  // JSON pointer -> 1-based line where that value starts

  // Location of a pointer; falls back to the nearest enclosing pointer that has a line.
  Location at(const std::string& pointer) const;
};

// Appends an RFC 6901 reference token to a pointer ("~" -> "~0", "/" -> "~1").
std::string pointer_join(const std::string& pointer, const std::string& token);
std::string pointer_join(const std::string& pointer, size_t index);

// What a YAML document may expand to through aliases: at most kYamlValueBudget + kYamlValuesPerByte × (its size
// in bytes) values in all (a file without aliases has fewer values than bytes).
inline constexpr size_t kYamlValueBudget = 10000;
inline constexpr size_t kYamlValuesPerByte = 4;

// Parses JSON text. Every problem becomes russ::Error with file:line:column: syntax, ill-formed UTF-8, nesting
// deeper than kMaxJsonDepth, a number out of range or longer than kMaxJsonNumberLength, a duplicate key.
Document parse_json_document(const std::string& text, const std::string& file);
// Parses YAML text (scalars typed as YAML 1.2 core schema: null, bool, int, float, else string). Refused with
// file:line: ill-formed UTF-8, nesting deeper than kMaxJsonDepth (a self-referencing alias included), more values
// than the alias budget above, numbers beyond 64-bit integers or doubles, duplicate keys.
Document parse_yaml_document(const std::string& text, const std::string& file);
// Reads and parses a file, choosing the parser by extension (.json, .yaml, .yml).
Document load_document(const std::string& path);

}  // namespace russ

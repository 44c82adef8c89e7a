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

// Parses JSON text; syntax errors become russ::Error with file:line:column.
Document parse_json_document(const std::string& text, const std::string& file);
// Parses YAML text (scalars typed as YAML 1.2 core schema: null, bool, int, float, else string).
Document parse_yaml_document(const std::string& text, const std::string& file);
// Reads and parses a file, choosing the parser by extension (.json, .yaml, .yml).
Document load_document(const std::string& path);

}  // namespace russ

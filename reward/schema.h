// A JSON-Schema subset for tool parameters (type, enum, minimum/maximum, minLength/maxLength, required,
// additionalProperties, properties, items, description) — parsed strictly so a catalog typo is an error,
// and a validator whose messages name the argument ("argument 'speed_mm_s': 150 is above the maximum 100").
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/source_map.h"

namespace russ {

struct Schema {
  std::string type;  // "string" | "number" | "integer" | "boolean" | "object" | "array" | "" (any)
  std::string description;
  std::vector<nlohmann::json> enum_values;  // empty: unrestricted
  std::optional<double> minimum, maximum;
  std::optional<size_t> min_length, max_length;
  // objects
  std::map<std::string, Schema> properties;
  std::vector<std::string> required;
  bool additional_properties = true;
  // "x-distinct" (a russ extension): these properties, when all present, must have pairwise different values
  // (plan_trajectory's start and end: a sweep from a landmark to itself is no path).
  std::vector<std::string> distinct;
  // arrays
  std::shared_ptr<Schema> items;

  // Parses `doc.value` at `pointer`; throws russ::Error with file:line for unsupported keywords or bad types.
  static Schema parse(const Document& doc, const std::string& pointer);
  static Schema parse(const nlohmann::json& j);  // same, for in-memory schemas
};

struct SchemaViolation {
  std::string path;     // argument path, e.g. "speed_mm_s" or "waypoints/2/x"
  std::string message;  // full sentence naming the argument
};

// Validates `value` against `schema`; returns every violation (empty = valid).
std::vector<SchemaViolation> validate_schema(const Schema& schema, const nlohmann::json& value,
                                             const std::string& path = "");

}  // namespace russ

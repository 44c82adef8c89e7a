// Strict parsing of the supported JSON-Schema subset and validation with argument-naming messages.
#include "reward/schema.h"

#include <cmath>
#include <set>

#include "common/error.h"
#include "common/json_util.h"
#include "common/text.h"

namespace russ {

using nlohmann::json;

namespace {

const std::vector<std::string> kKeywords = {"type",      "description", "enum",      "minimum",
                                            "maximum",   "minLength",   "maxLength", "properties",
                                            "required",  "additionalProperties", "items", "x-distinct", "x-unit"};
const std::vector<std::string> kTypes = {"string", "number", "integer", "boolean", "object", "array"};

Schema parse_at(const json& j, const std::string& ptr, const Document* doc) {
  auto where = [&](const std::string& p) { return doc ? doc->at(p) : Location{"", 0, 0, p}; };
  if (!j.is_object()) fail(where(ptr), "a schema must be an object, found " + json_type_name(j));
  Schema s;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    const std::string kp = pointer_join(ptr, k);
    const json& v = it.value();
    if (k == "type") {
      if (!v.is_string()) fail(where(kp), "\"type\" must be a string");
      s.type = v.get<std::string>();
      bool ok = false;
      for (const auto& t : kTypes) ok = ok || t == s.type;
      if (!ok) fail(where(kp), "unsupported type '" + s.type + "'" + text::did_you_mean(s.type, kTypes),
                    "use one of: " + text::join(kTypes, ", "));
    } else if (k == "description") {
      if (!v.is_string()) fail(where(kp), "\"description\" must be a string");
      s.description = v.get<std::string>();
    } else if (k == "enum") {
      if (!v.is_array() || v.empty()) fail(where(kp), "\"enum\" must be a non-empty array");
      for (const auto& e : v) s.enum_values.push_back(e);
    } else if (k == "minimum" || k == "maximum") {
      if (!v.is_number()) fail(where(kp), "\"" + k + "\" must be a number");
      (k == "minimum" ? s.minimum : s.maximum) = v.get<double>();
    } else if (k == "minLength" || k == "maxLength") {
      if (!v.is_number_unsigned() && !v.is_number_integer()) fail(where(kp), "\"" + k + "\" must be an integer");
      (k == "minLength" ? s.min_length : s.max_length) = v.get<size_t>();
    } else if (k == "properties") {
      if (!v.is_object()) fail(where(kp), "\"properties\" must be an object");
      for (auto p = v.begin(); p != v.end(); ++p) s.properties[p.key()] = parse_at(p.value(), pointer_join(kp, p.key()), doc);
    } else if (k == "required") {
      if (!v.is_array()) fail(where(kp), "\"required\" must be an array of property names");
      for (const auto& r : v) {
        if (!r.is_string()) fail(where(kp), "\"required\" entries must be strings");
        s.required.push_back(r.get<std::string>());
      }
    } else if (k == "additionalProperties") {
      if (!v.is_boolean()) fail(where(kp), "\"additionalProperties\" must be true or false (schemas are not supported)");
      s.additional_properties = v.get<bool>();
    } else if (k == "x-distinct") {
      if (!v.is_array() || v.size() < 2) fail(where(kp), "\"x-distinct\" must be an array of at least two property names");
      for (const auto& d : v) {
        if (!d.is_string()) fail(where(kp), "\"x-distinct\" entries must be strings");
        s.distinct.push_back(d.get<std::string>());
      }
    } else if (k == "x-unit") {
      // a russ extension: the unit a guideline writes after the value ("mm/s", "N"); the guideline validator
      // requires it there, and grounded decoding takes only numbers written with it (model/tool_constraint.h)
      if (!v.is_string() || v.get<std::string>().empty()) fail(where(kp), "\"x-unit\" must be a non-empty string");
      if (j.contains("type") && j["type"] != "number" && j["type"] != "integer")
        fail(where(kp), "\"x-unit\" applies to numbers only");
    } else if (k == "items") {
      s.items = std::make_shared<Schema>(parse_at(v, kp, doc));
    } else {
      fail(where(kp), "unsupported schema keyword '" + k + "'" + text::did_you_mean(k, kKeywords),
           "supported: " + text::join(kKeywords, ", "));
    }
  }
  for (const auto& r : s.required) {
    if (!s.properties.count(r)) fail(where(pointer_join(ptr, "required")), "required property '" + r + "' is not defined in \"properties\"");
  }
  for (const auto& d : s.distinct)
    if (!s.properties.count(d)) fail(where(pointer_join(ptr, "x-distinct")), "x-distinct property '" + d + "' is not defined in \"properties\"");
  if (!s.enum_values.empty() && !s.type.empty()) {
    for (const auto& e : s.enum_values) {
      const bool ok = (s.type == "string" && e.is_string()) || (s.type == "number" && e.is_number()) ||
                      (s.type == "integer" && e.is_number_integer()) || (s.type == "boolean" && e.is_boolean());
      if (!ok) fail(where(pointer_join(ptr, "enum")), "enum value " + e.dump() + " does not have type " + s.type);
    }
  }
  return s;
}

std::string label(const std::string& path) { return path.empty() ? "the arguments" : "argument '" + path + "'"; }

bool is_integral(const json& v) {
  if (v.is_number_integer() || v.is_number_unsigned()) return true;
  if (v.is_number_float()) {
    const double d = v.get<double>();
    return std::isfinite(d) && d == std::floor(d);
  }
  return false;
}

bool type_ok(const std::string& type, const json& v) {
  if (type.empty()) return true;
  if (type == "string") return v.is_string();
  if (type == "number") return v.is_number();
  if (type == "integer") return is_integral(v);
  if (type == "boolean") return v.is_boolean();
  if (type == "object") return v.is_object();
  if (type == "array") return v.is_array();
  return false;
}

}  // namespace

Schema Schema::parse(const Document& doc, const std::string& pointer) {
  return parse_at(doc.value.at(json::json_pointer(pointer)), pointer, &doc);
}

Schema Schema::parse(const json& j) { return parse_at(j, "", nullptr); }

std::vector<SchemaViolation> validate_schema(const Schema& s, const json& v, const std::string& path) {
  std::vector<SchemaViolation> out;
  auto add = [&](const std::string& msg) { out.push_back({path, label(path) + " " + msg}); };
  if (!type_ok(s.type, v)) {
    std::string found = json_type_name(v);
    if (v.is_string()) found += " \"" + v.get<std::string>() + "\"";
    else if (!v.is_object() && !v.is_array()) found += " " + v.dump();
    add("must be " + std::string(s.type == "integer" || s.type == "array" || s.type == "object" ? "an " : "a ") +
        s.type + ", found " + found);
    return out;
  }
  if (!s.enum_values.empty()) {
    bool found = false;
    std::vector<std::string> names;
    for (const auto& e : s.enum_values) {
      found = found || json_equal(e, v);
      names.push_back(e.is_string() ? e.get<std::string>() : e.dump());
    }
    if (!found) {
      const std::string given = v.is_string() ? v.get<std::string>() : v.dump();
      add("is '" + text::clip(given) + "', not one of: " + text::join(names, ", ") + text::did_you_mean(given, names));
    }
  }
  if (v.is_number()) {
    const double d = v.get<double>();
    if (!std::isfinite(d)) add("must be finite");
    if (s.minimum && d < *s.minimum) add("is " + text::fmt_num(d) + ", below the minimum " + text::fmt_num(*s.minimum));
    if (s.maximum && d > *s.maximum) add("is " + text::fmt_num(d) + ", above the maximum " + text::fmt_num(*s.maximum));
  }
  if (v.is_string()) {
    const size_t n = v.get<std::string>().size();
    if (s.min_length && n < *s.min_length) add("is shorter than " + std::to_string(*s.min_length) + " characters");
    if (s.max_length && n > *s.max_length) add("is longer than " + std::to_string(*s.max_length) + " characters");
  }
  if (v.is_object()) {
    for (const auto& r : s.required) {
      if (!v.contains(r)) {
        const std::string p = path.empty() ? r : path + "/" + r;
        out.push_back({p, "argument '" + p + "' is required but missing"});
      }
    }
    std::vector<std::string> known;
    for (const auto& kv : s.properties) known.push_back(kv.first);
    for (auto it = v.begin(); it != v.end(); ++it) {
      const std::string p = path.empty() ? it.key() : path + "/" + it.key();
      auto prop = s.properties.find(it.key());
      if (prop == s.properties.end()) {
        if (!s.additional_properties)
          out.push_back({p, "argument '" + text::clip(p) + "' is not a parameter of this tool" + text::did_you_mean(it.key(), known)});
        continue;
      }
      auto sub = validate_schema(prop->second, it.value(), p);
      out.insert(out.end(), sub.begin(), sub.end());
    }
  }
  if (v.is_object())
    for (size_t i = 0; i < s.distinct.size(); ++i)
      for (size_t k = i + 1; k < s.distinct.size(); ++k) {
        const std::string &a = s.distinct[i], &b = s.distinct[k];
        if (v.contains(a) && v.contains(b) && json_equal(v.at(a), v.at(b)))
          out.push_back({b, "arguments '" + a + "' and '" + b + "' must differ, both are " + v.at(a).dump()});
      }
  if (v.is_array() && s.items) {
    for (size_t i = 0; i < v.size(); ++i) {
      auto sub = validate_schema(*s.items, v[i], (path.empty() ? "" : path + "/") + std::to_string(i));
      out.insert(out.end(), sub.begin(), sub.end());
    }
  }
  return out;
}

}  // namespace russ

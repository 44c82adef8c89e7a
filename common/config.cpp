// Implementation of ConfigReader's strict conversions and unknown-key detection.
#include "common/config.h"

#include <cmath>
#include <limits>

#include "common/json_util.h"

namespace russ {

ConfigReader::ConfigReader(const Document& doc, std::string pointer) : doc_(&doc), ptr_(std::move(pointer)) {
  obj_ = &doc.value.at(nlohmann::json::json_pointer(ptr_));
  if (!obj_->is_object()) {
    fail(doc.at(ptr_), "expected an object, found " + json_type_name(*obj_));
  }
}

bool ConfigReader::has(const std::string& key) const { return obj_->contains(key); }

Location ConfigReader::where(const std::string& key) const {
  if (key.empty()) return doc_->at(ptr_);
  // key may be "name/3" for array items
  std::string p = ptr_;
  for (const auto& part : text::split(key, '/')) p = pointer_join(p, part);
  return doc_->at(p);
}

void ConfigReader::error(const std::string& key, const std::string& what, const std::string& hint) const {
  fail(where(key), what, hint);
}

const nlohmann::json& ConfigReader::raw(const std::string& key) const {
  seen_.insert(key);
  if (!has(key)) error(key, "missing required key '" + key + "'");
  return (*obj_)[key];
}

ConfigReader ConfigReader::child(const std::string& key) const {
  seen_.insert(key);
  if (!has(key)) error(key, "missing required section '" + key + "'");
  if (!(*obj_)[key].is_object()) {
    error(key, "'" + key + "' must be an object, found " + json_type_name((*obj_)[key]));
  }
  return ConfigReader(*doc_, pointer_join(ptr_, key));
}

void ConfigReader::one_of(const std::string& key, std::string& out, const std::vector<std::string>& allowed,
                          bool is_required) {
  seen_.insert(key);
  if (!has(key)) {
    if (is_required) error(key, "missing required key '" + key + "'");
    return;
  }
  std::string v;
  convert(key, (*obj_)[key], v);
  for (const auto& a : allowed)
    if (a == v) {
      out = v;
      return;
    }
  error(key, "'" + key + "' is '" + text::clip(v) + "', expected one of: " + text::join(allowed, ", ") +
                 text::did_you_mean(v, allowed));
}

void ConfigReader::finish() const {
  std::vector<std::string> known(seen_.begin(), seen_.end());
  for (auto it = obj_->begin(); it != obj_->end(); ++it) {
    if (!seen_.count(it.key())) {
      error(it.key(), "unknown key '" + text::clip(it.key()) + "'" + text::did_you_mean(it.key(), known),
            "allowed keys here: " + text::join(known, ", "));
    }
  }
}

static std::string short_key(const std::string& key) { return "'" + key + "'"; }

void ConfigReader::convert(const std::string& key, const nlohmann::json& v, bool& out) const {
  if (!v.is_boolean()) error(key, short_key(key) + " must be a boolean (true/false), found " + json_type_name(v));
  out = v.get<bool>();
}

void ConfigReader::convert(const std::string& key, const nlohmann::json& v, int64_t& out) const {
  if (v.is_number_unsigned()) {  // nlohmann keeps 2^63 .. 2^64-1 unsigned: get<int64_t>() would wrap
    if (v.get<uint64_t>() > static_cast<uint64_t>(std::numeric_limits<int64_t>::max()))
      error(key, short_key(key) + " is " + v.dump() + ", out of range for a 64-bit integer");
    out = v.get<int64_t>();
    return;
  }
  if (v.is_number_integer()) {
    out = v.get<int64_t>();
    return;
  }
  if (v.is_number_float()) {
    const double d = v.get<double>();
    if (std::isfinite(d) && d == std::floor(d)) {
      if (std::fabs(d) >= 9e15) error(key, short_key(key) + " is " + v.dump() + ", out of range for an integer");
      out = static_cast<int64_t>(d);
      return;
    }
  }
  error(key, short_key(key) + " must be an integer, found " + json_type_name(v) + " " + text::clip(v.dump()));
}

void ConfigReader::convert(const std::string& key, const nlohmann::json& v, int& out) const {
  int64_t x = 0;
  convert(key, v, x);
  if (x < std::numeric_limits<int>::min() || x > std::numeric_limits<int>::max())
    error(key, short_key(key) + " is " + std::to_string(x) + ", out of range for a 32-bit integer");
  out = static_cast<int>(x);
}

void ConfigReader::convert(const std::string& key, const nlohmann::json& v, double& out) const {
  if (!v.is_number()) error(key, short_key(key) + " must be a number, found " + json_type_name(v) + " " + text::clip(v.dump()));
  out = v.get<double>();
  if (!std::isfinite(out)) error(key, short_key(key) + " must be a finite number");
}

void ConfigReader::convert(const std::string& key, const nlohmann::json& v, float& out) const {
  double d = 0;
  convert(key, v, d);
  if (std::fabs(d) > std::numeric_limits<float>::max())
    error(key, short_key(key) + " is " + v.dump() + ", out of range for a 32-bit float");
  out = static_cast<float>(d);
}

void ConfigReader::convert(const std::string& key, const nlohmann::json& v, std::string& out) const {
  if (!v.is_string()) error(key, short_key(key) + " must be a string, found " + json_type_name(v));
  out = v.get<std::string>();
}

}  // namespace russ

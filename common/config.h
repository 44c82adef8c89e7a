// Strict typed configuration reading: a ConfigReader walks one JSON/YAML object, converts each key to a
// typed field, and rejects unknown keys and wrong types with "file:line (pointer): ..." messages.
//
//   ConfigReader r(doc);                 // root object
//   r.optional("learning_rate", cfg.lr); // keeps the default when absent
//   r.required("name", cfg.name);
//   r.section("lora", cfg.lora);         // calls read_config(ConfigReader&, LoraConfig&)
//   r.finish();                          // unknown keys -> error naming them and the allowed ones
#pragma once

#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/source_map.h"
#include "common/text.h"

namespace russ {

class ConfigReader {
 public:
  explicit ConfigReader(const Document& doc, std::string pointer = "");

  bool has(const std::string& key) const;
  template <class T> void required(const std::string& key, T& out);
  template <class T> void optional(const std::string& key, T& out);
  // A string field restricted to `allowed`.
  void one_of(const std::string& key, std::string& out, const std::vector<std::string>& allowed, bool required = false);
  // A nested object read by a user-supplied `read_config(ConfigReader&, T&)`.
  template <class T> void section(const std::string& key, T& out);
  ConfigReader child(const std::string& key) const;
  const nlohmann::json& raw(const std::string& key) const;
  // Marks a key as known without reading it.
  void accept(const std::string& key) const { seen_.insert(key); }
  void finish() const;

  Location where(const std::string& key = "") const;
  [[noreturn]] void error(const std::string& key, const std::string& what, const std::string& hint = "") const;
  const Document& document() const { return *doc_; }
  const std::string& pointer() const { return ptr_; }

 private:
  void convert(const std::string& key, const nlohmann::json& v, bool& out) const;
  void convert(const std::string& key, const nlohmann::json& v, int& out) const;
  void convert(const std::string& key, const nlohmann::json& v, int64_t& out) const;
  void convert(const std::string& key, const nlohmann::json& v, double& out) const;
  void convert(const std::string& key, const nlohmann::json& v, float& out) const;
  void convert(const std::string& key, const nlohmann::json& v, std::string& out) const;
  void convert(const std::string& key, const nlohmann::json& v, nlohmann::json& out) const { out = v; }
  template <class T> void convert(const std::string& key, const nlohmann::json& v, std::vector<T>& out) const;

  const Document* doc_;
  std::string ptr_;
  const nlohmann::json* obj_;
  mutable std::set<std::string> seen_;
};

template <class T>
void ConfigReader::required(const std::string& key, T& out) {
  seen_.insert(key);
  if (!has(key)) error(key, "missing required key '" + key + "'", "add it to the file");
  convert(key, (*obj_)[key], out);
}

template <class T>
void ConfigReader::optional(const std::string& key, T& out) {
  seen_.insert(key);
  if (!has(key)) return;
  convert(key, (*obj_)[key], out);
}

template <class T>
void ConfigReader::section(const std::string& key, T& out) {
  seen_.insert(key);
  if (!has(key)) return;
  ConfigReader sub = child(key);
  read_config(sub, out);
  sub.finish();
}

template <class T>
void ConfigReader::convert(const std::string& key, const nlohmann::json& v, std::vector<T>& out) const {
  if (!v.is_array()) error(key, "'" + key + "' must be an array");
  out.clear();
  for (size_t i = 0; i < v.size(); ++i) {
    T item{};
    convert(key + "/" + std::to_string(i), v[i], item);
    out.push_back(item);
  }
}

// Reads a whole config file strictly into T via read_config(ConfigReader&, T&).
template <class T>
T load_config(const std::string& path) {
  const Document doc = load_document(path);
  ConfigReader r(doc);
  T cfg{};
  read_config(r, cfg);
  r.finish();
  return cfg;
}

}  // namespace russ

// JSON and YAML loading with pointer -> line maps (a small JSON scanner; yaml-cpp marks for YAML).
#include "common/source_map.h"

#include <cctype>
#include <cstring>
#include <regex>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "common/files.h"
#include "common/text.h"

namespace russ {

using nlohmann::json;

Location Document::at(const std::string& pointer) const {
  Location loc;
  loc.file = file;
  loc.pointer = pointer;
  std::string p = pointer;
  while (true) {
    auto it = lines.find(p);
    if (it != lines.end()) {
      loc.line = it->second;
      break;
    }
    if (p.empty()) break;
    const auto slash = p.rfind('/');
    p = slash == std::string::npos ? "" : p.substr(0, slash);
  }
  return loc;
}

std::string pointer_join(const std::string& pointer, const std::string& token) {
  std::string t;
  for (char c : token) {
    if (c == '~') t += "~0";
    else if (c == '/') t += "~1";
    else t += c;
  }
  return pointer + "/" + t;
}

std::string pointer_join(const std::string& pointer, size_t index) {
  return pointer + "/" + std::to_string(index);
}

namespace {

// Walks syntactically valid JSON text and records the line of every value.
class JsonLineScanner {
 public:
  JsonLineScanner(const std::string& text, std::map<std::string, int>& out) : s_(text), out_(out) {}
  void run() {
    skip_ws();
    value("");
  }

 private:
  void skip_ws() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) {
      if (s_[i_] == '\n') ++line_;
      ++i_;
    }
  }
  std::string string_token() {  // at '"'; returns decoded-enough key text (escapes kept except \" and \\)
    std::string r;
    ++i_;
    while (i_ < s_.size() && s_[i_] != '"') {
      if (s_[i_] == '\\' && i_ + 1 < s_.size()) {
        const char e = s_[i_ + 1];
        if (e == '"' || e == '\\' || e == '/') r += e;
        else r += s_.substr(i_, 2);
        i_ += 2;
        continue;
      }
      r += s_[i_++];
    }
    ++i_;
    return r;
  }
  void value(const std::string& ptr) {
    out_[ptr] = line_;
    if (i_ >= s_.size()) return;
    const char c = s_[i_];
    if (c == '{') {
      ++i_;
      skip_ws();
      if (s_[i_] == '}') { ++i_; return; }
      while (i_ < s_.size()) {
        skip_ws();
        const std::string key = string_token();
        skip_ws();
        ++i_;  // ':'
        skip_ws();
        value(pointer_join(ptr, key));
        skip_ws();
        if (s_[i_] == ',') { ++i_; continue; }
        ++i_;  // '}'
        return;
      }
    } else if (c == '[') {
      ++i_;
      skip_ws();
      if (s_[i_] == ']') { ++i_; return; }
      size_t idx = 0;
      while (i_ < s_.size()) {
        skip_ws();
        value(pointer_join(ptr, idx++));
        skip_ws();
        if (s_[i_] == ',') { ++i_; continue; }
        ++i_;  // ']'
        return;
      }
    } else if (c == '"') {
      string_token();
    } else {
      while (i_ < s_.size() && !std::strchr(",]} \t\r\n", s_[i_])) ++i_;
    }
  }

  const std::string& s_;
  std::map<std::string, int>& out_;
  size_t i_ = 0;
  int line_ = 1;
};

void line_col(const std::string& text, size_t byte, int& line, int& col) {
  line = 1;
  col = 1;
  for (size_t i = 0; i < byte && i < text.size(); ++i) {
    if (text[i] == '\n') { ++line; col = 1; } else { ++col; }
  }
}

json yaml_scalar(const YAML::Node& n) {
  const std::string& s = n.Scalar();
  if (n.Tag() == "!") return s;  // quoted scalar: always a string
  static const std::regex int_re("^[-+]?[0-9]+$");
  static const std::regex float_re("^[-+]?(\\.[0-9]+|[0-9]+(\\.[0-9]*)?)([eE][-+]?[0-9]+)?$");
  if (s == "null" || s == "Null" || s == "NULL" || s == "~" || s.empty()) return nullptr;
  if (s == "true" || s == "True" || s == "TRUE") return true;
  if (s == "false" || s == "False" || s == "FALSE") return false;
  if (std::regex_match(s, int_re)) {
    try { return std::stoll(s); } catch (...) { return s; }
  }
  if (std::regex_match(s, float_re)) return std::stod(s);
  return s;
}

json yaml_to_json(const YAML::Node& n, const std::string& ptr, Document& doc) {
  doc.lines[ptr] = n.Mark().line + 1;
  switch (n.Type()) {
    case YAML::NodeType::Null:
    case YAML::NodeType::Undefined:
      return nullptr;
    case YAML::NodeType::Scalar:
      return yaml_scalar(n);
    case YAML::NodeType::Sequence: {
      json a = json::array();
      size_t i = 0;
      for (const auto& item : n) a.push_back(yaml_to_json(item, pointer_join(ptr, i++), doc));
      return a;
    }
    case YAML::NodeType::Map: {
      json o = json::object();
      for (const auto& kv : n) {
        const std::string key = kv.first.Scalar();
        const std::string child = pointer_join(ptr, key);
        if (o.contains(key)) {
          Location loc{doc.file, kv.first.Mark().line + 1, kv.first.Mark().column + 1, child};
          fail(loc, "duplicate key '" + key + "'", "each key may appear once per mapping");
        }
        o[key] = yaml_to_json(kv.second, child, doc);
        doc.lines[child] = kv.first.Mark().line + 1;
      }
      return o;
    }
  }
  return nullptr;
}

}  // namespace

Document parse_json_document(const std::string& text, const std::string& file) {
  Document doc;
  doc.file = file;
  try {
    doc.value = json::parse(text);
  } catch (const json::parse_error& e) {
    int line = 0, col = 0;
    line_col(text, e.byte > 0 ? e.byte - 1 : 0, line, col);
    std::string what = e.what();
    const auto pos = what.find("syntax error");
    if (pos != std::string::npos) what = what.substr(pos);
    fail(Location{file, line, col, ""}, "invalid JSON: " + what, "fix the syntax at that position");
  }
  JsonLineScanner(text, doc.lines).run();
  return doc;
}

Document parse_yaml_document(const std::string& text, const std::string& file) {
  Document doc;
  doc.file = file;
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    fail(Location{file, e.mark.line + 1, e.mark.column + 1, ""}, "invalid YAML: " + e.msg,
         "check indentation and quoting near that line");
  }
  doc.value = yaml_to_json(root, "", doc);
  return doc;
}

Document load_document(const std::string& path) {
  const std::string text = read_file(path);
  if (text::ends_with(path, ".yaml") || text::ends_with(path, ".yml")) return parse_yaml_document(text, path);
  return parse_json_document(text, path);
}

}  // namespace russ

// JSON and YAML loading with pointer -> line maps (a small JSON scanner; yaml-cpp marks for YAML), with the
// limits of json_util.h (depth, numbers), duplicate keys refused in both, and an alias budget for YAML.
#include "common/source_map.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <set>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "common/files.h"
#include "common/json_util.h"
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

void line_col(const std::string& text, size_t byte, int& line, int& col) {
  line = 1;
  col = 1;
  for (size_t i = 0; i < byte && i < text.size(); ++i) {
    if (text[i] == '\n') { ++line; col = 1; } else { ++col; }
  }
}

Location text_location(const std::string& text, size_t byte, const std::string& file) {
  Location loc{file};
  line_col(text, byte, loc.line, loc.column);
  return loc;
}

// Walks syntactically valid JSON text (already parsed by nlohmann, so at most kMaxJsonDepth deep), records the
// line of every value and refuses a key that appears twice in one object (nlohmann would keep the last).
class JsonLineScanner {
 public:
  JsonLineScanner(const std::string& text, const std::string& file, std::map<std::string, int>& out)
      : s_(text), file_(file), out_(out) {}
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
  // At '"': the decoded string (escapes resolved as the parser resolves them).
  std::string string_token() {
    const size_t begin = i_;
    bool escaped = false;
    ++i_;
    while (i_ < s_.size() && s_[i_] != '"') {
      if (s_[i_] == '\\') {
        escaped = true;
        ++i_;
      }
      ++i_;
    }
    ++i_;
    if (!escaped) return s_.substr(begin + 1, i_ - begin - 2);
    return json::parse(s_.begin() + static_cast<std::ptrdiff_t>(begin), s_.begin() + static_cast<std::ptrdiff_t>(i_)).get<std::string>();
  }
  void value(const std::string& ptr) {
    out_[ptr] = line_;
    if (i_ >= s_.size()) return;
    const char c = s_[i_];
    if (c == '{') {
      ++i_;
      skip_ws();
      if (s_[i_] == '}') { ++i_; return; }
      std::set<std::string> keys;
      while (i_ < s_.size()) {
        skip_ws();
        const size_t key_at = i_;
        const std::string key = string_token();
        const std::string child = pointer_join(ptr, key);
        if (!keys.insert(key).second)
          fail(Location{file_, line_, column(key_at), child}, "duplicate key '" + text::clip(key) + "'",
               "each key may appear once per object");
        skip_ws();
        ++i_;  // ':'
        skip_ws();
        value(child);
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
  int column(size_t at) const {
    const size_t nl = s_.rfind('\n', at);
    return static_cast<int>(nl == std::string::npos ? at + 1 : at - nl);
  }

  const std::string& s_;
  const std::string& file_;
  std::map<std::string, int>& out_;
  size_t i_ = 0;
  int line_ = 1;
};

Location mark_location(const std::string& file, const YAML::Mark& m, const std::string& pointer = "") {
  return Location{file, m.line + 1, m.column + 1, pointer};
}

// YAML 1.2 core schema numbers, matched by hand (std::regex recurses per character and overflows the stack on
// a long scalar): [-+]?[0-9]+ ...
bool yaml_int_syntax(const std::string& s) {
  size_t i = (!s.empty() && (s[0] == '-' || s[0] == '+')) ? 1 : 0;
  if (i == s.size()) return false;
  for (; i < s.size(); ++i)
    if (!std::isdigit(static_cast<unsigned char>(s[i]))) return false;
  return true;
}

// ... and [-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?
bool yaml_float_syntax(const std::string& s) {
  size_t i = (!s.empty() && (s[0] == '-' || s[0] == '+')) ? 1 : 0;
  auto digits = [&] {
    const size_t b = i;
    while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) ++i;
    return i - b;
  };
  if (i < s.size() && s[i] == '.') {
    ++i;
    if (digits() == 0) return false;
  } else {
    if (digits() == 0) return false;
    if (i < s.size() && s[i] == '.') {
      ++i;
      digits();
    }
  }
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    if (i < s.size() && (s[i] == '-' || s[i] == '+')) ++i;
    if (digits() == 0) return false;
  }
  return i == s.size();
}

// Converts a yaml-cpp node tree to JSON with a depth limit (a self-referencing alias is an endless tree) and a
// node budget (aliases of aliases expand exponentially: "billion laughs").
class YamlConverter {
 public:
  YamlConverter(Document& doc, size_t budget) : doc_(doc), budget_(budget) {}

  json convert(const YAML::Node& n, const std::string& ptr, int depth) {
    if (++nodes_ > budget_)
      fail(mark_location(doc_.file, n.Mark(), ptr),
           "the document expands to more than " + std::to_string(budget_) + " values",
           "aliases (*name) of aliases multiply; write the values out or use fewer aliases");
    if (depth > kMaxJsonDepth)
      fail(mark_location(doc_.file, n.Mark(), text::clip(ptr)), "nesting deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    doc_.lines[ptr] = n.Mark().line + 1;
    if (n.IsMap() || n.IsSequence()) {
      for (const YAML::Node& a : open_)
        if (a.is(n))
          fail(mark_location(doc_.file, n.Mark(), text::clip(ptr)), "an alias (*name) is used inside its own anchor (&name)",
               "that value would contain itself without end");
      open_.push_back(n);
    }
    struct Close {
      std::vector<YAML::Node>& open;
      bool container;
      ~Close() {
        if (container) open.pop_back();
      }
    } close{open_, n.IsMap() || n.IsSequence()};
    switch (n.Type()) {
      case YAML::NodeType::Null:
      case YAML::NodeType::Undefined:
        return nullptr;
      case YAML::NodeType::Scalar:
        return scalar(n, ptr);
      case YAML::NodeType::Sequence: {
        json a = json::array();
        size_t i = 0;
        for (const auto& item : n) a.push_back(convert(item, pointer_join(ptr, i++), depth + 1));
        return a;
      }
      case YAML::NodeType::Map: {
        json o = json::object();
        for (const auto& kv : n) {
          const std::string key = kv.first.Scalar();
          const std::string child = pointer_join(ptr, key);
          if (o.contains(key))
            fail(mark_location(doc_.file, kv.first.Mark(), child), "duplicate key '" + text::clip(key) + "'",
                 "each key may appear once per mapping");
          o[key] = convert(kv.second, child, depth + 1);
          doc_.lines[child] = kv.first.Mark().line + 1;
        }
        return o;
      }
    }
    return nullptr;
  }

 private:
  json scalar(const YAML::Node& n, const std::string& ptr) const {
    const std::string& s = n.Scalar();
    if (n.Tag() == "!") return s;  // quoted scalar: always a string
    if (s == "null" || s == "Null" || s == "NULL" || s == "~" || s.empty()) return nullptr;
    if (s == "true" || s == "True" || s == "TRUE") return true;
    if (s == "false" || s == "False" || s == "FALSE") return false;
    const bool is_int = yaml_int_syntax(s);
    if (!is_int && !yaml_float_syntax(s)) return s;
    auto out_of_range = [&](const std::string& what) {
      fail(mark_location(doc_.file, n.Mark(), ptr), what + " " + text::clip(s, 40),
           "quote it (\"...\") if it is meant as text");
    };
    if (s.size() > kMaxJsonNumberLength)
      out_of_range("number with " + std::to_string(s.size()) + " characters (at most " + std::to_string(kMaxJsonNumberLength) + "):");
    errno = 0;
    if (is_int) {
      const long long v = std::strtoll(s.c_str(), nullptr, 10);
      if (errno != ERANGE) return v;
      if (s[0] != '-') {
        errno = 0;
        const unsigned long long u = std::strtoull(s.c_str(), nullptr, 10);
        if (errno != ERANGE) return u;
      }
      out_of_range("integer out of range (beyond 64 bits):");
    }
    const double d = std::strtod(s.c_str(), nullptr);
    if (errno == ERANGE && std::isinf(d)) out_of_range("number out of range (beyond ±1.8e308):");
    return d;
  }

  Document& doc_;
  size_t budget_;
  size_t nodes_ = 0;
  std::vector<YAML::Node> open_;  // the containers being converted, outermost first (alias cycles)
};

}  // namespace

Document parse_json_document(const std::string& text, const std::string& file) {
  Document doc;
  doc.file = file;
  std::string error;
  size_t offset = 0;
  if (!json_try_parse(text, doc.value, error, &offset)) {
    const bool syntax = error.rfind("syntax error", 0) == 0;
    fail(text_location(text, offset, file), (syntax ? "invalid JSON: " : "") + error,
         syntax ? "fix the syntax at that position" : "");
  }
  JsonLineScanner(text, file, doc.lines).run();
  return doc;
}

Document parse_yaml_document(const std::string& text, const std::string& file) {
  if (const size_t bad = text::utf8_invalid_at(text); bad != std::string::npos)
    fail(text_location(text, bad, file), "invalid UTF-8 (byte " + std::to_string(static_cast<unsigned char>(text[bad])) + ")",
         "save the file as UTF-8");
  Document doc;
  doc.file = file;
  YAML::Node root;
  try {
    root = YAML::Load(text);  // yaml-cpp refuses nesting deeper than 2000 itself (YAML::DeepRecursion)
  } catch (const YAML::Exception& e) {
    fail(Location{file, e.mark.line + 1, e.mark.column + 1, ""}, "invalid YAML: " + e.msg,
         "check indentation and quoting near that line");
  }
  doc.value = YamlConverter(doc, kYamlValueBudget + kYamlValuesPerByte * text.size()).convert(root, "", 0);
  return doc;
}

Document load_document(const std::string& path) {
  const std::string text = read_file(path);
  if (text::ends_with(path, ".yaml") || text::ends_with(path, ".yml")) return parse_yaml_document(text, path);
  return parse_json_document(text, path);
}

}  // namespace russ

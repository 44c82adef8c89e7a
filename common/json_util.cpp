// Implementation of the JSON helpers.
#include "common/json_util.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "common/text.h"

namespace russ {

std::string json_type_name(const json& v) {
  switch (v.type()) {
    case json::value_t::string: return "string";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned: return "integer";
    case json::value_t::number_float: return "number";
    case json::value_t::boolean: return "boolean";
    case json::value_t::object: return "object";
    case json::value_t::array: return "array";
    case json::value_t::null: return "null";
    default: return "value";
  }
}

bool json_equal(const json& a, const json& b) {
  if (a.is_number() && b.is_number()) return a.get<double>() == b.get<double>();
  if (a.type() != b.type()) return false;
  if (a.is_array()) {
    if (a.size() != b.size()) return false;
    for (size_t i = 0; i < a.size(); ++i)
      if (!json_equal(a[i], b[i])) return false;
    return true;
  }
  if (a.is_object()) {
    if (a.size() != b.size()) return false;
    for (auto it = a.begin(); it != a.end(); ++it) {
      auto jt = b.find(it.key());
      if (jt == b.end() || !json_equal(it.value(), *jt)) return false;
    }
    return true;
  }
  return a == b;
}

std::string json_compact(const json& v) { return v.dump(-1, ' ', false, json::error_handler_t::replace); }

static void spaced(const json& v, std::string& out) {
  if (v.is_object()) {
    out += '{';
    bool first = true;
    for (auto it = v.begin(); it != v.end(); ++it) {
      if (!first) out += ", ";
      first = false;
      out += json(it.key()).dump();
      out += ": ";
      spaced(it.value(), out);
    }
    out += '}';
  } else if (v.is_array()) {
    out += '[';
    for (size_t i = 0; i < v.size(); ++i) {
      if (i) out += ", ";
      spaced(v[i], out);
    }
    out += ']';
  } else {
    out += v.dump(-1, ' ', false, json::error_handler_t::replace);
  }
}

std::string json_spaced(const json& v) {
  std::string out;
  spaced(v, out);
  return out;
}

std::optional<JsonTextProblem> json_text_problem(std::string_view text, int max_depth) {
  int depth = 0;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '"') {  // skip the string
      for (++i; i < text.size() && text[i] != '"'; ++i)
        if (text[i] == '\\') ++i;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth)
        return JsonTextProblem{i, "nesting deeper than " + std::to_string(max_depth) + " levels"};
    } else if (c == ']' || c == '}') {
      --depth;
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      size_t e = i + 1;
      while (e < text.size() && (std::isdigit(static_cast<unsigned char>(text[e])) || text[e] == '.' || text[e] == 'e' ||
                                 text[e] == 'E' || text[e] == '+' || text[e] == '-'))
        ++e;
      const size_t n = e - i;
      if (n > kMaxJsonNumberLength)
        return JsonTextProblem{i, "number with " + std::to_string(n) + " characters (at most " +
                                      std::to_string(kMaxJsonNumberLength) + ")"};
      const std::string token(text.substr(i, n));
      errno = 0;
      const double v = std::strtod(token.c_str(), nullptr);
      if (errno == ERANGE && std::isinf(v)) return JsonTextProblem{i, "number out of range: " + token};
      i = e - 1;
    }
  }
  return std::nullopt;
}

bool json_try_parse(std::string_view text, json& out, std::string& error, size_t* offset, int max_depth) {
  if (const auto p = json_text_problem(text, max_depth)) {
    error = p->message;
    if (offset) *offset = p->offset;
    return false;
  }
  try {
    out = json::parse(text.begin(), text.end());
    return true;
  } catch (const json::parse_error& e) {
    // e.what() quotes the last token read, which may hold ill-formed UTF-8: keep it readable and dumpable
    std::string w = e.what();
    const auto pos = w.find("syntax error");
    error = text::utf8_sanitize(pos == std::string::npos ? w : w.substr(pos));
    if (offset) *offset = e.byte > 0 ? e.byte - 1 : 0;
  } catch (const json::exception& e) {  // out_of_range (a number the pre-scan let through), …
    error = text::utf8_sanitize(e.what());
    if (offset) *offset = 0;
  }
  return false;
}

}  // namespace russ

// The tool-call automaton: protocol phases (think, tool tags) around a stack machine for schema-constrained JSON.
#include "model/tool_constraint.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "common/error.h"

namespace russ::model {
namespace {

enum Kind : uint8_t { kLit, kEnum, kKey, kStr, kNum, kObj, kCall };
enum Phase : uint8_t { pThinkOpen, pThink, pThinkClose, pToolOpen, pJson, pToolClose, pDone };

const char* const kLiterals[] = {"{\"name\": ", ", \"arguments\": ", "}", ": ", ", "};
enum LitId { kLitName, kLitArgs, kLitClose, kLitColon, kLitComma };
constexpr std::string_view kThinkOpen = "<think>", kThinkClose = "</think>", kToolOpen = "<tool>", kToolClose = "</tool>";
constexpr int kMaxIntDigits = 10, kMaxFracDigits = 6, kMaxNesting = 4;

bool is_digit(char c) { return c >= '0' && c <= '9'; }

// Continuation bytes a UTF-8 lead byte needs (RFC 3629), or -1 for bytes that cannot start a character.
int utf8_continuations(unsigned char c) {
  if (c < 0x80) return 0;
  if (c >= 0xC2 && c <= 0xDF) return 1;
  if (c >= 0xE0 && c <= 0xEF) return 2;
  if (c >= 0xF0 && c <= 0xF4) return 3;
  return -1;
}

// Whether `c` may follow; `lead` is the lead byte for the first continuation (0 afterwards). Excludes overlong
// forms, UTF-16 surrogates and code points above U+10FFFF.
bool utf8_continuation_ok(unsigned char lead, unsigned char c) {
  if ((c & 0xC0) != 0x80) return false;
  switch (lead) {
    case 0xE0: return c >= 0xA0;
    case 0xED: return c <= 0x9F;
    case 0xF0: return c >= 0x90;
    case 0xF4: return c <= 0x8F;
    default: return true;
  }
}

}  // namespace

ToolCallGrammar::ToolCallGrammar(const nlohmann::json& tools, const ToolGrammarOptions& opt) : opt_(opt) {
  if (!tools.is_array() || tools.empty())
    fail(Location{"<tool catalog>", 0, 0, "/tools"}, "the tool catalog must be a non-empty array of tools",
         "pass the \"tools\" array of tools.json");
  std::vector<std::pair<std::string, nlohmann::json>> named;
  for (size_t i = 0; i < tools.size(); ++i) {
    const auto& t = tools[i].contains("function") ? tools[i]["function"] : tools[i];
    const std::string where = "/tools/" + std::to_string(i);
    if (!t.contains("name") || !t["name"].is_string())
      fail(Location{"<tool catalog>", 0, 0, where}, "tool entry has no string 'name'");
    named.emplace_back(t["name"].get<std::string>(),
                       t.contains("parameters") ? t["parameters"] : nlohmann::json{{"type", "object"}});
  }
  std::sort(named.begin(), named.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  Node names;
  names.type = Node::Enum;
  for (const auto& [name, params] : named) {
    names.literals.push_back(nlohmann::json(name).dump());
    tool_names_.push_back(name);
  }
  for (size_t i = 1; i < names.literals.size(); ++i)
    if (names.literals[i] == names.literals[i - 1])
      fail(Location{"<tool catalog>"}, "tool '" + tool_names_[i] + "' is listed twice");
  nodes_.push_back(names);
  names_node_ = 0;
  for (const auto& [name, params] : named) {
    if (params.value("type", "") != "object")
      fail(Location{"<tool catalog>", 0, 0, "/" + name + "/parameters"}, "tool parameters must be an object schema");
    tool_params_.push_back(compile(params, "/" + name + "/parameters"));
  }
}

int ToolCallGrammar::compile(const nlohmann::json& schema, const std::string& where) {
  const Location loc{"<tool catalog>", 0, 0, where};
  if (std::count(where.begin(), where.end(), '/') > 2 * kMaxNesting + 2)
    fail(loc, "schema nests objects too deeply for the constrained decoder");
  if (!schema.is_object()) fail(loc, "a schema must be a JSON object");
  Node n;
  const std::string type = schema.value("type", "");
  if (schema.contains("enum")) {
    n.type = Node::Enum;
    for (const auto& v : schema["enum"]) n.literals.push_back(v.dump());
    std::sort(n.literals.begin(), n.literals.end());
    n.literals.erase(std::unique(n.literals.begin(), n.literals.end()), n.literals.end());
    if (n.literals.empty()) fail(loc, "enum is empty");
    for (size_t i = 1; i < n.literals.size(); ++i)
      if (n.literals[i].compare(0, n.literals[i - 1].size(), n.literals[i - 1]) == 0)
        fail(loc, "enum value " + n.literals[i - 1] + " is a prefix of " + n.literals[i],
             "the constrained decoder needs prefix-free enums (strings always are)");
  } else if (type == "object") {
    n.type = Node::Object;
    std::vector<std::string> names;
    if (schema.contains("properties"))
      for (auto it = schema["properties"].begin(); it != schema["properties"].end(); ++it) names.push_back(it.key());
    std::sort(names.begin(), names.end());
    if (names.size() > 64) fail(loc, "more than 64 properties");
    for (const auto& name : names) {
      n.keys.push_back(nlohmann::json(name).dump());
      n.key_nodes.push_back(compile(schema["properties"][name], where + "/properties/" + name));
    }
    if (schema.contains("required"))
      for (const auto& r : schema["required"]) {
        const auto it = std::find(names.begin(), names.end(), r.get<std::string>());
        if (it == names.end()) fail(loc, "required property '" + r.get<std::string>() + "' is not in properties");
        n.required |= uint64_t(1) << (it - names.begin());
      }
  } else if (type == "string") {
    n.type = Node::String;
    n.max_length = schema.value("maxLength", opt_.default_max_string);
    n.min_length = schema.value("minLength", 0);
  } else if (type == "number" || type == "integer") {
    n.type = type == "number" ? Node::Number : Node::Integer;
    if (schema.contains("minimum")) n.minimum = schema["minimum"].get<double>();
    if (schema.contains("maximum")) n.maximum = schema["maximum"].get<double>();
    if (schema.contains("exclusiveMinimum") && schema["exclusiveMinimum"].is_number())
      n.minimum = schema["exclusiveMinimum"].get<double>(), n.exclusive_min = true;
    if (schema.contains("exclusiveMaximum") && schema["exclusiveMaximum"].is_number())
      n.maximum = schema["exclusiveMaximum"].get<double>(), n.exclusive_max = true;
    if (n.minimum > n.maximum) fail(loc, "minimum is above maximum");
  } else if (type == "boolean") {
    n.type = Node::Enum;
    n.literals = {"false", "true"};
  } else {
    fail(loc, "schema type '" + type + "' is not supported by the constrained decoder",
         "use object, string, number, integer, boolean or enum");
  }
  nodes_.push_back(std::move(n));
  return static_cast<int>(nodes_.size()) - 1;
}

ToolCallGrammar::State ToolCallGrammar::initial() const {
  State s;
  s.phase = opt_.start_in_think ? pThink : pThinkOpen;
  return s;
}

bool ToolCallGrammar::complete(const State& s) const { return s.phase == pDone; }
bool ToolCallGrammar::in_tool_block(const State& s) const { return s.phase >= pToolOpen; }

void ToolCallGrammar::push(State& s, uint8_t kind, int node) const {
  Frame& f = s.stack[s.depth++];
  f = Frame{};
  f.kind = kind;
  f.node = static_cast<int16_t>(node);
  if (kind == kEnum) f.hi = static_cast<int32_t>(nodes_[node].literals.size());
  if (kind == kKey) f.hi = static_cast<int32_t>(nodes_[node].keys.size());
}

bool ToolCallGrammar::finish_child(State& s) const {
  while (true) {
    const Frame child = s.stack[--s.depth];
    if (s.depth == 0) {  // the whole call object is written
      s.phase = pToolClose;
      s.think_chars = 0;
      return true;
    }
    Frame& p = s.stack[s.depth - 1];
    if (p.kind == kCall) {
      if (p.phase == 0) {  // `{"name": ` written -> tool name
        p.phase = 1;
        push(s, kEnum, names_node_);
      } else if (p.phase == 1) {
        s.tool = child.key;
        p.phase = 2;
        push(s, kLit, kLitArgs);
      } else if (p.phase == 2) {
        p.phase = 3;
        push(s, kObj, tool_params_[s.tool]);
      } else if (p.phase == 3) {
        p.phase = 4;
        push(s, kLit, kLitClose);
      } else {
        continue;  // closing brace written: the call frame is done too
      }
      return true;
    }
    if (p.kind == kObj) {
      const Node& n = nodes_[p.node];
      if (p.phase == 2) {  // key chosen
        p.key = child.key;
        p.seen |= uint64_t(1) << child.key;
        p.phase = 3;
        push(s, kLit, kLitColon);
      } else if (p.phase == 3) {  // ": " written -> value
        p.phase = 4;
        const Node& v = nodes_[n.key_nodes[p.key]];
        const uint8_t kind = v.type == Node::Object ? kObj
                             : v.type == Node::Enum ? kEnum
                             : v.type == Node::String ? kStr
                                                      : kNum;
        push(s, kind, n.key_nodes[p.key]);
      } else if (p.phase == 4) {
        p.phase = 6;  // value written
      } else if (p.phase == 7) {
        p.phase = 5;  // ", " written
      }
      return true;
    }
    return false;
  }
}

bool ToolCallGrammar::number_feasible(const Frame& f, const Node& n) const {
  // Magnitudes reachable from the prefix, as up to two intervals [a,b]; then the sign is applied.
  const bool neg = f.len > 0 && f.num[0] == '-';
  const std::string_view body(f.num + (neg ? 1 : 0), f.len - (neg ? 1 : 0));
  const auto dot = body.find('.');
  // Closed intervals of what the remaining digits can still reach: after "12" a number can end anywhere in
  // [12, 12.999999] (6 fraction digits at most) or grow to >= 120; after "0.25" in [0.25, 0.259999].
  const double last = std::pow(10.0, -kMaxFracDigits);
  double lo1, hi1, lo2 = 1, hi2 = 0;  // second interval empty by default
  if (body.empty()) {
    lo1 = 0, hi1 = 1e300;
  } else if (dot == std::string_view::npos) {
    const double v = std::strtod(std::string(body).c_str(), nullptr);
    lo1 = v, hi1 = n.type == Node::Number ? v + 1 - last : v;
    if (body != "0" && static_cast<int>(body.size()) < kMaxIntDigits) lo2 = v * 10, hi2 = 1e300;
  } else {
    const double v = std::strtod(std::string(body).c_str(), nullptr);
    const int frac = static_cast<int>(body.size() - dot - 1);
    lo1 = v, hi1 = frac < kMaxFracDigits ? v + std::pow(10.0, -frac) - last : v;
  }
  hi1 += 1e-12 * std::max(1.0, std::abs(hi1));  // rounding slack
  auto hits = [&](double a, double b) {
    if (a > b) return false;
    const double x = neg ? -b : a, y = neg ? -a : b;  // value interval
    return !(y < n.minimum || (n.exclusive_min && y <= n.minimum) || x > n.maximum ||
             (n.exclusive_max && x >= n.maximum));
  };
  return hits(lo1, hi1) || hits(lo2, hi2);
}

bool ToolCallGrammar::number_complete(const Frame& f, const Node& n) const {
  if (f.len == 0 || !is_digit(f.num[f.len - 1])) return false;
  const double v = std::strtod(std::string(f.num, f.len).c_str(), nullptr);
  if (v < n.minimum || (n.exclusive_min && v <= n.minimum)) return false;
  if (v > n.maximum || (n.exclusive_max && v >= n.maximum)) return false;
  return true;
}

bool ToolCallGrammar::feed_json(State& s, char c) const {
  Frame& f = s.stack[s.depth - 1];
  const auto uc = static_cast<unsigned char>(c);
  switch (f.kind) {
    case kLit: {
      const char* lit = kLiterals[f.node];
      if (lit[f.pos] != c) return false;
      ++f.pos;
      return lit[f.pos] == '\0' ? finish_child(s) : true;
    }
    case kEnum:
    case kKey: {
      const Node& n = nodes_[f.node];
      const auto& cands = f.kind == kEnum ? n.literals : n.keys;
      const uint64_t seen = f.kind == kKey ? s.stack[s.depth - 2].seen : 0;
      int lo = f.hi, hi = f.lo;  // new range (sorted candidates with the same prefix are contiguous)
      for (int i = f.lo; i < f.hi; ++i) {
        const auto& cand = cands[i];
        if (static_cast<int>(cand.size()) > f.pos && cand[f.pos] == c && !((seen >> i) & 1)) {
          lo = std::min(lo, i);
          hi = std::max(hi, i + 1);
        }
      }
      if (lo >= hi) return false;
      f.lo = lo, f.hi = hi;
      ++f.pos;
      for (int i = lo; i < hi; ++i)
        if (static_cast<int>(cands[i].size()) == f.pos && !((seen >> i) & 1)) {
          f.key = i;
          return finish_child(s);
        }
      return true;
    }
    case kStr: {
      const Node& n = nodes_[f.node];
      if (f.phase == 0) {
        if (c != '"') return false;
        f.phase = 1;
        return true;
      }
      if (f.utf8_left > 0) {
        if (!utf8_continuation_ok(f.len, uc)) return false;
        f.len = 0;
        --f.utf8_left;
        return true;
      }
      if (f.phase == 2) {  // after a backslash; \u escapes are not offered (lone surrogates would be invalid)
        if (!std::strchr("\"\\/bfnrt", c) || c == '\0') return false;
        f.phase = 1;
        ++f.pos;
        return true;
      }
      if (c == '"') return f.pos >= n.min_length ? finish_child(s) : false;
      if (uc < 0x20 || c == '<') return false;
      if (n.max_length >= 0 && f.pos + 1 > n.max_length) return false;
      if (c == '\\') {
        f.phase = 2;
        return true;
      }
      if ((f.utf8_left = utf8_continuations(uc)) < 0) return false;
      f.len = uc;
      ++f.pos;
      return true;
    }
    case kNum: {
      const Node& n = nodes_[f.node];
      if (is_digit(c) || c == '-' || c == '.') {
        const bool neg = f.len > 0 && f.num[0] == '-';
        const std::string_view body(f.num + (neg ? 1 : 0), f.len - (neg ? 1 : 0));
        const auto dot = body.find('.');
        if (c == '-') {
          if (f.len != 0) return false;
        } else if (c == '.') {
          if (n.type != Node::Number || body.empty() || dot != std::string_view::npos) return false;
        } else if (dot == std::string_view::npos) {
          if (body == "0" || static_cast<int>(body.size()) >= kMaxIntDigits) return false;
        } else if (static_cast<int>(body.size() - dot - 1) >= kMaxFracDigits) {
          return false;
        }
        Frame trial = f;
        trial.num[trial.len++] = c;
        if (!number_feasible(trial, n)) return false;
        f = trial;
        return true;
      }
      if (!number_complete(f, n)) return false;
      if (!finish_child(s)) return false;
      return feed_json(s, c);  // the terminator belongs to the enclosing object
    }
    case kObj: {
      const Node& n = nodes_[f.node];
      const uint64_t all = n.keys.size() >= 64 ? ~uint64_t(0) : (uint64_t(1) << n.keys.size()) - 1;
      switch (f.phase) {
        case 0:
          if (c != '{') return false;
          f.phase = 1;
          return true;
        case 1:
        case 5:
          if (c == '}' && f.phase == 1 && (n.required & ~f.seen) == 0) return finish_child(s);
          if (c != '"' || (f.seen & all) == all) return false;
          f.phase = 2;
          push(s, kKey, f.node);
          return feed_json(s, c);
        case 6:
          if (c == '}') return (n.required & ~f.seen) == 0 ? finish_child(s) : false;
          if (c != ',' || (f.seen & all) == all) return false;
          f.phase = 7;
          push(s, kLit, kLitComma);
          return feed_json(s, c);
        default:
          return false;
      }
    }
    default:
      return false;
  }
}

bool ToolCallGrammar::feed(State& s, char c) const {
  auto literal = [&](std::string_view lit, uint8_t next) {
    if (lit[s.think_chars] != c) return false;  // think_chars doubles as the literal position here
    if (++s.think_chars == static_cast<int32_t>(lit.size())) {
      s.phase = next;
      s.think_chars = 0;
      if (next == pJson) {
        push(s, kCall, -1);
        push(s, kLit, kLitName);
      }
    }
    return true;
  };
  switch (s.phase) {
    case pThinkOpen:
      return literal(kThinkOpen, pThink);
    case pThink: {
      const auto uc = static_cast<unsigned char>(c);
      if (s.utf8_left > 0) {  // think text stays valid UTF-8
        if (!utf8_continuation_ok(s.utf8_lead, uc)) return false;
        s.utf8_lead = 0;
        --s.utf8_left;
        return true;
      }
      if (c == '<') {
        s.phase = pThinkClose;
        s.think_chars = 1;
        return true;
      }
      if (s.think_chars >= opt_.max_think_chars) return false;
      if ((s.utf8_left = utf8_continuations(uc)) < 0) return false;
      s.utf8_lead = uc;
      ++s.think_chars;
      return true;
    }
    case pThinkClose:
      return literal(kThinkClose, pToolOpen);
    case pToolOpen:
      return literal(kToolOpen, pJson);
    case pJson:
      return feed_json(s, c);
    case pToolClose:
      return literal(kToolClose, pDone);
    default:
      return false;
  }
}

bool ToolCallGrammar::feed(State& s, std::string_view text) const {
  for (char c : text)
    if (!feed(s, c)) return false;
  return true;
}

bool ToolCallGrammar::accepts(std::string_view text) const {
  State s = initial();
  return feed(s, text) && complete(s);
}

}  // namespace russ::model

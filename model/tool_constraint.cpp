// The tool-call automaton: protocol phases (think, tool tags) around a stack machine for schema-constrained JSON.
#include "model/tool_constraint.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <set>

#include "common/error.h"
#include "common/text.h"
#include "common/units.h"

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

// "x-stated-in" beside an "enum": per enum value (in the schema's order) the indices of the groups that state it.
// Returned per entry of `texts` (the node's literals or number forms, JSON dumps); empty when absent.
std::vector<uint64_t> stated_in(const nlohmann::json& schema, const std::vector<std::string>& texts, const Location& loc) {
  if (!schema.contains("x-stated-in")) return {};
  const nlohmann::json& si = schema["x-stated-in"];
  const nlohmann::json& en = schema["enum"];
  if (!si.is_array() || si.size() != en.size())
    fail(loc, "\"x-stated-in\" must be an array with one entry per enum value");
  std::vector<std::pair<std::string, uint64_t>> by_value;
  for (size_t i = 0; i < en.size(); ++i) {
    uint64_t mask = 0;
    if (!si[i].is_array()) fail(loc, "\"x-stated-in\" entries must be arrays of group indices");
    for (const auto& g : si[i]) {
      if (!g.is_number_unsigned() || g.get<uint64_t>() >= 64) fail(loc, "\"x-stated-in\" group indices must be integers in [0, 64)");
      mask |= uint64_t(1) << g.get<uint64_t>();
    }
    by_value.emplace_back(en[i].dump(), mask);
  }
  if (texts.size() > 64) fail(loc, "\"x-stated-in\" on more than 64 enum values", "the constrained decoder tracks at most 64 per property");
  std::vector<uint64_t> out;
  for (const std::string& t : texts) {
    uint64_t mask = 0;
    for (const auto& [v, m] : by_value)
      if (v == t) mask |= m;
    out.push_back(mask);
  }
  return out;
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
  if (schema.contains("enum") && (type == "number" || type == "integer")) {
    // Numbers as written (digits, no exponent), each allowed text a value of the enum; "2" and "20" may both be
    // allowed, so the number node (which ends at the delimiter) matches them, not the prefix-free literal matcher.
    n.type = type == "number" ? Node::Number : Node::Integer;
    for (const auto& v : schema["enum"]) {
      if (!v.is_number() || (type == "integer" && !v.is_number_integer() && !v.is_number_unsigned()))
        fail(loc, "enum value " + v.dump() + " is not a" + std::string(type == "integer" ? "n integer" : " number"));
      const std::string form = v.dump();
      if (form.find_first_of("eE") != std::string::npos) fail(loc, "enum value " + form + " needs an exponent", "the constrained decoder writes numbers without one");
      if (std::find(n.number_forms.begin(), n.number_forms.end(), form) == n.number_forms.end()) n.number_forms.push_back(form);
    }
    if (n.number_forms.empty()) fail(loc, "enum is empty");
    n.groups = stated_in(schema, n.number_forms, loc);
    if (schema.contains("x-unit") && schema["x-unit"].is_string()) n.unit = schema["x-unit"].get<std::string>();
  } else if (schema.contains("enum")) {
    n.type = Node::Enum;
    for (const auto& v : schema["enum"]) n.literals.push_back(v.dump());
    std::sort(n.literals.begin(), n.literals.end());
    n.literals.erase(std::unique(n.literals.begin(), n.literals.end()), n.literals.end());
    if (n.literals.empty()) fail(loc, "enum is empty");
    n.groups = stated_in(schema, n.literals, loc);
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
    if (schema.contains("x-distinct"))
      for (const auto& d : schema["x-distinct"]) {
        const auto it = std::find(names.begin(), names.end(), d.get<std::string>());
        if (it == names.end()) fail(loc, "x-distinct property '" + d.get<std::string>() + "' is not in properties");
        const size_t k = static_cast<size_t>(it - names.begin());
        Node& v = nodes_[static_cast<size_t>(n.key_nodes[k])];
        if (v.type != Node::Enum) fail(loc, "x-distinct property '" + *it + "' is not an enum", "the constrained decoder enforces x-distinct on enums only");
        if ((n.distinct >> k) & 1) fail(loc, "x-distinct lists '" + *it + "' twice");
        if (v.literals.size() > 64) fail(loc, "x-distinct property '" + *it + "' has more than 64 values");
        n.distinct |= uint64_t(1) << k;
        for (const std::string& lit : v.literals) {
          auto at = std::find(n.distinct_values.begin(), n.distinct_values.end(), lit);
          if (at == n.distinct_values.end()) at = n.distinct_values.insert(n.distinct_values.end(), lit);
          v.distinct_index.push_back(static_cast<int>(at - n.distinct_values.begin()));
        }
      }
    if (n.distinct_values.size() > 64) fail(loc, "x-distinct properties have more than 64 values together");
    // x-stated-in: the groups that can hold a whole call (a value for every required grouped key, and as many
    // different values as the grouped x-distinct keys need); none → the object's values stay independent
    int distinct_grouped = 0;
    std::map<std::string, int> required_numbers;  // per unit: required grouped numbers written with it
    for (size_t k = 0; k < names.size(); ++k) {
      Node& v = nodes_[static_cast<size_t>(n.key_nodes[k])];
      if (v.groups.empty()) continue;
      n.grouped |= uint64_t(1) << k;
      if ((n.distinct >> k) & 1) ++distinct_grouped;
      if (!v.unit.empty())
        for (const std::string& form : v.number_forms) {  // grouped numbers of one unit: pairwise different
          const std::string value = v.unit + " " + form;
          auto at = std::find(n.grouped_forms.begin(), n.grouped_forms.end(), value);
          if (at == n.grouped_forms.end()) at = n.grouped_forms.insert(n.grouped_forms.end(), value);
          v.form_index.push_back(static_cast<int>(at - n.grouped_forms.begin()));
        }
      if (!((n.required >> k) & 1)) continue;
      if (!v.unit.empty() && !v.number_forms.empty()) ++required_numbers[v.unit];
      uint64_t any = 0;
      for (uint64_t g : v.groups) any |= g;
      n.eligible &= any;
    }
    if (n.grouped_forms.size() > 64) fail(loc, "grouped number enums have more than 64 values together");
    for (const auto& [unit, count] : required_numbers) {  // enough different numbers of each unit in the group
      if (count < 2) continue;
      for (int g = 0; g < 64 && n.grouped; ++g) {
        if (!((n.eligible >> g) & 1)) continue;
        std::set<std::string> values;
        for (size_t k = 0; k < names.size(); ++k) {
          const Node& v = nodes_[static_cast<size_t>(n.key_nodes[k])];
          if ((((n.grouped & n.required) >> k) & 1) && v.unit == unit)
            for (size_t i = 0; i < v.number_forms.size(); ++i)
              if ((v.groups[i] >> g) & 1) values.insert(v.number_forms[i]);
        }
        if (static_cast<int>(values.size()) < count) n.eligible &= ~(uint64_t(1) << g);
      }
    }
    for (int g = 0; g < 64 && n.grouped; ++g) {
      if (!((n.eligible >> g) & 1) || distinct_grouped < 2) continue;
      std::set<std::string> values;
      for (size_t k = 0; k < names.size(); ++k) {
        const Node& v = nodes_[static_cast<size_t>(n.key_nodes[k])];
        if (((n.grouped & n.distinct) >> k) & 1)
          for (size_t i = 0; i < v.literals.size(); ++i)
            if ((v.groups[i] >> g) & 1) values.insert(v.literals[i]);
      }
      if (static_cast<int>(values.size()) < distinct_grouped) n.eligible &= ~(uint64_t(1) << g);
    }
    if (n.eligible == 0) n.grouped = 0, n.eligible = ~uint64_t(0);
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
  if (kind == kObj && nodes_[node].grouped) f.live = nodes_[node].eligible;
}

uint64_t ToolCallGrammar::excluded_as_used(const Node& v, uint64_t used) const {
  uint64_t out = 0;
  for (size_t i = 0; i < v.form_index.size() && i < 64; ++i)
    if ((used >> v.form_index[i]) & 1) out |= uint64_t(1) << i;
  return out;
}

uint64_t ToolCallGrammar::excluded_by_groups(const Node& v, uint64_t live) const {
  uint64_t out = 0;
  for (size_t i = 0; i < v.groups.size() && i < 64; ++i)
    if ((v.groups[i] & live) == 0) out |= uint64_t(1) << i;
  return out;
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
        const uint64_t taken = p.taken;  // literals the other x-distinct properties took
        const bool distinct = (n.distinct >> p.key) & 1;
        const uint64_t live = p.live, used = p.used;
        const bool grouped = (n.grouped >> p.key) & 1;
        push(s, kind, n.key_nodes[p.key]);
        if (grouped) s.stack[s.depth - 1].taken |= excluded_by_groups(v, live) | excluded_as_used(v, used);
        if (distinct) {  // exclude the literals other x-distinct properties already took
          Frame& e = s.stack[s.depth - 1];
          for (size_t i = 0; i < v.distinct_index.size(); ++i)
            if ((taken >> v.distinct_index[i]) & 1) e.taken |= uint64_t(1) << i;
        }
      } else if (p.phase == 4) {
        if ((n.distinct >> p.key) & 1) p.taken |= uint64_t(1) << nodes_[n.key_nodes[p.key]].distinct_index[child.key];
        if ((n.grouped >> p.key) & 1) {
          const Node& v = nodes_[n.key_nodes[p.key]];
          p.live &= v.groups[static_cast<size_t>(child.key)];
          if (!v.form_index.empty()) p.used |= uint64_t(1) << v.form_index[static_cast<size_t>(child.key)];
        }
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

uint64_t ToolCallGrammar::unavailable_keys(const Frame& f, const Node& n) const {
  uint64_t empty = 0;  // grouped keys none of whose values is stated in a live group (only optional ones can be)
  for (size_t k = 0; k < n.keys.size() && n.grouped; ++k)
    if ((n.grouped >> k) & 1) {
      const Node& v = nodes_[static_cast<size_t>(n.key_nodes[k])];
      const size_t count = v.groups.size();
      const uint64_t all = count >= 64 ? ~uint64_t(0) : (uint64_t(1) << count) - 1;
      if (((excluded_by_groups(v, f.live) | excluded_as_used(v, f.used)) & all) == all) empty |= uint64_t(1) << k;
    }
  if (!opt_.sorted_keys) return f.seen | empty;
  const int keys = static_cast<int>(n.keys.size());
  int highest = -1;  // the last key written
  for (int i = 0; i < keys && i < 64; ++i)
    if ((f.seen >> i) & 1) highest = i;
  uint64_t out = 0;
  for (int i = 0; i <= highest; ++i) out |= uint64_t(1) << i;
  int next_required = keys;  // keys beyond the first unwritten required one would skip it
  for (int i = highest + 1; i < keys && i < 64; ++i)
    if ((n.required >> i) & 1) {
      next_required = i;
      break;
    }
  for (int i = next_required + 1; i < keys && i < 64; ++i) out |= uint64_t(1) << i;
  return out | empty;
}

bool ToolCallGrammar::number_complete(const Frame& f, const Node& n) const {
  if (f.len == 0 || !is_digit(f.num[f.len - 1])) return false;
  if (!n.number_forms.empty()) {
    const auto it = std::find(n.number_forms.begin(), n.number_forms.end(), std::string_view(f.num, f.len));
    const size_t i = static_cast<size_t>(it - n.number_forms.begin());
    return it != n.number_forms.end() && !(i < 64 && ((f.taken >> i) & 1));
  }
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
      const uint64_t seen = f.kind == kKey ? unavailable_keys(s.stack[s.depth - 2], n) : f.taken;  // keys / literals excluded
      int lo = f.hi, hi = f.lo;  // new range (sorted candidates with the same prefix are contiguous)
      for (int i = f.lo; i < f.hi; ++i) {
        const auto& cand = cands[i];
        if (static_cast<int>(cand.size()) > f.pos && cand[f.pos] == c && !(i < 64 && ((seen >> i) & 1))) {
          lo = std::min(lo, i);
          hi = std::max(hi, i + 1);
        }
      }
      if (lo >= hi) return false;
      f.lo = lo, f.hi = hi;
      ++f.pos;
      for (int i = lo; i < hi; ++i)
        if (static_cast<int>(cands[i].size()) == f.pos && !(i < 64 && ((seen >> i) & 1))) {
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
        if (!n.number_forms.empty()) {
          bool any = false;
          for (size_t i = 0; i < n.number_forms.size() && !any; ++i)
            any = !(i < 64 && ((f.taken >> i) & 1)) && n.number_forms[i].compare(0, trial.len, trial.num, trial.len) == 0;
          if (!any) return false;
        }
        f = trial;
        return true;
      }
      if (!number_complete(f, n)) return false;
      if (!n.number_forms.empty())
        f.key = static_cast<int32_t>(std::find(n.number_forms.begin(), n.number_forms.end(), std::string_view(f.num, f.len)) -
                                     n.number_forms.begin());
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
          if (c != '"' || (unavailable_keys(f, n) & all) == all) return false;
          f.phase = 2;
          push(s, kKey, f.node);
          return feed_json(s, c);
        case 6:
          if (c == '}') return (n.required & ~f.seen) == 0 ? finish_child(s) : false;
          if (c != ',' || (unavailable_keys(f, n) & all) == all) return false;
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

namespace {
bool ident_char(unsigned char c) { return std::isalnum(c) || c == '_'; }
}  // namespace

std::vector<nlohmann::json> context_numbers(std::string_view context, const std::string& unit) {
  const std::string whole(context);
  std::vector<nlohmann::json> out;
  std::vector<std::string> seen;
  for (size_t i = 0; i < context.size(); ++i) {
    if (!is_digit(context[i])) continue;
    if (i > 0 && (ident_char(static_cast<unsigned char>(context[i - 1])) || context[i - 1] == '.' || context[i - 1] == '-')) {
      while (i + 1 < context.size() && is_digit(context[i + 1])) ++i;  // inside a word (t12, rib8) or a fraction
      continue;
    }
    size_t j = i;
    while (j < context.size() && is_digit(context[j])) ++j;
    if (j + 1 < context.size() && context[j] == '.' && is_digit(context[j + 1])) {
      ++j;
      while (j < context.size() && is_digit(context[j])) ++j;
    }
    const std::string text(context.substr(i, j - i));
    i = j - 1;
    if (!unit.empty() && text::unit_follows(whole, j, unit) == std::string::npos) continue;
    if (text.size() > 12 || std::find(seen.begin(), seen.end(), text) != seen.end()) continue;
    seen.push_back(text);
    nlohmann::json v;
    if (text.find('.') == std::string::npos) v = std::stoll(text);
    else v = std::stod(text);
    const std::string form = v.dump();
    if (std::none_of(out.begin(), out.end(), [&](const nlohmann::json& o) { return o.dump() == form; })) out.push_back(v);
  }
  return out;
}

std::vector<std::string> name_context_keys() {
  return {"organ", "side", "start", "end", "probe_orientation", "pose", "instruction"};
}

std::vector<std::string> default_context_keys() {
  std::vector<std::string> k = name_context_keys();
  for (const char* n : {"speed_mm_s", "force_n", "min_confidence", "force_step_n", "max_force_n", "tolerance_mm", "max_shift_mm", "duration_s"})
    k.push_back(n);
  return k;
}

std::vector<std::string> unknown_argument_keys(const nlohmann::json& tools, const std::vector<std::string>& keys) {
  std::vector<std::string> out;
  for (const std::string& k : keys) {
    bool found = false;
    for (const auto& e : tools) {
      const nlohmann::json& fn = e.contains("function") ? e["function"] : e;
      found |= fn.contains("parameters") && fn["parameters"].contains("properties") && fn["parameters"]["properties"].contains(k);
    }
    if (!found) out.push_back(k);
  }
  return out;
}

bool context_names_value(std::string_view context, std::string_view value) {
  return text::names_identifier(std::string(context), std::string(value));
}

bool context_states_value(std::string_view context, const nlohmann::json& value) {
  if (value.is_string()) return context_names_value(context, value.get<std::string>());
  if (!value.is_number()) return false;
  const std::vector<nlohmann::json> nums = context_numbers(context);
  return std::any_of(nums.begin(), nums.end(), [&](const nlohmann::json& n) { return n.get<double>() == value.get<double>(); });
}

nlohmann::json restrict_enums_to_context(const nlohmann::json& tools, std::string_view context,
                                         const std::vector<std::string>& keys, bool group_by_line) {
  nlohmann::json out = tools;
  if (!out.is_array()) return out;
  const std::vector<std::string> lines = text::split(std::string(context), '\n');
  // x-stated-in: per kept value the lines that state it; none when a value is stated across lines or the
  // context has more lines (or the property more values) than a group mask holds
  auto group = [&](nlohmann::json& schema, const std::string& unit) {
    if (!group_by_line || lines.size() > 64 || schema["enum"].size() > 64) return;
    nlohmann::json si = nlohmann::json::array();
    for (const nlohmann::json& v : schema["enum"]) {
      nlohmann::json at = nlohmann::json::array();
      for (size_t l = 0; l < lines.size(); ++l) {
        bool states = false;
        if (v.is_string()) {
          states = context_names_value(lines[l], v.get<std::string>());
        } else {
          for (const nlohmann::json& n : context_numbers(lines[l], unit)) states = states || n.get<double>() == v.get<double>();
        }
        if (states) at.push_back(l);
      }
      if (at.empty()) return;
      si.push_back(at);
    }
    schema["x-stated-in"] = si;
  };
  for (size_t t = 0; t < out.size(); ++t) {
    nlohmann::json& fn = out[t].contains("function") ? out[t]["function"] : out[t];
    if (!fn.contains("parameters") || !fn["parameters"].contains("properties")) continue;
    nlohmann::json& props = fn["parameters"]["properties"];
    for (auto& [key, schema] : props.items()) {
      if (std::find(keys.begin(), keys.end(), key) == keys.end()) continue;
      const std::string type = schema.is_object() ? schema.value("type", "") : "";
      if ((type == "number" || type == "integer") && !schema.contains("enum")) {
        nlohmann::json kept = nlohmann::json::array();
        const std::string unit = schema.contains("x-unit") && schema["x-unit"].is_string() ? schema["x-unit"].get<std::string>() : "";
        for (const nlohmann::json& v : context_numbers(context, unit)) {
          const double d = v.get<double>();
          if (type == "integer" && !v.is_number_integer()) continue;
          if (schema.contains("minimum") && d < schema["minimum"].get<double>()) continue;
          if (schema.contains("maximum") && d > schema["maximum"].get<double>()) continue;
          if (schema.contains("exclusiveMinimum") && schema["exclusiveMinimum"].is_number() && d <= schema["exclusiveMinimum"].get<double>()) continue;
          if (schema.contains("exclusiveMaximum") && schema["exclusiveMaximum"].is_number() && d >= schema["exclusiveMaximum"].get<double>()) continue;
          kept.push_back(v);
        }
        if (!kept.empty()) {
          schema["enum"] = kept;
          group(schema, unit);
        }
        continue;
      }
      if (!schema.is_object() || !schema.contains("enum") || !schema["enum"].is_array()) continue;
      nlohmann::json kept = nlohmann::json::array();
      for (const auto& v : schema["enum"])
        if (v.is_string() && context_names_value(context, v.get<std::string>())) kept.push_back(v);
      if (!kept.empty()) {
        schema["enum"] = kept;
        group(schema, "");
      }
    }
    // Each x-distinct property needs as many values as the group has members, or the call could not be
    // finished: where the context names fewer, the group keeps the catalog's enums.
    const nlohmann::json distinct = fn["parameters"].value("x-distinct", nlohmann::json::array());
    bool short_enum = false;
    for (const auto& d : distinct)
      if (d.is_string() && props.contains(d.get<std::string>()) && props[d.get<std::string>()].contains("enum"))
        short_enum |= props[d.get<std::string>()]["enum"].size() < distinct.size();
    if (short_enum) {
      const nlohmann::json& orig = tools[t].contains("function") ? tools[t]["function"] : tools[t];
      for (const auto& d : distinct)
        if (d.is_string() && props.contains(d.get<std::string>()))
          props[d.get<std::string>()] = orig["parameters"]["properties"][d.get<std::string>()];
    }
  }
  return out;
}

}  // namespace russ::model

// Parser (recursive descent) and evaluator of annotation conditions.
#include "guidelines/condition.h"

#include <cctype>

#include "common/error.h"
#include "common/json_util.h"
#include "common/text.h"

namespace russ {

using nlohmann::json;

struct Condition::Node {
  enum Kind { Or, And, Not, Cmp } kind;
  std::vector<std::shared_ptr<const Node>> kids;
  std::string var, op;
  json value;
};

namespace {

struct Token {
  enum Kind { Ident, Number, Op, LParen, RParen, End } kind;
  std::string text;
};

std::vector<Token> lex(const std::string& s) {
  std::vector<Token> out;
  size_t i = 0;
  while (i < s.size()) {
    const char c = s[i];
    if (std::isspace(static_cast<unsigned char>(c))) { ++i; continue; }
    if (c == '(') { out.push_back({Token::LParen, "("}); ++i; continue; }
    if (c == ')') { out.push_back({Token::RParen, ")"}); ++i; continue; }
    if (c == '=' || c == '!' || c == '<' || c == '>') {
      std::string op(1, c);
      if (i + 1 < s.size() && s[i + 1] == '=') op += '=';
      if (op == "=" || op == "!") fail("unknown operator '" + op + "' in condition '" + s + "'", "use ==, !=, <, <=, >, >=, and, or, not");
      out.push_back({Token::Op, op});
      i += op.size();
      continue;
    }
    if (std::isdigit(static_cast<unsigned char>(c)) || c == '-' || c == '.') {
      size_t j = i + 1;
      while (j < s.size() && (std::isdigit(static_cast<unsigned char>(s[j])) || s[j] == '.' || s[j] == 'e' || s[j] == 'E')) ++j;
      out.push_back({Token::Number, s.substr(i, j - i)});
      i = j;
      continue;
    }
    if (std::isalpha(static_cast<unsigned char>(c)) || c == '_') {
      size_t j = i + 1;
      while (j < s.size() && (std::isalnum(static_cast<unsigned char>(s[j])) || s[j] == '_')) ++j;
      out.push_back({Token::Ident, s.substr(i, j - i)});
      i = j;
      continue;
    }
    fail(std::string("unexpected character '") + c + "' in condition '" + s + "'");
  }
  out.push_back({Token::End, ""});
  return out;
}

class Parser {
 public:
  Parser(const std::string& src) : src_(src), toks_(lex(src)) {}
  std::shared_ptr<const Condition::Node> parse() {
    auto n = parse_or();
    if (peek().kind != Token::End) fail("unexpected '" + peek().text + "' in condition '" + src_ + "'");
    return n;
  }

 private:
  using NodeP = std::shared_ptr<const Condition::Node>;
  const Token& peek() const { return toks_[pos_]; }
  bool is_word(const char* w) const { return peek().kind == Token::Ident && peek().text == w; }
  NodeP parse_or() {
    auto first = parse_and();
    if (!is_word("or")) return first;
    auto n = std::make_shared<Condition::Node>();
    n->kind = Condition::Node::Or;
    n->kids.push_back(first);
    while (is_word("or")) { ++pos_; n->kids.push_back(parse_and()); }
    return n;
  }
  NodeP parse_and() {
    auto first = parse_unary();
    if (!is_word("and")) return first;
    auto n = std::make_shared<Condition::Node>();
    n->kind = Condition::Node::And;
    n->kids.push_back(first);
    while (is_word("and")) { ++pos_; n->kids.push_back(parse_unary()); }
    return n;
  }
  NodeP parse_unary() {
    if (is_word("not")) {
      ++pos_;
      auto n = std::make_shared<Condition::Node>();
      n->kind = Condition::Node::Not;
      n->kids.push_back(parse_unary());
      return n;
    }
    if (peek().kind == Token::LParen) {
      ++pos_;
      auto n = parse_or();
      if (peek().kind != Token::RParen) fail("missing ')' in condition '" + src_ + "'");
      ++pos_;
      return n;
    }
    if (peek().kind != Token::Ident || is_word("and") || is_word("or"))
      fail("expected an observation name in condition '" + src_ + "'" + (peek().text.empty() ? "" : ", found '" + peek().text + "'"));
    auto n = std::make_shared<Condition::Node>();
    n->kind = Condition::Node::Cmp;
    n->var = toks_[pos_++].text;
    if (peek().kind != Token::Op) {
      n->op = "==";
      n->value = true;
      return n;
    }
    n->op = toks_[pos_++].text;
    const Token& v = peek();
    if (v.kind == Token::Number) {
      try {
        size_t used = 0;
        const double d = std::stod(v.text, &used);
        if (used != v.text.size()) throw std::invalid_argument("trailing");
        n->value = d;
      } catch (const std::exception&) {
        fail("bad number '" + v.text + "' in condition '" + src_ + "'");
      }
    } else if (v.kind == Token::Ident) {
      if (v.text == "true") n->value = true;
      else if (v.text == "false") n->value = false;
      else n->value = v.text;
    } else {
      fail("expected a value after '" + n->op + "' in condition '" + src_ + "'");
    }
    ++pos_;
    if ((n->op != "==" && n->op != "!=") && !n->value.is_number())
      fail("operator '" + n->op + "' needs a number in condition '" + src_ + "'");
    return n;
  }

  std::string src_;
  std::vector<Token> toks_;
  size_t pos_ = 0;
};

bool eval_node(const Condition::Node& n, const std::map<std::string, json>& vars) {
  switch (n.kind) {
    case Condition::Node::Or:
      for (const auto& k : n.kids) if (eval_node(*k, vars)) return true;
      return false;
    case Condition::Node::And:
      for (const auto& k : n.kids) if (!eval_node(*k, vars)) return false;
      return true;
    case Condition::Node::Not:
      return !eval_node(*n.kids[0], vars);
    case Condition::Node::Cmp: {
      auto it = vars.find(n.var);
      if (it == vars.end() || it->second.is_null()) return false;
      const json& v = it->second;
      if (n.op == "==") return json_equal(v, n.value);
      if (n.op == "!=") return !json_equal(v, n.value);
      if (!v.is_number()) return false;
      const double a = v.get<double>(), b = n.value.get<double>();
      if (n.op == "<") return a < b;
      if (n.op == "<=") return a <= b;
      if (n.op == ">") return a > b;
      if (n.op == ">=") return a >= b;
      return false;
    }
  }
  return false;
}

void collect(const Condition::Node& n, std::vector<Condition::Comparison>& out) {
  if (n.kind == Condition::Node::Cmp) {
    out.push_back({n.var, n.op, n.value});
    return;
  }
  for (const auto& k : n.kids) collect(*k, out);
}

}  // namespace

Condition Condition::parse(const std::string& source) {
  if (text::trim(source).empty()) fail("empty condition");
  Condition c;
  c.source_ = source;
  c.root_ = Parser(source).parse();
  return c;
}

bool Condition::eval(const std::map<std::string, json>& vars) const { return eval_node(*root_, vars); }

std::vector<Condition::Comparison> Condition::comparisons() const {
  std::vector<Comparison> out;
  collect(*root_, out);
  return out;
}

std::vector<std::string> Condition::check(const ToolCatalog& catalog) const {
  std::vector<std::string> problems;
  const auto& vars = catalog.observation_vars();
  std::vector<std::string> names;
  for (const auto& kv : vars) names.push_back(kv.first);
  for (const auto& c : comparisons()) {
    auto it = vars.find(c.var);
    if (it == vars.end()) {
      problems.push_back("unknown observation '" + text::clip(c.var) + "'" + text::did_you_mean(c.var, names) +
                         "; tools report: " + text::join(names, ", "));
      continue;
    }
    const ObservationVar& v = it->second;
    const std::string shown = c.value.is_string() ? c.value.get<std::string>() : c.value.dump();
    if (v.type == "boolean" && !c.value.is_boolean())
      problems.push_back("'" + c.var + "' is a boolean; compare it with true or false, not '" + shown + "'");
    else if ((v.type == "number" || v.type == "integer") && !c.value.is_number())
      problems.push_back("'" + c.var + "' is a number; '" + shown + "' is not");
    else if (v.type == "enum") {
      bool ok = c.value.is_string();
      if (ok) {
        ok = false;
        for (const auto& e : v.values) ok = ok || e == c.value.get<std::string>();
      }
      if (!ok)
        problems.push_back("'" + text::clip(shown) + "' is not a value of '" + c.var + "' (" + text::join(v.values, ", ") + ")" +
                           (c.value.is_string() ? text::did_you_mean(shown, v.values) : ""));
    }
  }
  return problems;
}

}  // namespace russ

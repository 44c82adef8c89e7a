// Condition — the little expression language of guideline annotations, evaluated against the latest
// observation variables: `contact == poor`, `organ_centered == false and offset_mm > 10`, `not breath_held`.
// Grammar:  expr := and ('or' and)* ; and := unary ('and' unary)* ; unary := 'not' unary | '(' expr ')' | cmp
//           cmp := VAR [op VALUE] ; op := == != < <= > >= ; VALUE := identifier | number | true | false
// A bare VAR means VAR == true. A comparison with a variable that has not been observed yet is false.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reward/catalog.h"

namespace russ {

class Condition {
 public:
  // Parses; throws russ::Error (message without location: the caller adds file:line).
  static Condition parse(const std::string& source);

  bool eval(const std::map<std::string, nlohmann::json>& vars) const;
  const std::string& source() const { return source_; }
  // Every (variable, compared value) pair, for validation against the catalog's observation variables.
  struct Comparison {
    std::string var;
    std::string op;
    nlohmann::json value;
  };
  std::vector<Comparison> comparisons() const;
  // Problems with variables/values relative to the catalog ("unknown observation 'contactt'", ...).
  std::vector<std::string> check(const ToolCatalog& catalog) const;

  struct Node;

 private:
  std::string source_;
  std::shared_ptr<const Node> root_;
};

}  // namespace russ

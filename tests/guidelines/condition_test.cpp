// Tests of the annotation condition language: parsing, evaluation on observation variables, catalog checks.
#include <gtest/gtest.h>

#include "guidelines/condition.h"

using namespace russ;
using nlohmann::json;

namespace {
const std::map<std::string, json> kVars = {
    {"contact", "poor"}, {"organ_visible", true}, {"offset_mm", 14.5}, {"breath_held", false}};
bool eval(const std::string& s) { return Condition::parse(s).eval(kVars); }
}  // namespace

TEST(Condition, ComparesEnumsBooleansAndNumbers) {
  EXPECT_TRUE(eval("contact == poor"));
  EXPECT_FALSE(eval("contact == good"));
  EXPECT_TRUE(eval("contact != good"));
  EXPECT_TRUE(eval("organ_visible == true"));
  EXPECT_TRUE(eval("organ_visible"));
  EXPECT_TRUE(eval("not breath_held"));
  EXPECT_TRUE(eval("offset_mm > 10"));
  EXPECT_TRUE(eval("offset_mm <= 14.5"));
  EXPECT_FALSE(eval("offset_mm < 14.5"));
}

TEST(Condition, AndOrNotAndParenthesesFollowPrecedence) {
  EXPECT_TRUE(eval("contact == good or organ_visible and offset_mm > 10"));
  EXPECT_FALSE(eval("(contact == good or organ_visible) and offset_mm > 20"));
  EXPECT_TRUE(eval("not (contact == good)"));
}

TEST(Condition, UnobservedVariablesMakeComparisonsFalse) {
  EXPECT_FALSE(eval("shadowing == true"));
  EXPECT_FALSE(eval("shadowing == false"));
  EXPECT_TRUE(eval("not shadowing"));
}

TEST(Condition, SyntaxErrorsAreReported) {
  for (const char* bad : {"", "contact =", "contact = poor", "(contact == poor", "contact == poor and", "offset_mm > big",
                          "contact == poor )", "== poor", "a $ b"}) {
    EXPECT_THROW(Condition::parse(bad), Error) << bad;
  }
}

TEST(Condition, CheckAgainstCatalogFindsUnknownNamesAndBadValues) {
  const ToolCatalog cat = ToolCatalog::load(std::string(RUSS_DEFAULT_HANDBOOK) + "/tools.json");
  EXPECT_TRUE(Condition::parse("contact == poor and not organ_centered").check(cat).empty());
  EXPECT_EQ(Condition::parse("contact == excellent").check(cat).size(), 1u);
  EXPECT_EQ(Condition::parse("organ_visible == 3").check(cat).size(), 1u);
  EXPECT_EQ(Condition::parse("offset_mm == far").check(cat).size(), 1u);
  EXPECT_EQ(Condition::parse("organ_seen").check(cat).size(), 1u);
}

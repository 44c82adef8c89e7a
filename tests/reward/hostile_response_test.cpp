// Hostile-input regression tests for the protocol parser and the dense reward (issue 22): the parser never
// throws and returns only valid UTF-8, whatever the model (or an attacker) writes.
#include <gtest/gtest.h>

#include "common/text.h"
#include "reward/dense_reward.h"
#include "reward/protocol.h"

using namespace russ;
using nlohmann::json;

namespace {

const ToolCatalog& catalog() {
  static const ToolCatalog c = ToolCatalog::load(std::string(RUSS_DEFAULT_HANDBOOK) + "/tools.json");
  return c;
}

std::string tool_text(const std::string& block) { return "<think>x</think><tool>" + block + "</tool>"; }

// parse_response must not throw, and everything it returns must be dumpable as strict JSON.
ParsedResponse parse_checked(const std::string& text) {
  ParsedResponse p;
  EXPECT_NO_THROW(p = parse_response(text, &catalog())) << text.substr(0, 60);
  EXPECT_EQ(text::utf8_invalid_at(p.error), std::string::npos) << p.error;
  EXPECT_EQ(text::utf8_invalid_at(p.think), std::string::npos);
  for (const auto& pr : p.problems) EXPECT_EQ(text::utf8_invalid_at(pr), std::string::npos) << pr;
  EXPECT_NO_THROW(json({{"think", p.think}, {"error", p.error}, {"problems", p.problems}}).dump());
  return p;
}

}  // namespace

TEST(HostileResponse, IllFormedUtf8InsideTheToolBlockIsInvalidJsonNotAnException) {
  const ParsedResponse p = parse_checked(tool_text("{\"name\": \"finish\", \"arguments\": {\"summary\": \"\xff\xfe\"}}"));
  EXPECT_EQ(p.status, ParseStatus::InvalidJson);
  EXPECT_FALSE(p.call);
  const ParsedResponse bare = parse_checked(tool_text("\xc3\x28"));
  EXPECT_EQ(bare.status, ParseStatus::InvalidJson);
}

TEST(HostileResponse, IllFormedUtf8InTheReasoningIsReplacedSoTheAnswerStaysDumpable) {
  const ParsedResponse p = parse_checked("<think>bad \xff byte</think><tool>{\"name\": \"finish\", \"arguments\": {\"status\": \"success\"}}</tool>");
  EXPECT_EQ(p.status, ParseStatus::Ok);
  EXPECT_EQ(p.think, "bad \xef\xbf\xbd byte");
}

TEST(HostileResponse, HugeAndVeryLongNumbersAreInvalidJson) {
  for (const std::string& n : {std::string("1e309"), std::string("-1e999"), std::string(10000, '9'), "0." + std::string(5000, '1')}) {
    const ParsedResponse p = parse_checked(tool_text("{\"name\": \"adjust_contact\", \"arguments\": {\"min_confidence\": " + n + "}}"));
    EXPECT_EQ(p.status, ParseStatus::InvalidJson) << n.substr(0, 20);
  }
}

TEST(HostileResponse, DeeplyNestedArgumentsAreInvalidJsonNotAStackOverflow) {
  std::string deep;
  for (int i = 0; i < 60000; ++i) deep += "{\"a\":";
  deep += "1";
  for (int i = 0; i < 60000; ++i) deep += "}";
  const ParsedResponse p = parse_checked(tool_text("{\"name\": \"finish\", \"arguments\": " + deep + "}"));
  EXPECT_EQ(p.status, ParseStatus::InvalidJson);
  EXPECT_NE(p.error.find("nesting deeper than"), std::string::npos) << p.error;
  const DenseArgumentReward reward(catalog());
  const RewardBreakdown b = reward.score_text(ToolCall{"finish", {{"status", "success"}}}, tool_text("{\"name\": \"finish\", \"arguments\": " + deep + "}"));
  EXPECT_FALSE(b.valid);
  EXPECT_DOUBLE_EQ(b.reward, -0.5);
}

TEST(HostileResponse, AStringArgumentContainingTheClosingTagParses) {
  const ToolCall call{"finish", {{"status", "success"}, {"summary", "the tag </tool> and <tool> are only text here"}}};
  const std::string text = render_response("done", call);
  const ParsedResponse p = parse_checked(text);
  ASSERT_TRUE(p.call) << p.error;
  EXPECT_EQ(p.status, ParseStatus::Ok) << p.error;
  EXPECT_EQ(*p.call, call);
  // an unbalanced block still ends at its first </tool>
  EXPECT_EQ(parse_checked(tool_text("{\"name\": \"finish\"") + " tail").status, ParseStatus::InvalidJson);
  EXPECT_EQ(parse_checked("<think>x</think><tool>{\"name\": \"finish\", \"s\": \"</tool>").status, ParseStatus::InvalidJson);
}

TEST(HostileResponse, ATenMegabyteToolNameIsUnknownQuicklyAndTheMessageIsClipped) {
  const std::string name(10 << 20, 'q');
  const ParsedResponse p = parse_checked(tool_text("{\"name\": \"" + name + "\", \"arguments\": {}}"));
  EXPECT_EQ(p.status, ParseStatus::UnknownTool);
  EXPECT_LT(p.error.size(), 1000u);
}

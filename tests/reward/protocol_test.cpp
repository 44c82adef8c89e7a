// Tests of the <think>/<tool> protocol: rendering, round trips, every failure class, and no throw on any text.
#include <gtest/gtest.h>

#include <random>

#include "reward/protocol.h"

using namespace russ;
using nlohmann::json;

namespace {
const ToolCatalog& catalog() {
  static const ToolCatalog c = ToolCatalog::load(std::string(RUSS_DEFAULT_HANDBOOK) + "/tools.json");
  return c;
}
const ToolCall kFinish{"finish", {{"status", "success"}}};
ParseStatus status_of(const std::string& text) { return parse_response(text, &catalog()).status; }
}  // namespace

TEST(Protocol, RenderHasFixedShape) {
  EXPECT_EQ(render_response("done", kFinish),
            "<think>done</think><tool>{\"name\": \"finish\", \"arguments\": {\"status\": \"success\"}}</tool>");
}

TEST(Protocol, RenderRejectsTagsInsideReasoning) { EXPECT_THROW(render_response("a <tool> b", kFinish), Error); }

TEST(Protocol, RoundTripPreservesThinkAndCall) {
  const ToolCall c{"execute_robot", {{"target", "trajectory"}, {"purpose", "scan"}, {"speed_mm_s", 12.5}, {"force_n", 8}}};
  const auto p = parse_response(render_response("Contact was good, so I scan.", c), &catalog());
  ASSERT_TRUE(p.valid()) << p.error;
  EXPECT_EQ(p.think, "Contact was good, so I scan.");
  ASSERT_TRUE(p.call);
  EXPECT_EQ(*p.call, c);
}

TEST(Protocol, WhitespaceAroundBlocksIsAllowed) {
  EXPECT_EQ(status_of("  \n<think> a </think>\n  <tool> {\"name\": \"finish\", \"arguments\": {\"status\": \"failed\"}} </tool>\n"),
            ParseStatus::Ok);
}

TEST(Protocol, ClassifiesFatalFailures) {
  EXPECT_EQ(status_of(""), ParseStatus::Empty);
  EXPECT_EQ(status_of("   \n"), ParseStatus::Empty);
  EXPECT_EQ(status_of("<think>hmm</think> I will finish"), ParseStatus::NoToolBlock);
  EXPECT_EQ(status_of("<think>a</think><tool>{\"name\": \"finish\""), ParseStatus::UnclosedToolBlock);
  EXPECT_EQ(status_of("<think>a</think><tool>{name: finish}</tool>"), ParseStatus::InvalidJson);
  EXPECT_EQ(status_of("<think>a</think><tool>[\"finish\"]</tool>"), ParseStatus::NotAnObject);
  EXPECT_EQ(status_of("<think>a</think><tool>{\"tool\": \"finish\"}</tool>"), ParseStatus::MissingName);
  EXPECT_EQ(status_of("<think>a</think><tool>{\"name\": 3}</tool>"), ParseStatus::MissingName);
  EXPECT_EQ(status_of("<think>a</think><tool>{\"name\": \"finish\", \"arguments\": \"{}\"}</tool>"), ParseStatus::BadArguments);
  for (const char* t : {"", "x", "<tool>{</tool>"}) EXPECT_FALSE(parse_response(t, &catalog()).call.has_value());
}

TEST(Protocol, ClassifiesNonFatalFailuresAndKeepsTheCall) {
  const std::string good = render_tool_block(kFinish);
  struct Case {
    std::string text;
    ParseStatus status;
  } cases[] = {
      {"<think>a</think><tool>{\"name\": \"teleport\", \"arguments\": {}}</tool>", ParseStatus::UnknownTool},
      {"<think>a</think><tool>{\"name\": \"finish\", \"arguments\": {\"status\": \"great\"}}</tool>", ParseStatus::SchemaViolation},
      {"<think>a</think><tool>{\"name\": \"finish\"}</tool>", ParseStatus::SchemaViolation},
      {"<think>a</think><tool>{\"name\": \"finish\", \"arguments\": {\"status\": \"success\"}, \"id\": 1}</tool>", ParseStatus::ExtraTopLevelKeys},
      {good, ParseStatus::MissingThink},
      {"<think>never closed " + good, ParseStatus::UnclosedThink},
      {"Sure! <think>a</think>" + good, ParseStatus::TextOutsideBlocks},
      {"<think>a</think> so: " + good, ParseStatus::TextOutsideBlocks},
      {"<think>a</think>" + good + " Done.", ParseStatus::TextAfterBlock},
      {"<think>a</think>" + good + good, ParseStatus::MultipleToolBlocks},
  };
  for (const auto& c : cases) {
    const auto p = parse_response(c.text, &catalog());
    EXPECT_EQ(p.status, c.status) << c.text << " -> " << parse_status_name(p.status);
    EXPECT_TRUE(p.call.has_value()) << c.text;
    EXPECT_FALSE(p.valid());
    EXPECT_FALSE(p.error.empty());
  }
}

TEST(Protocol, SchemaViolationMessageNamesTheArgument) {
  const auto p = parse_response(
      "<think>a</think><tool>{\"name\": \"execute_robot\", \"arguments\": {\"target\": \"trajectory\", \"purpose\": \"scan\", "
      "\"speed_mm_s\": 150}}</tool>",
      &catalog());
  EXPECT_EQ(p.status, ParseStatus::SchemaViolation);
  EXPECT_NE(p.error.find("speed_mm_s"), std::string::npos) << p.error;
  EXPECT_NE(p.error.find("maximum 100"), std::string::npos) << p.error;
}

TEST(Protocol, MostSevereProblemIsReportedFirst) {
  // unknown tool AND text after block: the unknown tool matters more
  const auto p = parse_response("<think>a</think><tool>{\"name\": \"x\", \"arguments\": {}}</tool> bye", &catalog());
  EXPECT_EQ(p.status, ParseStatus::UnknownTool);
  EXPECT_EQ(p.problems.size(), 2u);
}

TEST(Protocol, WithoutCatalogOnlyFormatIsChecked) {
  EXPECT_EQ(parse_response("<think>a</think><tool>{\"name\": \"anything\", \"arguments\": {\"q\": 1}}</tool>").status, ParseStatus::Ok);
}

TEST(Protocol, NeverThrowsOnRandomText) {
  const std::vector<std::string> atoms = {"<think>", "</think>", "<tool>", "</tool>", "{", "}", "[", "]", "\"name\"", ":",
                                          ",", "\"finish\"", "\"arguments\"", " ", "x", "1", "\\", "\"", "null", "\xff", "\n"};
  std::mt19937 rng(7);
  for (int i = 0; i < 5000; ++i) {
    std::string s;
    const int n = static_cast<int>(rng() % 30);
    for (int j = 0; j < n; ++j) s += atoms[rng() % atoms.size()];
    EXPECT_NO_THROW({
      const auto p = parse_response(s, &catalog());
      (void)p;
    }) << s;
  }
}

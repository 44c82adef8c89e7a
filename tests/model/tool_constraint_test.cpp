// ToolCallGrammar: accepts exactly the protocol's schema-valid calls for the handbook catalog.
#include <gtest/gtest.h>

#include "common/error.h"
#include "model/tool_constraint.h"
#include "tests/model/test_util.h"

using namespace russ::model;
using russ::model::testing::handbook_tools;

namespace {

std::string wrap(const std::string& json) { return "<think>Step 2 says plan.</think><tool>" + json + "</tool>"; }

}  // namespace

TEST(ToolGrammar, AcceptsSchemaValidCallsInTheRenderersForm) {
  const ToolCallGrammar g(handbook_tools());
  EXPECT_TRUE(g.accepts(wrap(R"({"name": "plan_trajectory", "arguments": {"organ": "kidney", "side": "right", )"
                             R"("start": "right_costal_margin", "end": "right_iliac_crest", "probe_orientation": "longitudinal"}})")));
  EXPECT_TRUE(g.accepts(wrap(R"({"name": "execute_robot", "arguments": {"force_n": 12.5, "purpose": "scan", )"
                             R"("speed_mm_s": 20, "target": "trajectory"}})")));
  EXPECT_TRUE(g.accepts(wrap(R"({"name": "voice_guidance", "arguments": {"instruction": "breath_hold", )"
                             R"("message": "Breathe in and hold \"now\"", "duration_s": 10}})")));
  EXPECT_TRUE(g.accepts(wrap(R"({"name": "adjust_contact", "arguments": {"min_confidence": 0.65, "force_step_n": 0, )"
                             R"("max_force_n": 30}})")));
  EXPECT_TRUE(g.accepts(wrap(R"({"name": "finish", "arguments": {"status": "success"}})")));
  EXPECT_TRUE(g.accepts("<think></think><tool>{\"name\": \"finish\", \"arguments\": {\"status\": \"success\"}}</tool>"));
}

TEST(ToolGrammar, RejectsCallsOutsideTheSchema) {
  const ToolCallGrammar g(handbook_tools());
  const std::vector<std::string> bad = {
      R"({"name": "fly_away", "arguments": {}})",                                             // unknown tool
      R"({"name": "finish", "arguments": {}})",                                               // missing required
      R"({"name": "finish", "arguments": {"status": "maybe"}})",                              // not in enum
      R"({"name": "finish", "arguments": {"status": "success", "extra": 1}})",                   // unknown key
      R"({"name": "finish", "arguments": {"status": "success", "status": "success"}})",             // duplicate key
      R"({"name": "execute_robot", "arguments": {"target": "pose", "purpose": "scan", "speed_mm_s": 101}})",  // max
      R"({"name": "execute_robot", "arguments": {"target": "pose", "purpose": "scan", "speed_mm_s": 0.5}})",  // min
      R"({"name": "execute_robot", "arguments": {"target": "pose", "purpose": "scan", "speed_mm_s": "5"}})",  // type
      R"({"name": "execute_robot", "arguments": {"target": "pose", "purpose": "scan", "speed_mm_s": 05}})",   // JSON
      R"({"name": "adjust_contact", "arguments": {"min_confidence": 1.5, "force_step_n": 1, "max_force_n": 3}})",
      R"({"name":"finish","arguments":{"status":"success"}})",                                   // not the renderer's form
      R"({"arguments": {"status": "success"}, "name": "finish"})",                               // name must come first
      R"({"name": "finish", "arguments": {"status": "success"}} )",                              // trailing text
  };
  for (const auto& b : bad) EXPECT_FALSE(g.accepts(wrap(b))) << b;
  EXPECT_FALSE(g.accepts("<tool>{\"name\": \"finish\", \"arguments\": {\"status\": \"success\"}}</tool>"));  // no think
  EXPECT_FALSE(g.accepts(wrap(R"({"name": "finish", "arguments": {"status": "success"}})") + "more"));
  EXPECT_FALSE(g.accepts(wrap(R"({"name": "finish", "arguments": {"status": "success"}})").substr(0, 60)));  // incomplete
}

TEST(ToolGrammar, PrefixesOfValidCallsStayAliveAndDeadEndsDieEarly) {
  const ToolCallGrammar g(handbook_tools());
  auto alive = [&](const std::string& prefix) {
    auto s = g.initial();
    return g.feed(s, prefix);
  };
  EXPECT_TRUE(alive("<think>x</think><tool>{\"name\": \"exec"));
  EXPECT_TRUE(alive("<think>x</think><tool>{\"name\": \"execute_robot\", \"arguments\": {\"speed_mm_s\": 1"));
  EXPECT_FALSE(alive("<think>x</think><tool>{\"name\": \"execute_robot\", \"arguments\": {\"speed_mm_s\": 1000"));
  EXPECT_FALSE(alive("<think>x</think><tool>{\"name\": \"execute_robot\", \"arguments\": {\"speed_mm_s\": -"));
  EXPECT_FALSE(alive("<think>x</think><tool>{\"name\": \"q"));
  EXPECT_FALSE(alive("<think>x<tool>"));  // think text may not open a tool block
}

TEST(ToolGrammar, ThinkBudgetForcesTheClosingTag) {
  ToolGrammarOptions opt;
  opt.max_think_chars = 5;
  const ToolCallGrammar g(handbook_tools(), opt);
  auto s = g.initial();
  EXPECT_TRUE(g.feed(s, "<think>abcde"));
  auto t = s;
  EXPECT_FALSE(g.feed(t, 'f'));
  EXPECT_TRUE(g.feed(s, "</think>"));
}

TEST(ToolGrammar, UnsupportedSchemasAreRejectedAtConstruction) {
  const auto tools = nlohmann::json::parse(
      R"([{"type": "function", "function": {"name": "t", "parameters": {"type": "object", "properties": {"xs": {"type": "array"}}}}}])");
  EXPECT_THROW(ToolCallGrammar{tools}, russ::Error);
  EXPECT_THROW(ToolCallGrammar{nlohmann::json::array()}, russ::Error);
}

TEST(ToolGrammar, IntegerAndBooleanAndNestedObjectSchemas) {
  const auto tools = nlohmann::json::parse(R"([{"name": "t", "parameters": {"type": "object", "required": ["n"],
      "properties": {"n": {"type": "integer", "minimum": -5, "maximum": 12}, "b": {"type": "boolean"},
                     "o": {"type": "object", "properties": {"k": {"type": "string", "maxLength": 3}}}}}}])");
  const ToolCallGrammar g(tools);
  EXPECT_TRUE(g.accepts(wrap(R"({"name": "t", "arguments": {"n": -5, "b": true, "o": {"k": "abc"}}})")));
  EXPECT_TRUE(g.accepts(wrap(R"({"name": "t", "arguments": {"o": {}, "n": 12}})")));
  EXPECT_FALSE(g.accepts(wrap(R"({"name": "t", "arguments": {"n": 1.5}})")));
  EXPECT_FALSE(g.accepts(wrap(R"({"name": "t", "arguments": {"n": 13}})")));
  EXPECT_FALSE(g.accepts(wrap(R"({"name": "t", "arguments": {"n": 1, "o": {"k": "abcd"}}})")));
  EXPECT_FALSE(g.accepts(wrap(R"({"name": "t", "arguments": {"n": 1, "b": 1}})")));
}

TEST(ToolGrammar, FreeStringsAndThinkTextStayValidUtf8) {
  const ToolCallGrammar g(handbook_tools());
  auto call = [](const std::string& message) {
    return "<think>ok</think><tool>{\"name\": \"voice_guidance\", \"arguments\": {\"instruction\": \"hold_still\", "
           "\"message\": \"" + message + "\"}}</tool>";
  };
  EXPECT_TRUE(g.accepts(call("gr\xC3\xBC\xC3\x9F dich \xF0\x9F\x98\x80")));
  EXPECT_FALSE(g.accepts(call("\xED\xA0\x80")));      // UTF-16 surrogate
  EXPECT_FALSE(g.accepts(call("\xE0\x80\xAF")));      // overlong
  EXPECT_FALSE(g.accepts(call("\xC3")));                // truncated sequence before the quote
  EXPECT_FALSE(g.accepts(call("a\\u0041")));           // \u escapes are not offered
  EXPECT_FALSE(g.accepts(call("bad\x01")));             // control character
  EXPECT_FALSE(g.accepts("<think>\xF5</think><tool>{\"name\": \"finish\", \"arguments\": {\"status\": \"success\"}}</tool>"));
}

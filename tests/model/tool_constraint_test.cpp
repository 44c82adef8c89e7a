// ToolCallGrammar: accepts exactly the protocol's schema-valid calls for the handbook catalog.
#include <gtest/gtest.h>

#include "common/error.h"
#include "common/units.h"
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

TEST(ContextEnums, KeepOnlyTheValuesTheContextNamesAsIdentifierOrWords) {
  const std::string ctx = "Plan a sweep of the Portal Vein from the navel (umbilicus) to the right ASIS (right_asis); "
                          "ask the patient to hold still (hold_still). The rightmost leftover text.";
  const nlohmann::json t = restrict_enums_to_context(handbook_tools(), ctx, {"organ", "start", "end", "side", "instruction"});
  auto enum_of = [&](const std::string& tool, const std::string& key) {
    for (const auto& e : t)
      if (e["function"]["name"] == tool) return e["function"]["parameters"]["properties"][key]["enum"];
    return nlohmann::json();
  };
  EXPECT_EQ(enum_of("plan_trajectory", "organ"), nlohmann::json({"portal_vein"}));  // words, any case
  EXPECT_EQ(enum_of("plan_trajectory", "start"), nlohmann::json({"umbilicus", "right_asis"}));
  EXPECT_EQ(enum_of("plan_trajectory", "end"), nlohmann::json({"umbilicus", "right_asis"}));
  EXPECT_EQ(enum_of("plan_trajectory", "side"), nlohmann::json({"right"}));  // not "rightmost", not "right_asis"
  EXPECT_EQ(enum_of("voice_guidance", "instruction"), nlohmann::json({"hold_still"}));
  EXPECT_EQ(enum_of("plan_trajectory", "probe_orientation").size(), 3u);  // not a restricted key
  EXPECT_EQ(enum_of("refine_trajectory", "organ"), nlohmann::json({"portal_vein"}));
  // An enum none of whose values the context names stays whole.
  const nlohmann::json none = restrict_enums_to_context(handbook_tools(), "nothing relevant", {"organ"});
  EXPECT_EQ(none, handbook_tools());
  // The grammar of the restricted tools refuses the other landmarks.
  const ToolCallGrammar g(t);
  EXPECT_TRUE(g.accepts(wrap(R"({"name": "plan_trajectory", "arguments": {"end": "right_asis", "organ": "portal_vein", )"
                             R"("probe_orientation": "transverse", "side": "right", "start": "umbilicus"}})")));
  EXPECT_FALSE(g.accepts(wrap(R"({"name": "plan_trajectory", "arguments": {"end": "l5_spinous", "organ": "portal_vein", )"
                              R"("probe_orientation": "transverse", "side": "right", "start": "umbilicus"}})")));
}

// plan_trajectory's "x-distinct": ["start", "end"]: a sweep from a landmark to itself is refused in either key order.
TEST(ToolGrammar, XDistinctPropertiesCannotTakeTheSameValue) {
  const ToolCallGrammar g(handbook_tools());
  auto plan = [](const std::string& a, const std::string& b) {
    return wrap(R"({"name": "plan_trajectory", "arguments": {"end": ")" + a + R"(", "organ": "aorta", )"
                R"("probe_orientation": "transverse", "side": "midline", "start": ")" + b + R"("}})");
  };
  EXPECT_TRUE(g.accepts(plan("umbilicus", "xiphoid_process")));
  EXPECT_FALSE(g.accepts(plan("umbilicus", "umbilicus")));
  EXPECT_FALSE(g.accepts(plan("xiphoid_process", "xiphoid_process")));
  // Written start first: end may not repeat it either, and a prefix of the taken value stays alive only if
  // another value continues it.
  const std::string start_first = R"(<think>x</think><tool>{"name": "plan_trajectory", "arguments": {"start": "l5_spinous", "end": ")";
  EXPECT_FALSE(g.accepts(start_first + R"(l5_spinous", "organ": "aorta", "probe_orientation": "transverse", "side": "midline"}}</tool>)"));
  EXPECT_TRUE(g.accepts(start_first + R"(l3_spinous", "organ": "aorta", "probe_orientation": "transverse", "side": "midline"}}</tool>)"));
  ToolCallGrammar::State st = g.initial();
  ASSERT_TRUE(g.feed(st, start_first + "l"));  // l1_spinous, l3_spinous still possible
  ToolCallGrammar::State dead = st;
  EXPECT_FALSE(g.feed(dead, std::string("5_spinous\"")));
}

// A context that names fewer landmarks than start and end need leaves both enums whole (the call stays finishable).
TEST(ContextEnums, DistinctPropertiesKeepTheCatalogWhenTheContextNamesTooFew) {
  const nlohmann::json t = restrict_enums_to_context(handbook_tools(), "sweep down to the umbilicus", {"start", "end"});
  for (const auto& e : t)
    if (e["function"]["name"] == "plan_trajectory") {
      EXPECT_EQ(e["function"]["parameters"]["properties"]["start"]["enum"].size(), 27u);
      EXPECT_EQ(e["function"]["parameters"]["properties"]["end"]["enum"].size(), 27u);
    }
}

// Numeric arguments become enums of the numbers the context states; "2" and "20" both stay possible.
TEST(ContextEnums, NumericArgumentsTakeOnlyTheNumbersTheContextStates) {
  const std::string ctx = "Press a further 2 N each time up to 20 N, at 0.6 mean confidence; T12 and rib8 are no numbers; 12th rib.";
  EXPECT_EQ(nlohmann::json(context_numbers(ctx)), nlohmann::json::parse("[2, 20, 0.6, 12]"));
  const nlohmann::json t = restrict_enums_to_context(handbook_tools(), ctx, {"force_step_n", "max_force_n", "min_confidence"});
  const ToolCallGrammar g(t);
  auto contact = [](const std::string& step, const std::string& max, const std::string& conf) {
    return wrap(R"({"name": "adjust_contact", "arguments": {"force_step_n": )" + step + R"(, "max_force_n": )" + max +
                R"(, "min_confidence": )" + conf + "}}");
  };
  EXPECT_TRUE(g.accepts(contact("2", "20", "0.6")));
  EXPECT_FALSE(g.accepts(contact("2", "12", "0.6")));  // the forces are the numbers written with N; 12 is a rib
  EXPECT_FALSE(g.accepts(contact("20", "2", "0.6")));  // force_step_n stops at 10
  EXPECT_FALSE(g.accepts(contact("2.5", "20", "0.6")));
  EXPECT_FALSE(g.accepts(contact("2", "21", "0.6")));
  EXPECT_FALSE(g.accepts(contact("2", "20", "0.60")));  // the stated form only
  EXPECT_FALSE(g.accepts(contact("2", "20", "12")));    // above min_confidence's maximum of 1
  EXPECT_TRUE(context_states_value(ctx, 0.6));
  EXPECT_FALSE(context_states_value(ctx, 8));
  // The unrestricted catalog accepts any value in range.
  EXPECT_TRUE(ToolCallGrammar(handbook_tools()).accepts(contact("2.5", "21", "0.65")));
}

// The catalog's x-unit: a speed takes the numbers written with mm/s, a force those with N, a distance those
// with mm ("10 mm/s" is no distance), a duration those with s.
TEST(ContextEnums, NumbersWithAUnitTakeOnlyTheValuesTheContextWritesWithIt) {
  const std::string ctx = "Move at 40 mm/s. Scan at 12 mm/s with 8 N. Raise by 1.5 N up to 14 N. If it lies more than "
                          "10 mm off, shift by at most 30 mm. Hold the breath for 15 s. Confidence 0.55.";
  EXPECT_EQ(nlohmann::json(context_numbers(ctx, "mm/s")), nlohmann::json::parse("[40, 12]"));
  EXPECT_EQ(nlohmann::json(context_numbers(ctx, "N")), nlohmann::json::parse("[8, 1.5, 14]"));
  EXPECT_EQ(nlohmann::json(context_numbers(ctx, "mm")), nlohmann::json::parse("[10, 30]"));
  EXPECT_EQ(nlohmann::json(context_numbers(ctx, "s")), nlohmann::json::parse("[15]"));
  const ToolCallGrammar g(restrict_enums_to_context(handbook_tools(), ctx, default_context_keys()));
  auto sweep = [](const std::string& force, const std::string& speed) {
    return wrap(R"({"name": "execute_robot", "arguments": {"force_n": )" + force + R"(, "purpose": "scan", "speed_mm_s": )" +
                speed + R"(, "target": "trajectory"}})");
  };
  EXPECT_TRUE(g.accepts(sweep("8", "12")));
  EXPECT_TRUE(g.accepts(sweep("14", "40")));   // another stated force and speed: the unit narrows, it does not choose
  EXPECT_FALSE(g.accepts(sweep("12", "12")));  // 12 is a speed here, not a force
  EXPECT_FALSE(g.accepts(sweep("8", "30")));   // 30 is a distance
  auto refine = [](const std::string& shift, const std::string& tol) {
    return wrap(R"({"name": "refine_trajectory", "arguments": {"max_shift_mm": )" + shift + R"(, "organ": "aorta", "tolerance_mm": )" +
                tol + "}}");
  };
  EXPECT_TRUE(g.accepts(refine("30", "10")));
  EXPECT_FALSE(g.accepts(refine("40", "10")));  // 40 mm/s is a speed
  // text: the unit must follow the number and end the word
  EXPECT_TRUE(russ::text::states_number_with_unit(ctx, 12, "mm/s"));
  EXPECT_FALSE(russ::text::states_number_with_unit(ctx, 12, "mm"));
  EXPECT_FALSE(russ::text::states_number_with_unit(ctx, 5, "N"));  // 1.5 N states 1.5, not 5
  EXPECT_TRUE(russ::text::states_number_with_unit("at 8N", 8, "N"));
  EXPECT_FALSE(russ::text::states_number_with_unit("at 8 Nm", 8, "N"));
}

// x-stated-in (restrict_enums_to_context with group_by_line): a call's grounded values come from one line.
TEST(ContextEnums, GroupedByLineACallTakesAllItsGroundedValuesFromOneLine) {
  const std::string ctx = "1. Move to rgbd_overview at 40 mm/s.\n2. Scan at 12 mm/s with 8 N.\n"
                          "3. Raise by 1.5 N up to 14 N; good contact is 0.55.\n4. Shift by at most 12 mm.";
  ToolGrammarOptions o;
  o.sorted_keys = true;
  const ToolCallGrammar grouped(restrict_enums_to_context(handbook_tools(), ctx, default_context_keys(), true), o);
  const ToolCallGrammar loose(restrict_enums_to_context(handbook_tools(), ctx, default_context_keys(), false), o);
  auto sweep = [](const std::string& force, const std::string& speed) {
    return wrap(R"({"name": "execute_robot", "arguments": {"force_n": )" + force + R"(, "purpose": "scan", "speed_mm_s": )" +
                speed + R"(, "target": "trajectory"}})");
  };
  EXPECT_TRUE(grouped.accepts(sweep("8", "12")));
  EXPECT_FALSE(grouped.accepts(sweep("14", "12")));  // 14 N is the contact step's limit, 12 mm/s the sweep's speed
  EXPECT_FALSE(grouped.accepts(sweep("8", "40")));
  EXPECT_TRUE(loose.accepts(sweep("14", "12")));
  EXPECT_TRUE(loose.accepts(sweep("8", "40")));
  const std::string capture = wrap(R"({"name": "execute_robot", "arguments": {"pose": "rgbd_overview", "purpose": "rgbd_capture", "speed_mm_s": 40, "target": "pose"}})");
  EXPECT_TRUE(grouped.accepts(capture));
  EXPECT_FALSE(grouped.accepts(wrap(R"({"name": "execute_robot", "arguments": {"pose": "rgbd_overview", "purpose": "rgbd_capture", "speed_mm_s": 12, "target": "pose"}})")));
  // an optional grouped key whose values lie in no live line cannot be started: after the sweep's force, no pose
  auto fed = [&](const std::string& prefix) {
    ToolCallGrammar::State st = grouped.initial();
    return grouped.feed(st, prefix);
  };
  EXPECT_TRUE(fed(R"(<think>x</think><tool>{"name": "execute_robot", "arguments": {"force_n": 8, "p)"));
  EXPECT_FALSE(fed(R"(<think>x</think><tool>{"name": "execute_robot", "arguments": {"force_n": 8, "pose)"));
  EXPECT_TRUE(fed(R"(<think>x</think><tool>{"name": "execute_robot", "arguments": {"force_n": 8, "purpose)"));
  auto contact = [](const std::string& step, const std::string& max, const std::string& conf) {
    return wrap(R"({"name": "adjust_contact", "arguments": {"force_step_n": )" + step + R"(, "max_force_n": )" + max +
                R"(, "min_confidence": )" + conf + "}}");
  };
  EXPECT_TRUE(grouped.accepts(contact("1.5", "14", "0.55")));
  EXPECT_FALSE(grouped.accepts(contact("1.5", "8", "0.55")));
  EXPECT_FALSE(grouped.accepts(contact("1.5", "1.5", "0.55")));  // each stated number fills one argument
  EXPECT_TRUE(loose.accepts(contact("1.5", "1.5", "0.55")));
  EXPECT_TRUE(fed(R"(<think>x</think><tool>{"name": "adjust_contact", "arguments": {"force_step_n": 1.5, "max_force_n": 1)"));
  EXPECT_FALSE(fed(R"(<think>x</think><tool>{"name": "adjust_contact", "arguments": {"force_step_n": 1.5, "max_force_n": 1.)"));
  // 12 is stated with mm/s in line 2 and with mm in line 4: a refinement's shift is line 4's — and a refinement
  // needs two distances, which line 4 does not state, so the grouping falls back to independent values there
  EXPECT_TRUE(grouped.accepts(wrap(R"({"name": "refine_trajectory", "arguments": {"max_shift_mm": 12, "organ": "liver", "tolerance_mm": 12}})")));
}

// sorted_keys: arguments only in the renderer's (sorted) order, and no required key may be skipped.
TEST(ToolGrammar, SortedKeysAllowOnlyTheRenderersOrder) {
  ToolGrammarOptions o;
  o.sorted_keys = true;
  const ToolCallGrammar sorted(handbook_tools(), o), any(handbook_tools());
  const std::string in_order = wrap(R"({"name": "plan_trajectory", "arguments": {"end": "umbilicus", "organ": "aorta", )"
                                    R"("probe_orientation": "transverse", "side": "midline", "start": "xiphoid_process"}})");
  const std::string shuffled = wrap(R"({"name": "plan_trajectory", "arguments": {"start": "xiphoid_process", "end": "umbilicus", )"
                                    R"("organ": "aorta", "probe_orientation": "transverse", "side": "midline"}})");
  EXPECT_TRUE(sorted.accepts(in_order));
  EXPECT_FALSE(sorted.accepts(shuffled));
  EXPECT_TRUE(any.accepts(shuffled));
  // Optional keys may be left out (execute_robot: force_n, pose), required ones not.
  EXPECT_TRUE(sorted.accepts(wrap(R"({"name": "execute_robot", "arguments": {"purpose": "scan", "speed_mm_s": 20, "target": "trajectory"}})")));
  ToolCallGrammar::State st = sorted.initial();
  ASSERT_TRUE(sorted.feed(st, std::string(R"(<think>x</think><tool>{"name": "plan_trajectory", "arguments": {"end": "umbilicus", )")));
  ToolCallGrammar::State skip = st;
  EXPECT_FALSE(sorted.feed(skip, std::string(R"("side")")));  // would skip the required organ and probe_orientation
  EXPECT_TRUE(sorted.feed(st, std::string(R"("organ")")));
}

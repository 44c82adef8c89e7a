// Tests of the dense argument reward, one per branch and edge case of the paper's eq. 1-4.
#include <gtest/gtest.h>

#include "reward/dense_reward.h"

using namespace russ;
using nlohmann::json;

namespace {

const ToolCatalog& handbook_catalog() {
  static const ToolCatalog c = ToolCatalog::load(std::string(RUSS_DEFAULT_HANDBOOK) + "/tools.json");
  return c;
}
const ToolCatalog& nested_catalog() {
  static const ToolCatalog c = ToolCatalog::load(std::string(RUSS_TEST_DATA) + "/reward/nested_catalog.json");
  return c;
}
ToolCall call(const std::string& name, json args) { return ToolCall{name, std::move(args)}; }

// The sweep reference: scored keys target(1), purpose(1), speed_mm_s(1, ±2), force_n(1.5, ±1) -> total 4.5
const ToolCall kSweep = call("execute_robot", {{"target", "trajectory"}, {"purpose", "scan"}, {"speed_mm_s", 10}, {"force_n", 8}});

}  // namespace

TEST(DenseReward, PerfectCallScoresOne) {
  DenseArgumentReward r(handbook_catalog());
  const auto b = r.score_call(kSweep, kSweep);
  EXPECT_TRUE(b.tool_match);
  EXPECT_DOUBLE_EQ(*b.s_pres, 1.0);
  EXPECT_DOUBLE_EQ(*b.s_corr, 1.0);
  EXPECT_DOUBLE_EQ(*b.s_extra, 0.0);
  EXPECT_DOUBLE_EQ(b.reward, 1.0);
}

TEST(DenseReward, WrongToolNameScoresMinusHalfWithoutArgumentTerms) {
  DenseArgumentReward r(handbook_catalog());
  const auto b = r.score_call(kSweep, call("adjust_contact", {{"min_confidence", 0.5}, {"force_step_n", 1}, {"max_force_n", 10}}));
  EXPECT_FALSE(b.tool_match);
  EXPECT_DOUBLE_EQ(b.reward, -0.5);
  EXPECT_FALSE(b.s_pres.has_value());
  EXPECT_TRUE(b.to_json()["s_pres"].is_null());
}

TEST(DenseReward, UnparseableTextScoresMinusHalfAndIsInvalid) {
  DenseArgumentReward r(handbook_catalog());
  for (const char* text : {"", "I would scan now.", "<think>x</think><tool>{not json}</tool>", "<tool>[1,2]</tool>",
                           "<think>x</think><tool>{\"arguments\": {}}</tool>", "<tool>{\"name\": \"finish\""}) {
    const auto b = r.score_text(kSweep, text);
    EXPECT_DOUBLE_EQ(b.reward, -0.5) << text;
    EXPECT_FALSE(b.valid) << text;
    EXPECT_FALSE(b.tool_match) << text;
    EXPECT_FALSE(b.error.empty()) << text;
  }
}

TEST(DenseReward, MissingKeysLowerPresenceAndCorrectnessByWeight) {
  DenseArgumentReward r(handbook_catalog());
  // force_n (weight 1.5 of 4.5) missing
  const auto b = r.score_call(kSweep, call("execute_robot", {{"target", "trajectory"}, {"purpose", "scan"}, {"speed_mm_s", 10}}));
  EXPECT_NEAR(*b.s_pres, 3.0 / 4.5, 1e-12);
  EXPECT_NEAR(*b.s_corr, 3.0 / 4.5, 1e-12);
  EXPECT_DOUBLE_EQ(*b.s_extra, 0.0);
  EXPECT_NEAR(b.reward, 0.1 + 0.9 * (3.0 / 4.5), 1e-12);
}

TEST(DenseReward, WrongValueCountsAsPresentButNotCorrect) {
  DenseArgumentReward r(handbook_catalog());
  const auto b = r.score_call(kSweep, call("execute_robot", {{"target", "trajectory"}, {"purpose", "scan"}, {"speed_mm_s", 10}, {"force_n", 12}}));
  EXPECT_DOUBLE_EQ(*b.s_pres, 1.0);
  EXPECT_NEAR(*b.s_corr, 3.0 / 4.5, 1e-12);
  EXPECT_FALSE(b.key_correct.at("force_n"));
  EXPECT_NEAR(b.reward, 0.1 + 0.9 * (0.5 + 0.5 * 3.0 / 4.5), 1e-12);
}

TEST(DenseReward, ExtraKeysArePenalisedByTheirShareOfPredictedKeys) {
  DenseArgumentReward r(handbook_catalog());
  json args = kSweep.arguments;
  args["pose"] = "home";  // not in the reference
  const auto b = r.score_call(kSweep, call("execute_robot", args));
  EXPECT_DOUBLE_EQ(*b.s_extra, 1.0 / 5.0);
  EXPECT_NEAR(*b.s_args, 1.0 - 0.1 * 0.2, 1e-12);
  EXPECT_NEAR(b.reward, 0.1 + 0.9 * 0.98, 1e-12);
}

TEST(DenseReward, OnlyExtraKeysClipArgumentScoreToZero) {
  DenseArgumentReward r(handbook_catalog());
  const auto b = r.score_call(kSweep, call("execute_robot", {{"pose", "home"}}));
  EXPECT_DOUBLE_EQ(*b.s_pres, 0.0);
  EXPECT_DOUBLE_EQ(*b.s_corr, 0.0);
  EXPECT_DOUBLE_EQ(*b.s_extra, 1.0);
  EXPECT_DOUBLE_EQ(*b.s_args, 0.0);  // clip01(-0.1)
  EXPECT_DOUBLE_EQ(b.reward, 0.1);
}

TEST(DenseReward, EmptyPredictedArgumentsUseMaxOneInTheExtraDenominator) {
  DenseArgumentReward r(handbook_catalog());
  const auto b = r.score_call(kSweep, call("execute_robot", json::object()));
  EXPECT_DOUBLE_EQ(*b.s_extra, 0.0);
  EXPECT_DOUBLE_EQ(b.reward, 0.1);
}

TEST(DenseReward, EmptyScoredSetCountsPresenceAndCorrectnessAsFull) {
  DenseArgumentReward r(handbook_catalog());
  // finish scores only "status"; a reference without it has K = {} (summary is in A but not scored)
  const ToolCall ref = call("finish", {{"summary", "done"}});
  const auto b = r.score_call(ref, call("finish", {{"summary", "something else"}}));
  EXPECT_DOUBLE_EQ(*b.s_pres, 1.0);
  EXPECT_DOUBLE_EQ(*b.s_corr, 1.0);
  EXPECT_DOUBLE_EQ(b.reward, 1.0);
  // ... and extra keys still cost
  const auto c = r.score_call(ref, call("finish", {{"summary", "x"}, {"status", "success"}}));
  EXPECT_DOUBLE_EQ(*c.s_extra, 0.5);
  EXPECT_NEAR(c.reward, 0.1 + 0.9 * 0.95, 1e-12);
}

TEST(DenseReward, NumericToleranceBoundaryIsInclusive) {
  DenseArgumentReward r(handbook_catalog());
  auto with_speed = [&](json v) {
    json a = kSweep.arguments;
    a["speed_mm_s"] = v;
    return r.score_call(kSweep, call("execute_robot", a)).key_correct.at("speed_mm_s");
  };
  EXPECT_TRUE(with_speed(12));       // |12 - 10| = 2 = tolerance
  EXPECT_TRUE(with_speed(8.0));
  EXPECT_FALSE(with_speed(12.001));  // just outside
  EXPECT_FALSE(with_speed(7.9));
  // float rounding at the boundary does not flip the verdict: 0.55 + 0.02 = 0.5700000000000001
  const ToolCall adj = call("adjust_contact", {{"min_confidence", 0.55}, {"force_step_n", 2}, {"max_force_n", 14}});
  const auto b = r.score_call(adj, call("adjust_contact", {{"min_confidence", 0.57}, {"force_step_n", 2}, {"max_force_n", 14}}));
  EXPECT_TRUE(b.key_correct.at("min_confidence"));
}

TEST(DenseReward, StringTenIsNotTheNumberTen) {
  DenseArgumentReward r(handbook_catalog());
  json a = kSweep.arguments;
  a["speed_mm_s"] = "10";
  const auto b = r.score_call(kSweep, call("execute_robot", a));
  EXPECT_DOUBLE_EQ(*b.s_pres, 1.0);  // present ...
  EXPECT_FALSE(b.key_correct.at("speed_mm_s"));  // ... but not ≈
  // and the parser flags it as a schema violation, so the response is invalid
  const auto t = r.score_text(kSweep, render_response("x", call("execute_robot", a)));
  EXPECT_FALSE(t.valid);
  EXPECT_NE(t.error.find("speed_mm_s"), std::string::npos);
  EXPECT_NEAR(t.reward, b.reward, 1e-12);
}

TEST(DenseReward, IntegerAndFloatOfTheSameValueMatchExactly) {
  DenseArgumentReward r(handbook_catalog());
  const ToolCall ref = call("refine_trajectory", {{"organ", "kidney"}, {"tolerance_mm", 10}, {"max_shift_mm", 30}});
  const auto b = r.score_call(ref, call("refine_trajectory", {{"organ", "kidney"}, {"tolerance_mm", 10.0}, {"max_shift_mm", 30.0}}));
  EXPECT_DOUBLE_EQ(b.reward, 1.0);
}

TEST(DenseReward, NestedValuesCompareDeeplyAndKeyOrderIsIrrelevant) {
  DenseArgumentReward r(nested_catalog());
  const ToolCall ref = call("move", json::parse(R"({"pose": {"x": 1, "y": 2}, "waypoints": [1, 2, 3]})"));
  const auto same = r.score_call(ref, call("move", json::parse(R"({"waypoints": [1, 2, 3], "pose": {"y": 2.0, "x": 1}})")));
  EXPECT_DOUBLE_EQ(same.reward, 1.0);
  const auto inner = r.score_call(ref, call("move", json::parse(R"({"pose": {"x": 1, "y": 3}, "waypoints": [1, 2, 3]})")));
  EXPECT_FALSE(inner.key_correct.at("pose"));
  const auto order = r.score_call(ref, call("move", json::parse(R"({"pose": {"x": 1, "y": 2}, "waypoints": [3, 2, 1]})")));
  EXPECT_FALSE(order.key_correct.at("waypoints")) << "array order matters";
  const auto extra_inner = r.score_call(ref, call("move", json::parse(R"({"pose": {"x": 1, "y": 2, "z": 0}, "waypoints": [1, 2, 3]})")));
  EXPECT_FALSE(extra_inner.key_correct.at("pose"));
}

TEST(DenseReward, TextMatchIgnoresCaseAndWhitespace) {
  DenseArgumentReward r(nested_catalog());
  const ToolCall ref = call("move", json::parse(R"({"pose": {"x": 1, "y": 2}, "label": "Left  Kidney"})"));
  EXPECT_TRUE(r.score_call(ref, call("move", json::parse(R"({"pose": {"x": 1, "y": 2}, "label": " left kidney"})"))).key_correct.at("label"));
  EXPECT_FALSE(r.score_call(ref, call("move", json::parse(R"({"pose": {"x": 1, "y": 2}, "label": "right kidney"})"))).key_correct.at("label"));
}

TEST(DenseReward, UnscoredReferenceKeysAreNotExtraWhenPredicted) {
  DenseArgumentReward r(nested_catalog());
  const ToolCall ref = call("move", json::parse(R"({"pose": {"x": 1, "y": 2}, "note": "a"})"));
  const auto b = r.score_call(ref, call("move", json::parse(R"({"pose": {"x": 1, "y": 2}, "note": "b"})")));
  EXPECT_DOUBLE_EQ(*b.s_extra, 0.0);  // note ∈ A
  EXPECT_DOUBLE_EQ(b.reward, 1.0);    // and it is not scored
}

TEST(DenseReward, FormattingProblemsKeepTheScoreButMarkInvalid) {
  DenseArgumentReward r(handbook_catalog());
  const auto b = r.score_text(kSweep, render_response("go", kSweep) + " trailing words");
  EXPECT_DOUBLE_EQ(b.reward, 1.0);
  EXPECT_FALSE(b.valid);
  EXPECT_NE(b.error.find("after </tool>"), std::string::npos);
}

TEST(DenseReward, ReferenceWithUnknownToolIsAnError) {
  DenseArgumentReward r(handbook_catalog());
  EXPECT_THROW(r.score_call(call("teleport", json::object()), call("teleport", json::object())), Error);
}

TEST(DenseReward, ScoreIsAlwaysWithinRange) {
  DenseArgumentReward r(nested_catalog());
  const ToolCall ref = call("move", json::parse(R"({"pose": {"x": 1, "y": 2}, "speed": 5})"));
  const std::vector<json> preds = {json::object(), json::parse(R"({"a":1,"b":2,"c":3})"), json::parse(R"({"speed": 5})"),
                                   json::parse(R"({"pose": {"x": 1, "y": 2}, "speed": 5, "q": 1})")};
  for (const auto& p : preds) {
    const auto b = r.score_call(ref, call("move", p));
    EXPECT_GE(b.reward, 0.1);
    EXPECT_LE(b.reward, 1.0);
    EXPECT_GE(*b.s_args, 0.0);
    EXPECT_LE(*b.s_args, 1.0);
  }
}

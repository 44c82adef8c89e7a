// Tests that the handbook validates and that each broken fixture is rejected with a located message.
#include <gtest/gtest.h>

#include "guidelines/handbook.h"

using namespace russ;

namespace {
const std::string kHandbook = RUSS_DEFAULT_HANDBOOK;
const std::string kData = std::string(RUSS_TEST_DATA) + "/guidelines";

ValidationReport check(const std::string& file) { return validate_guideline_files({file}, kHandbook); }

bool has(const ValidationReport& r, const std::string& needle, int line = 0) {
  for (const auto& d : r.errors)
    if (d.str().find(needle) != std::string::npos && (line == 0 || d.where.line == line)) return true;
  return false;
}
std::string dump(const ValidationReport& r) {
  std::string s;
  for (const auto& d : r.errors) s += d.str() + "\n";
  return s;
}
}  // namespace

TEST(Validator, TheHandbookValidates) {
  const ValidationReport r = validate_handbook(kHandbook);
  EXPECT_TRUE(r.ok()) << dump(r);
  const Handbook hb = Handbook::load(kHandbook);
  EXPECT_FALSE(hb.split("train").empty());
  for (const auto& g : hb.guidelines) {
    EXPECT_GE(g.queries.size(), 3u) << g.id;
    EXPECT_TRUE(hb.catalog.get(g.steps.back().call.name).terminal) << g.id;
  }
}

TEST(Validator, MinimalFixtureIsValid) {
  const auto r = check(kData + "/valid_minimal.yaml");
  EXPECT_TRUE(r.ok()) << dump(r);
}

struct BrokenCase {
  const char* file;
  const char* needle;
  int line;  // 0: any line, but a line must be known
};

class BrokenFixture : public ::testing::TestWithParam<BrokenCase> {};

TEST_P(BrokenFixture, IsRejectedWithFileLineAndReason) {
  const BrokenCase c = GetParam();
  const std::string path = kData + "/broken/" + c.file;
  const auto r = check(path);
  ASSERT_FALSE(r.ok()) << c.file << " was accepted";
  EXPECT_TRUE(has(r, c.needle, c.line)) << "expected '" << c.needle << "' at line " << c.line << ", got:\n" << dump(r);
  for (const auto& d : r.errors) {
    EXPECT_EQ(d.where.file, path) << d.str();
    EXPECT_GT(d.where.line, 0) << "no line for: " << d.str();
  }
}

INSTANTIATE_TEST_SUITE_P(
    Handbook, BrokenFixture,
    ::testing::Values(
        BrokenCase{"unknown_tool.yaml", "unknown tool 'plan_trajectroy' (did you mean 'plan_trajectory'?)", 21},
        BrokenCase{"bad_argument.yaml", "argument 'speed_mm_s' is 150, above the maximum 100", 27},
        BrokenCase{"unstated_value.yaml", "never states force_n = 6", 27},
        BrokenCase{"number_inside_word.yaml", "never states force_n = 5", 27},
        BrokenCase{"shared_number.yaml", "arguments force_step_n and max_force_n both take 10", 32},
        BrokenCase{"value_without_unit.yaml", "states force_n = 6 without its unit; write \"6 N\"", 27},
        BrokenCase{"bad_condition_value.yaml", "'bad' is not a value of 'contact'", 35},
        BrokenCase{"unknown_variable.yaml", "unknown observation 'contakt' (did you mean 'contact'?)", 35},
        BrokenCase{"bad_goto.yaml", "goto target 'swep' is not a step id", 33},
        BrokenCase{"unknown_key.yaml", "unknown key 'tetx' (did you mean 'text'?)", 24},
        BrokenCase{"missing_argument.yaml", "argument 'probe_orientation' is required", 22},
        BrokenCase{"few_queries.yaml", "'queries' needs at least 3 entries", 8},
        BrokenCase{"conditional_last_step.yaml", "last step must apply unconditionally", 40},
        BrokenCase{"syntax_error.yaml", "invalid YAML", 0},
        BrokenCase{"id_mismatch.yaml", "differs from the file name 'id_mismatch'", 2},
        BrokenCase{"leaking_heldout.yaml", "repeats training content", 23},
        BrokenCase{"invalid_utf8.yaml", "invalid UTF-8", 4}),
    [](const ::testing::TestParamInfo<BrokenCase>& i) {
      std::string n = i.param.file;
      return n.substr(0, n.find('.'));
    });

TEST(Validator, NoFilesToValidateIsAnError) {
  const ValidationReport r = validate_guideline_files({}, kHandbook);
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(has(r, "no guideline files")) << dump(r);
}

TEST(Validator, HandbookLoadRefusesABrokenHandbookWithTheProblems) {
  try {
    Handbook::load(kData + "/broken");  // not a handbook: no tools.json
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("tools.json"), std::string::npos) << e.what();
  }
}

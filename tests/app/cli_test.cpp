// Tests of the russ binary as a user runs it: exit codes, JSON outputs, and located error messages.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "common/files.h"

using nlohmann::json;

namespace {

struct CliRun {
  int code;
  std::string out;  // stdout and stderr
};

CliRun run(const std::string& args) {
  const std::string cmd = std::string(RUSS_BINARY) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

std::string tmp(const std::string& name, const std::string& content) {
  const auto path = std::filesystem::temp_directory_path() / ("russ_cli_" + name);
  russ::write_file_atomic(path.string(), content);
  return path.string();
}

}  // namespace

TEST(Cli, EverySubcommandHasHelp) {
  for (const char* sub : {"guidelines list", "guidelines show", "guidelines validate", "guidelines search", "guidelines retrieval-eval",
                          "tools", "reward score", "demo"}) {
    const CliRun r = run(std::string(sub) + " --help");
    EXPECT_EQ(r.code, 0) << sub;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << sub;
  }
}

TEST(Cli, ValidateExitsZeroOnTheHandbookAndOneOnABrokenFile) {
  EXPECT_EQ(run("guidelines validate").code, 0);
  const CliRun bad = run(std::string("guidelines validate ") + RUSS_TEST_DATA + "/guidelines/broken/unknown_tool.yaml");
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find("unknown_tool.yaml:21"), std::string::npos) << bad.out;
}

TEST(Cli, ListJsonHasTwentyGuidelinesWithTheDocumentedFields) {
  const CliRun r = run("guidelines list --json");
  ASSERT_EQ(r.code, 0) << r.out;
  const json j = json::parse(r.out);
  ASSERT_EQ(j.size(), 20u);
  size_t heldout = 0;
  for (const auto& g : j) {
    for (const char* k : {"id", "split", "title", "organ", "steps"}) EXPECT_TRUE(g.contains(k)) << k;
    heldout += g["split"] == "heldout";
  }
  EXPECT_EQ(heldout, 10u);
}

TEST(Cli, SearchJsonRanksTheLeftKidneyFirst) {
  const CliRun r = run("guidelines search \"scan the left kidney\" --json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(json::parse(r.out)["hits"][0]["id"], "kidney_left_flank");
}

TEST(Cli, RewardScorePrintsOneJsonObjectWithTheDocumentedKeys) {
  const std::string ref = tmp("ref.json", R"({"name": "execute_robot", "arguments": {"target": "trajectory", "purpose": "scan", "speed_mm_s": 10, "force_n": 8}})");
  const std::string pred = tmp("pred.txt",
                               "<think>ok</think><tool>{\"name\": \"execute_robot\", \"arguments\": {\"target\": \"trajectory\", "
                               "\"purpose\": \"scan\", \"speed_mm_s\": 11, \"force_n\": 10}}</tool>");
  const CliRun r = run("reward score --ref " + ref + " --pred " + pred);
  ASSERT_EQ(r.code, 0) << r.out;
  const json j = json::parse(r.out);
  for (const char* k : {"reward", "tool_match", "s_pres", "s_corr", "s_extra", "valid", "error"}) EXPECT_TRUE(j.contains(k)) << k;
  // force_n (weight 1.5 of 4.5) off by 2 > tolerance 1: s_corr = 3/4.5
  EXPECT_NEAR(j["reward"].get<double>(), 0.1 + 0.9 * (0.5 + 0.5 * 3.0 / 4.5), 1e-9);
  EXPECT_EQ(j["valid"], true);
}

TEST(Cli, RewardScoreOnGarbageIsMinusHalfAndInvalid) {
  const std::string ref = tmp("ref2.json", R"({"name": "finish", "arguments": {"status": "success"}})");
  const CliRun r = run("reward score --ref " + ref + " --pred " + tmp("garbage.txt", "I am done here."));
  ASSERT_EQ(r.code, 0) << r.out;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["reward"], -0.5);
  EXPECT_EQ(j["valid"], false);
  EXPECT_TRUE(j["s_pres"].is_null());
}

TEST(Cli, BadInputsGiveLocatedErrorsAndExitOne) {
  const CliRun bad_ref = run("reward score --ref " + tmp("badref.json", "{\"name\": \"finish\",\n \"args\": {}}") + " --pred " + tmp("p.txt", "x"));
  EXPECT_EQ(bad_ref.code, 1);
  EXPECT_NE(bad_ref.out.find("unknown key 'args'"), std::string::npos) << bad_ref.out;
  const CliRun bad_cfg = run("demo --config " + tmp("cfg.json", "{\n\"query\": \"scan\",\n\"topk\": 1}"));
  EXPECT_EQ(bad_cfg.code, 1);
  EXPECT_NE(bad_cfg.out.find("cfg.json:3"), std::string::npos) << bad_cfg.out;
  EXPECT_NE(bad_cfg.out.find("did you mean 'top_k'"), std::string::npos) << bad_cfg.out;
  const CliRun missing = run("reward score --ref /nonexistent.json --pred /nonexistent.txt");
  EXPECT_EQ(missing.code, 1);
  EXPECT_NE(missing.out.find("/nonexistent.json"), std::string::npos);
}

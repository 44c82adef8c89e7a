// Tests of the russ binary as a user runs it: exit codes, JSON outputs, and located error messages.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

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

// ---- hostile inputs (issue 22): no crash, no hang, a located error or a JSON answer ----

namespace {
std::string deep_object(size_t depth) {
  std::string s;
  for (size_t i = 0; i < depth; ++i) s += "{\"a\":";
  s += "1";
  for (size_t i = 0; i < depth; ++i) s += "}";
  return s;
}
}  // namespace

TEST(CliHostile, RewardScoreOnADeeplyNestedPredictionAnswersInvalidJson) {
  const std::string ref = tmp("h_ref.json", R"({"name": "finish", "arguments": {"status": "success"}})");
  const std::string pred = tmp("h_deep.txt", "<think>x</think><tool>{\"name\": \"finish\", \"arguments\": " + deep_object(60000) + "}</tool>");
  const CliRun r = run("reward score --ref " + ref + " --pred " + pred);
  ASSERT_EQ(r.code, 0) << r.out.substr(0, 300);
  const json j = json::parse(r.out);
  EXPECT_EQ(j["valid"], false);
  EXPECT_NE(j["error"].get<std::string>().find("nesting deeper than"), std::string::npos) << j.dump();
}

TEST(CliHostile, RewardScoreOnIllFormedUtf8AndHugeNumbersStillPrintsJson) {
  const std::string ref = tmp("h_ref2.json", R"({"name": "finish", "arguments": {"status": "success"}})");
  for (const std::string& body : {std::string("{\"name\": \"finish\", \"arguments\": {\"summary\": \"\xff\"}}"),
                                  std::string("{\"name\": \"finish\", \"arguments\": {\"n\": 1e309}}"),
                                  "{\"name\": \"finish\", \"arguments\": {\"n\": " + std::string(10000, '9') + "}}"}) {
    const CliRun r = run("reward score --ref " + ref + " --pred " + tmp("h_pred.txt", "<think>\xfe</think><tool>" + body + "</tool>"));
    ASSERT_EQ(r.code, 0) << r.out.substr(0, 300);
    EXPECT_EQ(json::parse(r.out)["valid"], false);
  }
}

TEST(CliHostile, DeeplyNestedReferenceAndConfigAreLocatedErrors) {
  const CliRun ref = run("reward score --ref " + tmp("h_deepref.json", "{\"name\": \"finish\",\n\"arguments\": " + deep_object(60000) + "}") +
                         " --pred " + tmp("h_p.txt", "x"));
  EXPECT_EQ(ref.code, 1) << ref.out.substr(0, 300);
  EXPECT_NE(ref.out.find("h_deepref.json:2"), std::string::npos) << ref.out.substr(0, 300);
  const CliRun cfg = run("demo --config " + tmp("h_deepcfg.json", "{\"query\": " + deep_object(60000) + "}"));
  EXPECT_EQ(cfg.code, 1);
  EXPECT_NE(cfg.out.find("nesting deeper than"), std::string::npos) << cfg.out.substr(0, 300);
}

TEST(CliHostile, OutOfRangeNumbersInAConfigNameTheFileAndLine) {
  const std::string out = (std::filesystem::temp_directory_path() / "russ_cli_h_dataset").string();
  std::filesystem::remove_all(out);
  const CliRun inf = run("dataset build --config " + tmp("h_inf.json", "{\n\"val_fraction\": 1e999\n}") + " --out " + out);
  EXPECT_EQ(inf.code, 1);
  EXPECT_NE(inf.out.find("h_inf.json:2"), std::string::npos) << inf.out;
  EXPECT_EQ(inf.out.find("internal error"), std::string::npos) << inf.out;
  const CliRun big = run("dataset build --config " + tmp("h_big.json", "{\n\"first_seed\": 9223372036854775808\n}") + " --out " + out);
  EXPECT_EQ(big.code, 1);
  EXPECT_NE(big.out.find("h_big.json:2"), std::string::npos) << big.out;
  const CliRun seeds = run("dataset build --config " + tmp("h_seeds.json", "{\n\"seeds_per_guideline\": 1e9\n}") + " --out " + out);
  EXPECT_EQ(seeds.code, 1);
  EXPECT_NE(seeds.out.find("h_seeds.json:2"), std::string::npos) << seeds.out;
  const CliRun dup = run("dataset build --config " + tmp("h_dup.json", "{\n\"workers\": 1,\n\"workers\": 2\n}") + " --out " + out);
  EXPECT_EQ(dup.code, 1);
  EXPECT_NE(dup.out.find("h_dup.json:3"), std::string::npos) << dup.out;
  EXPECT_NE(dup.out.find("duplicate key 'workers'"), std::string::npos) << dup.out;
  EXPECT_FALSE(std::filesystem::exists(out)) << "a refused config must not leave a run directory";
}

TEST(CliHostile, ValidateOnAnEmptyDirectoryFails) {
  const auto dir = std::filesystem::temp_directory_path() / "russ_cli_h_empty";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const CliRun r = run("guidelines validate " + dir.string());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("no guideline files"), std::string::npos) << r.out;
}

TEST(CliHostile, AFifoGivenAsAFileIsRefusedAtOnce) {
  const auto fifo = std::filesystem::temp_directory_path() / ("russ_cli_h_fifo_" + std::to_string(::getpid()) + ".yaml");
  std::filesystem::remove(fifo);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const CliRun v = run("guidelines validate " + fifo.string());
  EXPECT_EQ(v.code, 1);
  EXPECT_NE(v.out.find("not a regular file"), std::string::npos) << v.out;
  const CliRun d = run("demo --config " + fifo.string());
  EXPECT_EQ(d.code, 1);
  EXPECT_NE(d.out.find("not a regular file"), std::string::npos) << d.out;
  std::filesystem::remove(fifo);
}

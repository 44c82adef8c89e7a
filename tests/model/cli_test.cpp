// The russ model / tokenizer commands: logits of the parity fixture, info, and clean failures on bad input.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "common/files.h"
#include "tests/model/test_util.h"

namespace {

int run(const std::string& args, std::string* out = nullptr) {
  FILE* p = ::popen((std::string(RUSS_BINARY) + " " + args + " 2>&1").c_str(), "r");
  std::string text;
  char buf[4096];
  while (size_t n = std::fread(buf, 1, sizeof(buf), p)) text.append(buf, n);
  const int status = ::pclose(p);
  if (out) *out = text;
  return WEXITSTATUS(status);
}

}  // namespace

TEST(ModelCli, LogitsOfTheFixtureMatchTheReference) {
  const std::string dir = std::string(RUSS_TEST_DATA) + "/model/tiny_qwen3";
  std::ifstream in(dir + "/expected_logits.json");
  const auto ref = nlohmann::json::parse(in);
  std::string ids;
  for (const auto& id : ref["ids"][0]) ids += (ids.empty() ? "" : ",") + std::to_string(id.get<int>());
  const std::string out = russ::model::testing::temp_dir("cli") + "/logits.json";
  std::string log;
  ASSERT_EQ(run("model logits --model " + dir + " --ids " + ids + " --out " + out, &log), 0) << log;
  const auto got = nlohmann::json::parse(russ::read_file(out))["logits"];
  ASSERT_EQ(got.size(), ref["logits"][0].size());
  double worst = 0;
  for (size_t i = 0; i < got.size(); ++i)
    for (size_t v = 0; v < got[i].size(); ++v)
      worst = std::max(worst, std::abs(got[i][v].get<double>() - ref["logits"][0][i][v].get<double>()));
  EXPECT_LE(worst, 1e-4);
}

TEST(ModelCli, InfoAndLocatedErrors) {
  std::string out;
  EXPECT_EQ(run("model info " + std::string(RUSS_TEST_DATA) + "/model/tiny_llama", &out), 0) << out;
  EXPECT_NE(out.find("6 query / 2 key-value"), std::string::npos) << out;
  const std::string dir = russ::model::testing::temp_dir("cli_bad");
  russ::write_file_atomic(dir + "/config.json", R"({"model_type": "qwen3", "vocab_size": 10})");
  EXPECT_EQ(run("model info " + dir, &out), 1);
  EXPECT_NE(out.find("config.json"), std::string::npos) << out;
  EXPECT_EQ(run("model logits --model " + std::string(RUSS_TEST_DATA) + "/model/tiny_qwen3 --ids 1,x --out /dev/null", &out), 1);
  EXPECT_NE(out.find("--ids"), std::string::npos) << out;
}

TEST(TokenizerCli, EncodesAndDecodesByteLevelBpeFromADirectoryOrATokenizerJson) {
  const std::string dir = std::string(RUSS_TEST_DATA) + "/tokenizer/qwen3";
  std::string out;
  ASSERT_EQ(run("tokenizer encode --model " + dir + " --text 'a<|im_end|>b' --json", &out), 0) << out;
  EXPECT_EQ(nlohmann::json::parse(out), nlohmann::json::array({64, 151645, 65}));
  ASSERT_EQ(run("tokenizer encode --model " + dir + "/tokenizer.json --text 'a<|im_end|>b'", &out), 0) << out;
  EXPECT_EQ(out, "64,151645,65\n");
  const std::string text = "<think>line one</think>\n\tline two  \n";
  const std::string file = russ::model::testing::temp_dir("cli_tok") + "/in.txt";
  russ::write_file_atomic(file, text);
  ASSERT_EQ(run("tokenizer encode --model " + dir + " --file " + file + " --json", &out), 0) << out;
  std::string ids;
  for (const auto& id : nlohmann::json::parse(out)) ids += (ids.empty() ? "" : ",") + std::to_string(id.get<int>());
  ASSERT_EQ(run("tokenizer decode --model " + dir + " --ids " + ids, &out), 0) << out;
  EXPECT_EQ(out, text + "\n");
  EXPECT_NE(run("tokenizer encode --model " + dir, &out), 0);  // neither --text nor --file
  EXPECT_NE(out.find("--file"), std::string::npos) << out;
}

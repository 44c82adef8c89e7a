// Tests that typed configs reject unknown keys and wrong types with messages naming key, file and line.
#include <gtest/gtest.h>

#include "common/config.h"

using namespace russ;

namespace {
struct Inner {
  int rank = 16;
  double alpha = 32;
};
void read_config(ConfigReader& r, Inner& c) {
  r.optional("rank", c.rank);
  r.optional("alpha", c.alpha);
}
struct Cfg {
  std::string name;
  int steps = 10;
  double lr = 1e-3;
  bool flag = false;
  std::vector<int> sizes;
  std::string mode = "a";
  Inner lora;
};
void read_config(ConfigReader& r, Cfg& c) {
  r.required("name", c.name);
  r.optional("steps", c.steps);
  r.optional("lr", c.lr);
  r.optional("flag", c.flag);
  r.optional("sizes", c.sizes);
  r.one_of("mode", c.mode, {"a", "b"});
  r.section("lora", c.lora);
}
Cfg parse(const std::string& text) {
  const Document d = parse_json_document(text, "cfg.json");
  ConfigReader r(d);
  Cfg c;
  read_config(r, c);
  r.finish();
  return c;
}
std::string error_of(const std::string& text) {
  try {
    parse(text);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Config, ReadsTypedValuesAndKeepsDefaults) {
  const Cfg c = parse(R"({"name": "x", "lr": 2, "sizes": [1, 2], "lora": {"rank": 8}})");
  EXPECT_EQ(c.name, "x");
  EXPECT_EQ(c.steps, 10);
  EXPECT_DOUBLE_EQ(c.lr, 2.0);
  EXPECT_EQ(c.sizes, (std::vector<int>{1, 2}));
  EXPECT_EQ(c.lora.rank, 8);
  EXPECT_DOUBLE_EQ(c.lora.alpha, 32);
}

TEST(Config, UnknownKeyNamesKeyFileLineAndSuggestion) {
  const std::string e = error_of("{\"name\": \"x\",\n \"stpes\": 3}");
  EXPECT_NE(e.find("cfg.json:2"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'stpes'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'steps'"), std::string::npos) << e;
}

TEST(Config, UnknownKeyInNestedSectionIsRejected) {
  const std::string e = error_of("{\"name\": \"x\", \"lora\": {\n\"rnk\": 4}}");
  EXPECT_NE(e.find("unknown key 'rnk'"), std::string::npos) << e;
  EXPECT_NE(e.find("/lora/rnk"), std::string::npos) << e;
}

TEST(Config, WrongTypesAreErrorsNamingTheKey) {
  EXPECT_NE(error_of(R"({"name": "x", "steps": "10"})").find("'steps' must be an integer"), std::string::npos);
  EXPECT_NE(error_of(R"({"name": "x", "steps": 2.5})").find("'steps' must be an integer"), std::string::npos);
  EXPECT_NE(error_of(R"({"name": "x", "flag": 1})").find("'flag' must be a boolean"), std::string::npos);
  EXPECT_NE(error_of(R"({"name": 3})").find("'name' must be a string"), std::string::npos);
  EXPECT_NE(error_of(R"({"name": "x", "sizes": [1, "a"]})").find("must be an integer"), std::string::npos);
  EXPECT_NE(error_of(R"({"name": "x", "mode": "c"})").find("expected one of: a, b"), std::string::npos);
  EXPECT_NE(error_of(R"({"steps": 1})").find("missing required key 'name'"), std::string::npos);
}

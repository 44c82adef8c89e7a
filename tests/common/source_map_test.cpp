// Tests that JSON and YAML documents map JSON pointers to the right lines, and syntax errors carry line:col.
#include <gtest/gtest.h>

#include "common/source_map.h"

using namespace russ;

TEST(SourceMap, JsonPointersMapToLines) {
  const std::string text = "{\n  \"a\": 1,\n  \"b\": {\n    \"c\": [10,\n      20]\n  }\n}\n";
  const Document d = parse_json_document(text, "x.json");
  EXPECT_EQ(d.at("/a").line, 2);
  EXPECT_EQ(d.at("/b").line, 3);
  EXPECT_EQ(d.at("/b/c/0").line, 4);
  EXPECT_EQ(d.at("/b/c/1").line, 5);
  // unknown pointer falls back to the nearest known parent
  EXPECT_EQ(d.at("/b/zzz").line, 3);
}

TEST(SourceMap, JsonSyntaxErrorReportsLineAndColumn) {
  try {
    parse_json_document("{\n  \"a\": 1,\n  \"b\" 2\n}", "bad.json");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.where().file, "bad.json");
    EXPECT_EQ(e.where().line, 3);
    EXPECT_NE(std::string(e.what()).find("bad.json:3"), std::string::npos) << e.what();
  }
}

TEST(SourceMap, YamlTypesScalarsAndMapsLines) {
  const std::string text = "id: x\nn: 12\nf: 0.5\nb: true\ns: \"12\"\nlist:\n  - one\n  - two\n";
  const Document d = parse_yaml_document(text, "g.yaml");
  EXPECT_TRUE(d.value["n"].is_number_integer());
  EXPECT_TRUE(d.value["f"].is_number_float());
  EXPECT_TRUE(d.value["b"].is_boolean());
  EXPECT_TRUE(d.value["s"].is_string()) << "quoted scalars stay strings";
  EXPECT_EQ(d.at("/list/1").line, 8);
  EXPECT_EQ(d.at("/f").line, 3);
}

TEST(SourceMap, YamlDuplicateKeyIsAnErrorWithLine) {
  try {
    parse_yaml_document("a: 1\nb: 2\na: 3\n", "dup.yaml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.where().line, 3);
    EXPECT_NE(std::string(e.what()).find("duplicate key 'a'"), std::string::npos);
  }
}

TEST(SourceMap, YamlSyntaxErrorHasLine) {
  try {
    parse_yaml_document("a: [1, 2\nb: 3\n", "bad.yaml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_GT(e.where().line, 0);
    EXPECT_NE(std::string(e.what()).find("invalid YAML"), std::string::npos);
  }
}

// Tests of the tool catalog: the handbook's catalog loads, has the paper's tools, and bad catalogs are
// rejected with file:line messages; argument validation names the argument.
#include <gtest/gtest.h>

#include "common/source_map.h"
#include "reward/catalog.h"

using namespace russ;
using nlohmann::json;

namespace {
const ToolCatalog& catalog() {
  static const ToolCatalog c = ToolCatalog::load(std::string(RUSS_DEFAULT_HANDBOOK) + "/tools.json");
  return c;
}
std::string load_error(const std::string& text) {
  try {
    ToolCatalog::from_document(parse_json_document(text, "cat.json"));
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}
const char* kMinimal = R"({"catalog_version": 1, "tools": [
 {"type": "function", "function": {"name": "stop", "description": "d", "parameters": {"type": "object", "properties": {"s": {"type": "string"}}}},
  "scoring": {"s": {"weight": 1, "match": "exact"}}, "terminal": true}]})";
}  // namespace

TEST(Catalog, HandbookCatalogHasThePaperToolsAndFinish) {
  EXPECT_EQ(catalog().names(), (std::vector<std::string>{"plan_trajectory", "execute_robot", "adjust_contact",
                                                         "voice_guidance", "refine_trajectory", "finish"}));
  EXPECT_TRUE(catalog().get("finish").terminal);
  EXPECT_EQ(catalog().get("execute_robot").scored("speed_mm_s")->match, MatchKind::Numeric);
  EXPECT_GT(catalog().observation_vars().count("contact"), 0u);
}

TEST(Catalog, OpenAiFormHasOnlyFunctionFields) {
  const json tools = catalog().openai_tools();
  ASSERT_EQ(tools.size(), 6u);
  for (const auto& t : tools) {
    EXPECT_EQ(t["type"], "function");
    EXPECT_EQ(t.size(), 2u);
    EXPECT_EQ(t["function"].size(), 3u);
    EXPECT_EQ(t["function"]["parameters"]["type"], "object");
  }
  EXPECT_TRUE(catalog().to_json()["tools"][0].contains("scoring"));
}

TEST(Catalog, ValidationNamesTheArgument) {
  const auto v = catalog().validate(ToolCall{"plan_trajectory", {{"organ", "kidny"}, {"side", "right"}, {"start", "umbilicus"}, {"end", "umbilicus"}}});
  ASSERT_EQ(v.size(), 3u);  // missing probe_orientation, bad organ, start == end (x-distinct)
  std::string all = v[0].message + " | " + v[1].message + " | " + v[2].message;
  EXPECT_NE(all.find("arguments 'start' and 'end' must differ, both are \"umbilicus\""), std::string::npos) << all;
  EXPECT_NE(all.find("argument 'probe_orientation' is required"), std::string::npos) << all;
  EXPECT_NE(all.find("argument 'organ' is 'kidny'"), std::string::npos) << all;
  EXPECT_NE(all.find("did you mean 'kidney'"), std::string::npos) << all;
  EXPECT_NE(catalog().validate(ToolCall{"finish", {{"status", "success"}, {"colour", "red"}}})[0].message.find("'colour' is not a parameter"),
            std::string::npos);
  EXPECT_NE(catalog().validate(ToolCall{"voice_guidance", {{"instruction", "breath_hold"}, {"message", 5}}})[0].message.find("must be a string"),
            std::string::npos);
}

TEST(Catalog, XDistinctNamesDefinedPropertiesAndIsEnforcedOnlyWhenAllArePresent) {
  std::string s = kMinimal;
  const std::string two = R"("properties": {"s": {"type": "string"}, "t": {"type": "string"}}, "x-distinct": ["s", "t"]})";
  const size_t at = s.find(R"("properties": {"s": {"type": "string"}}})");
  const std::string ok = std::string(s).replace(at, std::string(R"("properties": {"s": {"type": "string"}}})").size(), two);
  EXPECT_EQ(load_error(ok), "");
  const ToolCatalog c = ToolCatalog::from_document(parse_json_document(ok, "cat.json"));
  EXPECT_EQ(c.validate(ToolCall{"stop", {{"s", "a"}, {"t", "b"}}}).size(), 0u);
  EXPECT_EQ(c.validate(ToolCall{"stop", {{"s", "a"}}}).size(), 0u);
  ASSERT_EQ(c.validate(ToolCall{"stop", {{"s", "a"}, {"t", "a"}}}).size(), 1u);
  EXPECT_NE(load_error(std::string(ok).replace(ok.find(R"(["s", "t"])"), 10, R"(["s", "u"])")).find("x-distinct property 'u' is not defined"),
            std::string::npos);
  EXPECT_NE(load_error(std::string(ok).replace(ok.find(R"(["s", "t"])"), 10, R"(["s"])")).find("at least two"), std::string::npos);
}

TEST(Catalog, MinimalCatalogLoads) { EXPECT_EQ(load_error(kMinimal), ""); }

TEST(Catalog, BadCatalogsAreRejectedWithLocation) {
  std::string s = kMinimal;
  EXPECT_NE(load_error(std::string(s).replace(s.find("\"match\": \"exact\""), 16, "\"match\": \"fuzzy\"")).find("expected one of: exact, numeric, text"),
            std::string::npos);
  EXPECT_NE(load_error(std::string(s).replace(s.find("\"scoring\": {\"s\""), 15, "\"scoring\": {\"q\"")).find("scored key 'q' is not a parameter"),
            std::string::npos);
  EXPECT_NE(load_error(std::string(s).replace(s.find("\"type\": \"string\""), 16, "\"type\": \"strng\"")).find("did you mean 'string'"),
            std::string::npos);
  EXPECT_NE(load_error(std::string(s).replace(s.find("\"terminal\": true"), 16, "\"terminal\": false")).find("terminal"), std::string::npos);
  const std::string e = load_error(std::string(s).replace(s.find("\"scoring\""), 9, "\"scorng\""));
  EXPECT_NE(e.find("cat.json:3"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'scorng'"), std::string::npos) << e;
  EXPECT_NE(load_error(std::string(s).replace(s.find("\"match\": \"exact\""), 16, "\"match\": \"numeric\"")).find("numeric match"),
            std::string::npos);
}

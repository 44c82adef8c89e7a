// Hostile-input regression tests for the document readers, config conversions, files and text helpers (issue 22):
// each input once crashed russ, hung it or ate memory; now each is refused at once with file:line.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>

#include "common/config.h"
#include "common/files.h"
#include "common/json_util.h"
#include "common/source_map.h"
#include "common/text.h"

using namespace russ;
using nlohmann::json;

namespace {

// The russ::Error a call throws (fails the test when it throws nothing).
template <class F>
Error error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e;
  }
  ADD_FAILURE() << "expected a russ::Error";
  return Error("none");
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string nested(const std::string& open, const std::string& close, size_t depth, const std::string& inner = "1") {
  std::string s;
  for (size_t i = 0; i < depth; ++i) s += open;
  s += inner;
  for (size_t i = 0; i < depth; ++i) s += close;
  return s;
}

struct IntConfig {
  int64_t big = 0;
  int small = 0;
  double x = 0;
};
void read_config(ConfigReader& r, IntConfig& c) {
  r.optional("big", c.big);
  r.optional("small", c.small);
  r.optional("x", c.x);
}

}  // namespace

TEST(HostileJson, NestingSixtyThousandDeepIsRefusedWithItsLineInsteadOfOverflowingTheStack) {
  const std::string text = "{\n\"a\": " + nested("[", "]", 60000) + "}";
  const Error e = error_of([&] { parse_json_document(text, "deep.json"); });
  EXPECT_EQ(e.where().file, "deep.json");
  EXPECT_EQ(e.where().line, 2);
  EXPECT_NE(std::string(e.what()).find("nesting deeper than 256"), std::string::npos) << e.what();
  // objects too, and exactly the limit is fine
  EXPECT_THROW(parse_json_document(nested("{\"k\":", "}", 60000), "o.json"), Error);
  EXPECT_NO_THROW(parse_json_document(nested("[", "]", kMaxJsonDepth), "ok.json"));
  EXPECT_THROW(parse_json_document(nested("[", "]", kMaxJsonDepth + 1), "over.json"), Error);
}

TEST(HostileJson, BracketsInsideStringsDoNotCountAsNesting) {
  const Document d = parse_json_document("{\"s\": \"" + std::string(100000, '[') + "\\\"[[\"}", "s.json");
  EXPECT_EQ(d.value["s"].get<std::string>().size(), 100003u);
}

TEST(HostileJson, NumbersBeyondADoubleAreRangeErrorsWithLineAndColumn) {
  const Error e = error_of([] { parse_json_document("{\n  \"lr\": 1e999\n}", "cfg.json"); });
  EXPECT_EQ(e.where().line, 2);
  EXPECT_EQ(e.where().column, 9);
  EXPECT_NE(std::string(e.what()).find("number out of range: 1e999"), std::string::npos) << e.what();
  EXPECT_EQ(std::string(e.what()).find("internal"), std::string::npos);
  EXPECT_THROW(parse_json_document("[-1e309]", "neg.json"), Error);
  EXPECT_NO_THROW(parse_json_document("[1e308, 1e-999]", "fine.json"));  // underflow is 0, not an error
}

TEST(HostileJson, TenThousandDigitNumberIsRefusedNotParsed) {
  const Error e = error_of([] { parse_json_document("{\"seed\": " + std::string(10000, '7') + "}", "n.json"); });
  EXPECT_NE(std::string(e.what()).find("number with 10000 characters"), std::string::npos) << e.what();
}

TEST(HostileJson, DuplicateKeysAreRefusedWithTheSecondOnesLine) {
  const Error e = error_of([] { parse_json_document("{\n  \"lr\": 1,\n  \"b\": {\"x\": 1},\n  \"lr\": 2\n}", "dup.json"); });
  EXPECT_EQ(e.where().line, 4);
  EXPECT_EQ(e.where().pointer, "/lr");
  EXPECT_NE(std::string(e.what()).find("duplicate key 'lr'"), std::string::npos) << e.what();
  // the same key in different objects is fine; an escaped spelling of the same key is a duplicate
  EXPECT_NO_THROW(parse_json_document("{\"a\": {\"x\": 1}, \"b\": {\"x\": 1}}", "ok.json"));
  EXPECT_THROW(parse_json_document("{\"ab\": 1, \"a\\u0062\": 2}", "esc.json"), Error);
}

TEST(HostileJson, EscapedKeysMapToTheirLines) {
  const Document d = parse_json_document("{\n\"a\\/b\": 1,\n\"q\\\"\": 2\n}", "k.json");
  EXPECT_EQ(d.at("/a~1b").line, 2);
  EXPECT_EQ(d.at("/q\"").line, 3);
}

TEST(HostileJson, IllFormedUtf8IsASyntaxErrorWithItsPositionAndAReadableMessage) {
  const Error e = error_of([] { parse_json_document("{\"a\":\n \"x\xff\xfe\"}", "u.json"); });
  EXPECT_EQ(e.where().line, 2);
  EXPECT_EQ(text::utf8_invalid_at(e.what()), std::string::npos) << "the message itself must be valid UTF-8";
}

TEST(HostileJson, TryParseNeverThrowsOnAnyOfTheseTexts) {
  for (const std::string& t : {nested("[", "]", 100000), std::string("[1e400]"), std::string(20000, '9'), std::string("\"\xc3\x28\""),
                               std::string("{\"a\":"), std::string("\"\\ud800\""), std::string(""), std::string("-")}) {
    json out;
    std::string why;
    EXPECT_FALSE(json_try_parse(t, out, why)) << t.substr(0, 40);
    EXPECT_FALSE(why.empty());
    EXPECT_EQ(text::utf8_invalid_at(why), std::string::npos);
  }
}

TEST(HostileYaml, FortyThousandDigitScalarIsARangeErrorNotARegexStackOverflow) {
  const Error e = error_of([] { parse_yaml_document("steps:\n  n: " + std::string(40000, '1') + "\n", "digits.yaml"); });
  EXPECT_EQ(e.where().line, 2);
  EXPECT_NE(std::string(e.what()).find("number with 40000 characters"), std::string::npos) << e.what();
  // a long quoted string of digits is text, and fine
  const Document d = parse_yaml_document("n: \"" + std::string(40000, '1') + "\"\n", "quoted.yaml");
  EXPECT_TRUE(d.value["n"].is_string());
}

TEST(HostileYaml, NumbersOutOfRangeGiveTheirLine) {
  const Error big = error_of([] { parse_yaml_document("a: 1\nx: 1e999\n", "f.yaml"); });
  EXPECT_EQ(big.where().line, 2);
  EXPECT_NE(std::string(big.what()).find("out of range"), std::string::npos) << big.what();
  EXPECT_EQ(std::string(big.what()).find("stod"), std::string::npos) << big.what();
  EXPECT_THROW(parse_yaml_document("x: 99999999999999999999999\n", "i.yaml"), Error);
  const Document d = parse_yaml_document("a: 9223372036854775807\nb: 18446744073709551615\nc: -12\nd: .5\ne: 1.5e3\nf: 1.2.3\n", "ok.yaml");
  EXPECT_EQ(d.value["a"].get<int64_t>(), 9223372036854775807LL);
  EXPECT_TRUE(d.value["b"].is_number_unsigned());
  EXPECT_EQ(d.value["c"].get<int>(), -12);
  EXPECT_DOUBLE_EQ(d.value["d"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(d.value["e"].get<double>(), 1500);
  EXPECT_EQ(d.value["f"], "1.2.3");
}

TEST(HostileYaml, SelfReferencingAliasIsRefusedNotRecursedForever) {
  const Error e = error_of([] { parse_yaml_document("a: &a [*a]\n", "loop.yaml"); });
  EXPECT_EQ(e.where().file, "loop.yaml");
  EXPECT_EQ(e.where().line, 1);
  EXPECT_NE(std::string(e.what()).find("used inside its own anchor"), std::string::npos) << e.what();
  EXPECT_THROW(parse_yaml_document("m: &m {k: [1, {again: *m}]}\n", "loop2.yaml"), Error);
  // the same alias twice side by side is no cycle
  EXPECT_NO_THROW(parse_yaml_document("x: &x [1]\ny: [*x, *x]\n", "twice.yaml"));
}

TEST(HostileYaml, BillionLaughsStopsAtTheAliasBudgetQuickly) {
  std::string y = "a: &a [\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\"]\n";
  std::string prev = "a";
  for (char c = 'b'; c <= 'i'; ++c) {
    y += std::string(1, c) + ": &" + c + " [";
    for (int k = 0; k < 9; ++k) y += (k ? ",*" : "*") + prev;
    y += "]\n";
    prev = std::string(1, c);
  }
  ASSERT_LT(y.size(), 400u);
  const auto t0 = std::chrono::steady_clock::now();
  const Error e = error_of([&] { parse_yaml_document(y, "laughs.yaml"); });
  EXPECT_LT(seconds_since(t0), 2.0);
  EXPECT_NE(std::string(e.what()).find("expands to more than"), std::string::npos) << e.what();
  // a few aliases stay fine
  const Document d = parse_yaml_document("base: &b {x: 1}\nuse: *b\n", "ok.yaml");
  EXPECT_EQ(d.value["use"]["x"], 1);
}

TEST(HostileYaml, DeepFlowAndBlockNestingAreRefused) {
  EXPECT_THROW(parse_yaml_document("a: " + nested("[", "]", 60000) + "\n", "flow.yaml"), Error);
  std::string block;
  for (size_t i = 0; i < 300; ++i) block += std::string(i, ' ') + "k:\n";
  block += std::string(300, ' ') + "v\n";
  EXPECT_THROW(parse_yaml_document(block, "block.yaml"), Error);
  EXPECT_THROW(parse_yaml_document(nested("- ", "", 3000, "x") + "\n", "dashes.yaml"), Error);
}

TEST(HostileYaml, IllFormedUtf8IsRefusedWithLineAndColumn) {
  const Error e = error_of([] { parse_yaml_document("id: ok\ntitle: caf\xe9\n", "latin1.yaml"); });
  EXPECT_EQ(e.where().line, 2);
  EXPECT_EQ(e.where().column, 11);
  EXPECT_NE(std::string(e.what()).find("invalid UTF-8"), std::string::npos) << e.what();
}

TEST(HostileConfig, IntegersFrom2To63AreRangeErrorsNotWrapped) {
  const Document d = parse_json_document("{\n\"big\": 9223372036854775808\n}", "c.json");
  ConfigReader r(d);
  IntConfig c;
  const Error e = error_of([&] { read_config(r, c); });
  EXPECT_EQ(e.where().line, 2);
  EXPECT_NE(std::string(e.what()).find("out of range"), std::string::npos) << e.what();
  const Document s = parse_json_document("{\"small\": 4294967296}", "s.json");
  ConfigReader rs(s);
  EXPECT_THROW(read_config(rs, c), Error);
  const Document f = parse_json_document("{\"big\": 1e300}", "f.json");
  ConfigReader rf(f);
  EXPECT_THROW(read_config(rf, c), Error);
  const Document ok = parse_json_document("{\"big\": 9223372036854775807, \"small\": -5, \"x\": 1e300}", "ok.json");
  ConfigReader ro(ok);
  read_config(ro, c);
  EXPECT_EQ(c.big, 9223372036854775807LL);
}

TEST(HostileFiles, FifoIsRefusedAtOnceInsteadOfBlocking) {
  const std::string path = (std::filesystem::temp_directory_path() / ("russ_fifo_" + std::to_string(::getpid()) + ".json")).string();
  ::unlink(path.c_str());
  ASSERT_EQ(::mkfifo(path.c_str(), 0600), 0);
  const auto t0 = std::chrono::steady_clock::now();
  const Error e = error_of([&] { read_file(path); });
  EXPECT_LT(seconds_since(t0), 1.0);
  EXPECT_NE(std::string(e.what()).find("not a regular file"), std::string::npos) << e.what();
  EXPECT_THROW(load_document(path), Error);
  ::unlink(path.c_str());
  EXPECT_THROW(read_file("/dev/zero"), Error);  // a device would never end
  EXPECT_THROW(read_file(std::filesystem::temp_directory_path().string()), Error);
}

TEST(HostileText, SuggestionsForATenMegabyteNameCostNothing) {
  const std::string huge(10 << 20, 'x');
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(text::did_you_mean(huge, {"plan_trajectory", "finish", std::string(1 << 20, 'x')}), "");
  EXPECT_LT(seconds_since(t0), 1.0);
  EXPECT_EQ(text::closest("finsh", {std::string(1 << 20, 'f'), "finish"}), "finish");
}

TEST(HostileText, EditDistanceKeepsItsValues) {
  EXPECT_EQ(text::edit_distance("", "abc"), 3);
  EXPECT_EQ(text::edit_distance("kitten", "sitting"), 3);
  EXPECT_EQ(text::edit_distance("ab", "ba"), 1);
  EXPECT_EQ(text::edit_distance("plan_trajectroy", "plan_trajectory"), 1);
}

TEST(HostileText, Utf8ValidationFindsTheFirstBadByteAndSanitizeReplacesIt) {
  EXPECT_EQ(text::utf8_invalid_at("caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x98\x80"), std::string::npos);
  EXPECT_EQ(text::utf8_invalid_at("ab\xff"), 2u);
  EXPECT_EQ(text::utf8_invalid_at("\xc0\xaf"), 0u);          // overlong
  EXPECT_EQ(text::utf8_invalid_at("\xed\xa0\x80"), 0u);      // surrogate
  EXPECT_EQ(text::utf8_invalid_at("\xf4\x90\x80\x80"), 0u);  // above U+10FFFF
  EXPECT_EQ(text::utf8_invalid_at("x\xe2\x82"), 1u);         // truncated
  EXPECT_EQ(text::utf8_sanitize("a\xffz"), "a\xef\xbf\xbdz");
  EXPECT_NO_THROW(json(text::utf8_sanitize("\xc3\x28\xa0\xa1")).dump());
  EXPECT_EQ(text::clip(std::string(100, 'a'), 10), std::string(10, 'a') + "\xe2\x80\xa6");
  EXPECT_EQ(text::clip("\xc3\xa9\xc3\xa9", 3), "\xc3\xa9\xe2\x80\xa6");  // never cuts inside a character
}

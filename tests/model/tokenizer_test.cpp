// Tokenizer: protocol tags are single tokens, digits split, byte fallback round-trips any text, files load/save.
#include <gtest/gtest.h>

#include "common/error.h"
#include "common/files.h"
#include "model/tokenizer.h"
#include "tests/model/test_util.h"

using namespace russ::model;
using russ::model::testing::protocol_tokenizer;

TEST(Tokenizer, ProtocolTagsAndChatMarkersAreSingleTokens) {
  const Tokenizer& tok = protocol_tokenizer();
  for (const std::string tag : {"<think>", "</think>", "<tool>", "</tool>", "<|im_start|>", "<|im_end|>"}) {
    const auto ids = tok.encode("x" + tag + "y");
    const int id = tok.piece_to_id(tag);
    ASSERT_GE(id, 0) << tag;
    EXPECT_NE(std::find(ids.begin(), ids.end(), id), ids.end()) << tag << " was split";
  }
}

TEST(Tokenizer, DigitsAreSplitOneTokenPerDigit) {
  const Tokenizer& tok = protocol_tokenizer();
  const auto pieces = tok.encode_pieces("speed 12345");
  int digits = 0;
  for (const auto& p : pieces) {
    int n = 0;
    for (char c : p) n += std::isdigit(static_cast<unsigned char>(c)) ? 1 : 0;
    EXPECT_LE(n, 1) << "piece '" << p << "' holds several digits";
    digits += n;
  }
  EXPECT_EQ(digits, 5);
}

TEST(Tokenizer, DecodeInvertsEncodeExactlyIncludingUnseenCharacters) {
  const Tokenizer& tok = protocol_tokenizer();
  for (const std::string text : {std::string("<think>plan  the\tkidney</think><tool>{\"a\": 1}</tool>"),
                                 std::string("ünïcödé 😀 and ZZZ~ never seen"), std::string("  leading spaces")}) {
    EXPECT_EQ(tok.decode(tok.encode(text)), text);
  }
}

TEST(Tokenizer, TokenTextsConcatenateToTheDecodedText) {
  const Tokenizer& tok = protocol_tokenizer();
  const std::string text = "<think>ok 42</think><tool>{\"name\": \"finish\", \"arguments\": {\"status\": \"done\"}}</tool>";
  std::string joined;
  for (int id : tok.encode(text)) joined += tok.token_text(id);
  EXPECT_EQ(joined, text);
  EXPECT_TRUE(tok.token_text(tok.eos_id()).empty());
}

TEST(Tokenizer, SavesAndLoadsTheSameModel) {
  const std::string dir = russ::model::testing::temp_dir("tok");
  protocol_tokenizer().save(dir + "/tokenizer.model");
  const Tokenizer back = Tokenizer::load(dir + "/tokenizer.model");
  EXPECT_EQ(back.vocab_size(), protocol_tokenizer().vocab_size());
  EXPECT_EQ(back.encode("<tool>{\"x\": 3}</tool>"), protocol_tokenizer().encode("<tool>{\"x\": 3}</tool>"));
}

TEST(Tokenizer, CorruptModelFileIsACleanError) {
  const std::string dir = russ::model::testing::temp_dir("tokbad");
  russ::write_file_atomic(dir + "/bad.model", "this is not a protobuf");
  EXPECT_THROW(Tokenizer::load(dir + "/bad.model"), russ::Error);
  const std::string good = protocol_tokenizer().serialized();
  russ::write_file_atomic(dir + "/trunc.model", good.substr(0, good.size() / 2));
  EXPECT_THROW(Tokenizer::load(dir + "/trunc.model"), russ::Error);
  EXPECT_THROW(Tokenizer::load(dir + "/missing.model"), russ::Error);
}

TEST(Tokenizer, EmptyCorpusIsAnError) { EXPECT_THROW(Tokenizer::train({}, {}), russ::Error); }

// Byte-level BPE: ids identical to Hugging Face `tokenizers` on the committed fixtures (Qwen3; SmolLM2 from its
// tokenizer.json and, when fetched, its GGUF; small tokenizers for the features those two do not use), decode
// inverting encode, the Tokenizer facade and checkpoints over BPE, and every kind of hostile file as a clean error.
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <thread>

#include <nlohmann/json.hpp>

#include "common/error.h"
#include "common/files.h"
#include "model/bpe_tokenizer.h"
#include "model/checkpoint.h"
#include "model/gguf.h"
#include "model/tokenizer.h"
#include "tests/model/test_util.h"

using namespace russ::model;
using nlohmann::json;
using russ::model::testing::temp_dir;

namespace {

std::string data(const std::string& rel) { return std::string(RUSS_TEST_DATA) + "/tokenizer/" + rel; }
std::string smollm2_gguf() { return std::string(RUSS_TEST_DATA) + "/../../models/smollm2/SmolLM2-135M-Instruct.Q4_1.gguf"; }

std::vector<json> read_jsonl(const std::string& path) {
  std::vector<json> out;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) out.push_back(json::parse(line));
  return out;
}
const std::vector<json>& parity_cases() {
  static const std::vector<json> cases = read_jsonl(data("parity.jsonl"));
  return cases;
}
const std::vector<json>& feature_cases() {
  static const std::vector<json> cases = read_jsonl(data("features.jsonl"));
  return cases;
}
const BpeTokenizer& qwen3() {
  static const BpeTokenizer t = load_bpe_tokenizer_json(data("qwen3/tokenizer.json"));
  return t;
}
const BpeTokenizer& smollm2() {
  static const BpeTokenizer t = load_bpe_tokenizer_json(data("smollm2/tokenizer.json"));
  return t;
}

std::string show(const std::string& s) { return json(s).dump(-1, ' ', false, json::error_handler_t::replace); }

// Every case's ids under `key` equal encode(text); with `round_trip`, decode gives the text back (or, where the
// case has one, the text under `decoded_key`: what `tokenizers` decodes to after NFC).
void expect_parity(const BpeTokenizer& tok, const std::vector<json>& cases, const std::string& key,
                   bool add_special = false, bool round_trip = true, const std::string& decoded_key = "") {
  size_t differ = 0, bad_decode = 0;
  for (const json& c : cases) {
    const std::string text = c["text"];
    const std::vector<int> want = c[key];
    const std::vector<int> got = tok.encode(text, add_special);
    if (got != want && ++differ <= 5)
      ADD_FAILURE() << key << ": " << show(text) << "\n  tokenizers " << json(want).dump() << "\n  russ       " << json(got).dump();
    const std::string expected = !decoded_key.empty() && c.contains(decoded_key) ? c[decoded_key].get<std::string>() : text;
    if (round_trip && tok.decode(got) != expected && ++bad_decode <= 5) ADD_FAILURE() << key << " decode: " << show(text);
  }
  std::printf("[ parity   ] %s: %zu texts, %zu differ from tokenizers, %zu decode differently\n", key.c_str(),
              cases.size(), differ, bad_decode);
  EXPECT_EQ(differ, 0u);
  EXPECT_EQ(bad_decode, 0u);
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const russ::Error& e) {
    return e.what();
  }
  return "";
}

// A small valid tokenizer.json to break in one place per test.
json feature_doc(const std::string& name = "llama3") { return json::parse(russ::read_file(data("features/" + name + ".json"))); }
std::string error_loading(const json& doc) {
  return error_of([&] { bpe_from_tokenizer_json(doc.dump(), "hostile/tokenizer.json"); });
}

GgufValue gguf_str(const std::string& s) {
  GgufValue v;
  v.type = GgufType::String;
  v.s = s;
  return v;
}
GgufValue gguf_strs(const std::vector<std::string>& s) {
  GgufValue v;
  v.type = GgufType::Array;
  v.elem_type = GgufType::String;
  v.strings = s;
  v.count = s.size();
  return v;
}
GgufValue gguf_ints(const std::vector<int64_t>& i) {
  GgufValue v;
  v.type = GgufType::Array;
  v.elem_type = GgufType::Int32;
  v.ints = i;
  v.count = i.size();
  return v;
}

GgufValue gguf_u32(int64_t i) {
  GgufValue v;
  v.type = GgufType::Uint32;
  v.i = i;
  return v;
}

// The features' llama3 tokenizer as a GGUF (its two added tokens appended to the tokens as control tokens,
// <|begin_of_text|> the bos, pre "llama-bpe"), with `kv` replacing or adding metadata.
std::string tokenizer_gguf(const std::string& name, std::map<std::string, GgufValue> kv) {
  const BpeTokenizer ref = load_bpe_tokenizer_json(data("features/llama3.json"));
  std::vector<std::string> tokens = ref.spec().vocab, merges;
  std::vector<int64_t> types(tokens.size(), 1);
  for (int id = static_cast<int>(tokens.size()); id < ref.vocab_size(); ++id) tokens.push_back(ref.id_to_piece(id)), types.push_back(3);
  for (const auto& [a, b] : ref.spec().merges) merges.push_back(a + " " + b);
  std::map<std::string, GgufValue> all = {{"tokenizer.ggml.model", gguf_str("gpt2")},
                                          {"tokenizer.ggml.pre", gguf_str("llama-bpe")},
                                          {"tokenizer.ggml.tokens", gguf_strs(tokens)},
                                          {"tokenizer.ggml.token_type", gguf_ints(types)},
                                          {"tokenizer.ggml.merges", gguf_strs(merges)},
                                          {"tokenizer.ggml.bos_token_id", gguf_u32(ref.piece_to_id("<|begin_of_text|>"))}};
  for (auto& [k, v] : kv) all[k] = v;
  std::vector<GgufWriteValue> values;
  for (auto& [k, v] : all) values.push_back({k, v});
  const std::string path = temp_dir("bpe_gguf_" + name) + "/tok.gguf";
  write_gguf(path, values, {});
  return path;
}

}  // namespace

// ---------------------------------------------------------------------------------------------------------------
// Parity with `tokenizers`

TEST(BpeTokenizer, Qwen3IdsMatchTokenizersOnEveryFixtureText) {
  ASSERT_GE(parity_cases().size(), 2000u);
  expect_parity(qwen3(), parity_cases(), "qwen3", false, true, "qwen3_decoded");
}

TEST(BpeTokenizer, SmolLM2IdsMatchTokenizersOnEveryFixtureText) { expect_parity(smollm2(), parity_cases(), "smollm2"); }

TEST(BpeTokenizer, SmolLM2FromItsGgufMatchesTokenizersToo) {
  if (!russ::file_exists(smollm2_gguf())) GTEST_SKIP() << "no " << smollm2_gguf() << " (scripts/fetch_model.sh fetches it)";
  const BpeTokenizer tok = bpe_from_gguf(GgufFile::open(smollm2_gguf()));
  EXPECT_EQ(tok.vocab_size(), smollm2().vocab_size());
  EXPECT_EQ(tok.eos_id(), smollm2().eos_id());
  EXPECT_EQ(tok.bos_id(), smollm2().bos_id());
  expect_parity(tok, parity_cases(), "smollm2");
}

TEST(BpeTokenizer, FeatureTokenizersMatchTokenizers) {
  // gpt2: ByteLevel's own regex and prefix space, lstrip/rstrip/single_word added tokens; llama3: ignore_merges and
  // a TemplateProcessing bos/eos; behaviors: every Split behavior, invert, Digits runs, NFC + a normalized token.
  // Stripping added tokens, prefix spaces and Removed splits change the text, so no round trip is asked of them.
  for (const std::string name : {"gpt2", "llama3", "behaviors"})
    expect_parity(load_bpe_tokenizer_json(data("features/" + name + ".json")), feature_cases(), name, false, name == "llama3");
  expect_parity(load_bpe_tokenizer_json(data("features/llama3.json")), feature_cases(), "llama3+special", true, false);
}

TEST(BpeTokenizer, SpecialTokensInTextAreSingleTokens) {
  const BpeTokenizer& t = qwen3();
  EXPECT_EQ(t.encode("<think>"), std::vector<int>{151667});
  EXPECT_EQ(t.encode("a<|im_end|>b"), (std::vector<int>{64, 151645, 65}));
  EXPECT_EQ(t.encode("<|im_start"), (std::vector<int>{27, 91, 318, 4906}));  // a prefix of one is ordinary text
  EXPECT_TRUE(t.is_special(151645));
  EXPECT_FALSE(t.is_special(151667));  // <think> is an added token but not a special one
  EXPECT_EQ(t.token_bytes(151645), "<|im_end|>");
}

TEST(BpeTokenizer, InvalidUtf8IsEncodedWithoutLossAndNeverThrows) {
  const std::vector<std::string> texts = {"\xff", "abc\xff" "def", "\xe4\xb8", "truncated \xe4\xb8 char", "\xc0\xaf overlong",
                                          "\x80 lone continuation", "\xed\xa0\x80 surrogate", "\xf4\x90\x80\x80 too big",
                                          "<|im_end|>\xfe<think>\xfe\xfe", std::string("nul\0\xff", 5)};
  for (const BpeTokenizer* tok : {&qwen3(), &smollm2()}) {
    for (const std::string& text : texts) {
      std::string kept;  // bytes the vocabulary has no token for are dropped (SmolLM2 lacks 21 of the 256)
      for (char c : text)
        if (!tok->encode(std::string(1, c)).empty()) kept += c;
      EXPECT_EQ(tok->decode(tok->encode(text)), kept) << show(text);
    }
  }
  // The valid text around invalid bytes is tokenized as it would be alone.
  const std::vector<int> abc = qwen3().encode("abc"), def = qwen3().encode("def"), both = qwen3().encode("abc\xff" "def");
  ASSERT_GE(both.size(), abc.size() + def.size() + 1);
  EXPECT_TRUE(std::equal(abc.begin(), abc.end(), both.begin()));
  EXPECT_TRUE(std::equal(def.rbegin(), def.rend(), both.rbegin()));
}

TEST(BpeTokenizer, LongRunsEncodeWithinTheRegexLimits) {
  for (const std::string& text : {std::string(1 << 20, 'a'), std::string(1 << 20, ' '), std::string(200000, '7'),
                                  std::string(1 << 19, '\n'), [] {
                                    std::string s;
                                    for (int i = 0; i < 50000; ++i) s += "😀 \t";
                                    return s;
                                  }()}) {
    const std::vector<int> ids = qwen3().encode(text);
    EXPECT_EQ(qwen3().decode(ids), text) << text.size() << " bytes";
  }
}

TEST(BpeTokenizer, EncodingFromSeveralThreadsGivesTheSameIds) {
  std::vector<std::vector<int>> serial;
  for (const json& c : parity_cases()) serial.push_back(qwen3().encode(c["text"].get<std::string>()));
  std::vector<int> mismatches(4, 0);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (size_t i = t; i < parity_cases().size(); i += 2)
        if (qwen3().encode(parity_cases()[i]["text"].get<std::string>()) != serial[i]) ++mismatches[t];
    });
  for (auto& th : threads) th.join();
  EXPECT_EQ(mismatches, std::vector<int>(4, 0));
}

TEST(BpeTokenizer, WrittenTokenizerJsonLoadsBackToTheSameTokenizer) {
  for (const BpeTokenizer* tok : {&qwen3(), &smollm2()}) {
    const BpeTokenizer back = bpe_from_tokenizer_json(tok->to_tokenizer_json(), "written");
    EXPECT_EQ(back.vocab_size(), tok->vocab_size());
    for (size_t i = 0; i < parity_cases().size(); i += 7) {
      const std::string text = parity_cases()[i]["text"];
      EXPECT_EQ(back.encode(text), tok->encode(text)) << show(text);
    }
  }
  const BpeTokenizer llama3 = load_bpe_tokenizer_json(data("features/llama3.json"));
  const BpeTokenizer back = bpe_from_tokenizer_json(llama3.to_tokenizer_json(), "written");
  EXPECT_EQ(back.encode("hello there", true), llama3.encode("hello there", true));
  EXPECT_TRUE(back.spec().ignore_merges);
}

TEST(BpeTokenizer, GgufTokenizerFollowsItsPreTypeAndTokenTypes) {
  // llama-bpe: llama.cpp's Llama 3 split, ignore_merges, and a bos added by default; control tokens matched in text.
  const BpeTokenizer g = bpe_from_gguf(GgufFile::open(tokenizer_gguf("ok", {})));
  const int bos = g.piece_to_id("<|begin_of_text|>");
  EXPECT_TRUE(g.is_special(bos));
  EXPECT_TRUE(g.spec().ignore_merges);
  for (const json& c : feature_cases()) {
    std::vector<int> want = c["llama3"];
    want.insert(want.begin(), bos);
    EXPECT_EQ(g.encode(c["text"].get<std::string>(), true), want) << show(c["text"]);
  }
  GgufValue no;
  no.type = GgufType::Bool;
  no.i = 0;
  const BpeTokenizer plain = bpe_from_gguf(GgufFile::open(tokenizer_gguf("nobos", {{"tokenizer.ggml.add_bos_token", no}})));
  EXPECT_EQ(plain.encode("hi", true), plain.encode("hi"));
}

// ---------------------------------------------------------------------------------------------------------------
// The Tokenizer facade and checkpoints

TEST(BpeTokenizer, TokenizerLoadsADirectoryAJsonOrAGgufAndDispatches) {
  const Tokenizer dir = Tokenizer::load(data("qwen3"));
  const Tokenizer file = Tokenizer::load(data("qwen3/tokenizer.json"));
  ASSERT_TRUE(dir.is_bpe());
  EXPECT_STREQ(dir.file_name(), "tokenizer.json");
  EXPECT_EQ(dir.vocab_size(), 151669);
  EXPECT_EQ(dir.eos_id(), 151645);  // tokenizer_config.json: <|im_end|>
  EXPECT_EQ(dir.pad_id(), 151643);
  EXPECT_EQ(dir.bos_id(), -1);
  EXPECT_EQ(dir.piece_to_id("<|im_end|>"), 151645);
  EXPECT_EQ(dir.piece_to_id("<think>"), 151667);
  EXPECT_EQ(dir.piece_to_id("no such piece"), -1);
  EXPECT_TRUE(dir.is_control(151645));
  EXPECT_FALSE(dir.is_control(151667));
  EXPECT_EQ(dir.token_text(151936), "");  // Qwen3 pads its embedding to 151936 rows
  const std::string text = "<think>ok 42 ünï</think><tool>{\"name\": \"finish\"}</tool><|im_end|>";
  const std::vector<int> ids = dir.encode(text);
  EXPECT_EQ(file.encode(text), ids);
  EXPECT_EQ(dir.encode(text, true), ids);  // Qwen3 adds no bos/eos
  std::string joined;
  for (int id : ids) joined += dir.token_text(id);
  EXPECT_EQ(joined, text);
  EXPECT_EQ(dir.decode(ids), text);
  EXPECT_EQ(Tokenizer::from_serialized(dir.serialized(), "mem").encode(text), ids);
  EXPECT_THROW(dir.decode({151669}), russ::Error);
  if (russ::file_exists(smollm2_gguf())) {
    const Tokenizer g = Tokenizer::load(smollm2_gguf());
    EXPECT_EQ(g.encode(text), Tokenizer::load(data("smollm2")).encode(text));
    EXPECT_EQ(g.eos_id(), 2);
  }
}

TEST(BpeTokenizer, SavePretrainedWritesTokenizerJsonThatLoadsBack) {
  const Tokenizer tok = Tokenizer::load(data("smollm2"));
  CausalLM m(russ::model::testing::tiny_config("llama", tok.vocab_size()));
  m->init_weights(3);
  const std::string out = temp_dir("bpe_save");
  russ::write_file_atomic(out + "/tokenizer.model", "stale");
  SaveOptions so;
  so.tokenizer = &tok;
  save_pretrained(m, out, so);
  EXPECT_TRUE(russ::file_exists(out + "/tokenizer.json"));
  EXPECT_FALSE(russ::file_exists(out + "/tokenizer.model"));
  const json cfg = json::parse(russ::read_file(out + "/tokenizer_config.json"));
  EXPECT_EQ(cfg["eos_token"], "<|im_end|>");
  EXPECT_EQ(cfg["bos_token"], "<|im_start|>");
  const Tokenizer back = Tokenizer::load(out);
  EXPECT_EQ(back.eos_id(), tok.eos_id());
  EXPECT_EQ(back.bos_id(), tok.bos_id());
  EXPECT_EQ(back.pad_id(), tok.pad_id());
  for (size_t i = 0; i < parity_cases().size(); i += 11) {
    const std::string text = parity_cases()[i]["text"];
    EXPECT_EQ(back.encode(text), tok.encode(text)) << show(text);
  }
}

// ---------------------------------------------------------------------------------------------------------------
// Hostile files: one test per class, a russ::Error naming the file and the field, never a crash

TEST(BpeTokenizer, TruncatedTokenizerJsonIsAnErrorNamingTheFile) {
  const std::string text = russ::read_file(data("features/gpt2.json"));
  for (size_t n : {size_t{0}, size_t{1}, text.size() / 3, text.size() - 1}) {
    const std::string e = error_of([&] { bpe_from_tokenizer_json(text.substr(0, n), "cut/tokenizer.json"); });
    EXPECT_NE(e.find("cut/tokenizer.json"), std::string::npos) << e;
    EXPECT_NE(e.find("invalid JSON"), std::string::npos) << e;
  }
  const std::string dir = temp_dir("bpe_trunc");
  russ::write_file_atomic(dir + "/tokenizer.json", text.substr(0, text.size() / 2));
  EXPECT_THROW(Tokenizer::load(dir), russ::Error);
}

TEST(BpeTokenizer, NonBpeModelTypeIsRefused) {
  json doc = feature_doc();
  doc["model"]["type"] = "WordPiece";
  const std::string e = error_loading(doc);
  EXPECT_NE(e.find("/model/type"), std::string::npos) << e;
  EXPECT_NE(e.find("not BPE"), std::string::npos) << e;
}

TEST(BpeTokenizer, MergesNamingTokensOutsideTheVocabularyAreRefused) {
  json doc = feature_doc();
  doc["model"]["merges"].push_back({"no-such-token", "x"});
  EXPECT_NE(error_loading(doc).find("'no-such-token', which is not in the vocabulary"), std::string::npos);
  doc = feature_doc();
  doc["model"]["merges"].push_back({"t", "q"});  // both are tokens, "tq" is not
  EXPECT_NE(error_loading(doc).find("makes 'tq'"), std::string::npos) << error_loading(doc);
  doc = feature_doc();
  doc["model"]["merges"].push_back("a b c");
  EXPECT_NE(error_loading(doc).find("not two tokens"), std::string::npos);
}

TEST(BpeTokenizer, DuplicateMergesAreRefused) {
  json doc = feature_doc();
  doc["model"]["merges"].push_back(doc["model"]["merges"][0]);
  const std::string e = error_loading(doc);
  EXPECT_NE(e.find("repeats merge 0"), std::string::npos) << e;
}

TEST(BpeTokenizer, AddedTokenIdsOutOfPlaceOrOutOfRangeAreRefused) {
  for (const json& id : {json(-1), json(1), json(int64_t{1} << 40), json(uint64_t{18446744073709551615ull}), json(2147483648)}) {
    json doc = feature_doc();
    doc["added_tokens"][0]["id"] = id;
    const std::string e = error_loading(doc);
    EXPECT_NE(e.find("/added_tokens/0/id"), std::string::npos) << id << ": " << e;
  }
  json doc = feature_doc();
  doc["added_tokens"][0]["id"] = "7";
  EXPECT_NE(error_loading(doc).find("expected an integer"), std::string::npos);
  doc = feature_doc();
  doc["model"]["vocab"]["!"] = 99999999;
  EXPECT_NE(error_loading(doc).find("outside 0.."), std::string::npos);
}

TEST(BpeTokenizer, UnknownPreTokenizerOrNormalizerTypesAreRefused) {
  json doc = feature_doc();
  doc["pre_tokenizer"] = {{"type", "Metaspace"}, {"replacement", "▁"}};
  EXPECT_NE(error_loading(doc).find("pre-tokenizer type 'Metaspace'"), std::string::npos);
  doc = feature_doc();
  doc["normalizer"] = {{"type", "Sequence"}, {"normalizers", {{{"type", "Lowercase"}}}}};
  const std::string e = error_loading(doc);
  EXPECT_NE(e.find("/normalizer/normalizers/0/type"), std::string::npos) << e;
  doc = feature_doc();
  doc["pre_tokenizer"]["pretokenizers"].erase(1);  // no ByteLevel left
  EXPECT_NE(error_loading(doc).find("not a byte-level BPE"), std::string::npos);
  doc = feature_doc();
  doc["pre_tokenizer"]["pretokenizers"][0]["behavior"] = "Sideways";
  EXPECT_NE(error_loading(doc).find("unknown Split behavior"), std::string::npos);
  doc = feature_doc();
  doc["decoder"] = {{"type", "WordPiece"}};
  EXPECT_NE(error_loading(doc).find("decoder type 'WordPiece'"), std::string::npos);
}

TEST(BpeTokenizer, InvalidRegexIsRefusedWithItsPattern) {
  json doc = feature_doc();
  doc["pre_tokenizer"]["pretokenizers"][0]["pattern"] = {{"Regex", "(unclosed[a-"}};
  const std::string e = error_loading(doc);
  EXPECT_NE(e.find("invalid regex '(unclosed[a-'"), std::string::npos) << e;
}

TEST(BpeTokenizer, PathologicalRegexStopsAtTheMatchLimitInsteadOfHanging) {
  json doc = feature_doc();
  doc["pre_tokenizer"]["pretokenizers"][0]["pattern"] = {{"Regex", "(a|aa)+(a|aa)+$"}};
  const BpeTokenizer tok = bpe_from_tokenizer_json(doc.dump(), "slow/tokenizer.json");
  const auto start = std::chrono::steady_clock::now();
  const std::string e = error_of([&] { tok.encode(std::string(60, 'a') + "!"); });
  EXPECT_NE(e.find("failed on a piece"), std::string::npos) << e;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 30.0);
}

TEST(BpeTokenizer, WrongJsonTypesAreRefusedWithTheirPointer) {
  const std::vector<std::pair<std::function<void(json&)>, std::string>> cases = {
      {[](json& d) { d["model"]["vocab"] = json::array(); }, "/model/vocab"},
      {[](json& d) { d["model"]["merges"] = json::object(); }, "/model/merges"},
      {[](json& d) { d["model"]["merges"][0] = 5; }, "/model/merges/0"},
      {[](json& d) { d["model"]["merges"][0] = {"a", 1}; }, "/model/merges/0/1"},
      {[](json& d) { d["model"]["vocab"]["!"] = "zero"; }, "/model/vocab/!"},
      {[](json& d) { d["model"]["ignore_merges"] = "yes"; }, "/model/ignore_merges"},
      {[](json& d) { d["added_tokens"][0]["content"] = 12; }, "/added_tokens/0/content"},
      {[](json& d) { d["added_tokens"][0]["special"] = "true"; }, "/added_tokens/0/special"},
      {[](json& d) { d["added_tokens"] = "none"; }, "/added_tokens"},
      {[](json& d) { d["pre_tokenizer"] = 3; }, "/pre_tokenizer"},
      {[](json& d) { d["pre_tokenizer"]["pretokenizers"][0]["pattern"] = {{"Regex", 1}}; }, "/pattern/Regex"},
      {[](json& d) { d["model"] = json::array(); }, "/model"},
      {[](json& d) { d = json::array(); }, "expected an object"},
  };
  for (const auto& [mutate, where] : cases) {
    json doc = feature_doc();
    mutate(doc);
    const std::string e = error_loading(doc);
    EXPECT_NE(e.find(where), std::string::npos) << where << ": " << e;
  }
  // tokenizer_config.json naming a token the tokenizer lacks
  const std::string e = error_of([] {
    bpe_from_tokenizer_json(russ::read_file(data("features/llama3.json")), "t.json", R"({"eos_token": "<nope>"})", "cfg.json");
  });
  EXPECT_NE(e.find("cfg.json"), std::string::npos) << e;
  EXPECT_NE(e.find("/eos_token"), std::string::npos) << e;
}

TEST(BpeTokenizer, DeeplyNestedJsonIsRefusedWithoutCrashing) {
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  EXPECT_NE(error_of([&] { bpe_from_tokenizer_json(deep, "deep.json"); }).find("nesting deeper"), std::string::npos);
  const std::string dir = temp_dir("bpe_deep");
  russ::write_file_atomic(dir + "/tokenizer.json", "{\"model\": " + deep + "}");
  EXPECT_THROW(Tokenizer::load(dir + "/tokenizer.json"), russ::Error);
}

TEST(BpeTokenizer, HostileGgufTokenizersAreRefused) {
  auto error_for = [](const std::string& name, std::map<std::string, GgufValue> kv) {
    return error_of([&] { bpe_from_gguf(GgufFile::open(tokenizer_gguf(name, std::move(kv)))); });
  };
  EXPECT_NE(error_for("spm", {{"tokenizer.ggml.model", gguf_str("llama")}}).find("not byte-level BPE"), std::string::npos);
  EXPECT_NE(error_for("pre", {{"tokenizer.ggml.pre", gguf_str("martian")}}).find("pre-tokenizer 'martian'"), std::string::npos);
  EXPECT_NE(error_for("types", {{"tokenizer.ggml.token_type", gguf_ints({1, 1})}}).find("tokenizer.ggml.token_type"),
            std::string::npos);
  EXPECT_NE(error_for("merge", {{"tokenizer.ggml.merges", gguf_strs({"q zz"})}}).find("not in the vocabulary"), std::string::npos);
  EXPECT_NE(error_for("eos", {{"tokenizer.ggml.eos_token_id", gguf_u32(1 << 30)}}).find("tokenizer.ggml.eos_token_id"), std::string::npos);
  EXPECT_NE(error_for("utf8", {{"tokenizer.ggml.tokens", gguf_strs({"a", "\xff"})}}).find("not valid UTF-8"),
            std::string::npos);
}

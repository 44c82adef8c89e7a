// GGUF: dequantisation bit for bit against PyPI's gguf package, metadata round trips, the model mapping (Q/K
// permutation, export → load identical logits) and every class of hostile file a clean russ::Error.
#include <gtest/gtest.h>

#include <openssl/evp.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "common/error.h"
#include "common/files.h"
#include "model/gguf.h"
#include "model/gguf_model.h"
#include "tests/model/test_util.h"

using namespace russ::model;

namespace {

const std::string kData = std::string(RUSS_TEST_DATA) + "/gguf";

std::string smollm2_path() {
  return std::string(RUSS_TEST_DATA) + "/../../models/smollm2/SmolLM2-135M-Instruct.Q4_1.gguf";
}

std::string sha256_of(const void* p, size_t n) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_Digest(p, n, md, &len, EVP_sha256(), nullptr);
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned i = 0; i < len; ++i) {
    out += hex[md[i] >> 4];
    out += hex[md[i] & 15];
  }
  return out;
}

// A small valid file: a few metadata entries of several types and two tensors.
std::string small_file() {
  const std::string path = russ::model::testing::temp_dir("gguf_small") + "/s.gguf";
  GgufValue arr = GgufValue::strings_array({"a", "bc", ""});
  GgufValue ints;
  ints.type = GgufType::Array;
  ints.elem_type = GgufType::Int32;
  ints.ints = {1, -2, 3};
  std::vector<float> w(2 * 32, 0.5f), b(32, -1.0f);
  write_gguf(path, {{"general.architecture", GgufValue::string("llama")}, {"k.u32", GgufValue::u32(7)}, {"k.strs", arr}, {"k.ints", ints}},
             {{"w", {2, 32}, 0, std::string(reinterpret_cast<char*>(w.data()), w.size() * 4)},
              {"b", {32}, 0, std::string(reinterpret_cast<char*>(b.data()), b.size() * 4)}});
  return russ::read_file(path);
}

void expect_refused(const std::string& bytes, const std::string& needle) {
  try {
    GgufFile::parse(bytes.data(), bytes.size(), "bad.gguf");
    FAIL() << "accepted a hostile file (" << needle << ")";
  } catch (const russ::Error& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("bad.gguf"), std::string::npos) << e.what();
  }
}

template <typename T>
void poke(std::string& s, size_t off, T v) {
  std::memcpy(s.data() + off, &v, sizeof(T));
}

// Offset of the first byte after the header's counts (24): where the first metadata key's length is.
constexpr size_t kFirstKey = 24;

}  // namespace

TEST(Gguf, DequantisesEveryTypeBitForBitAsPyPIsGgufPackage) {
  const GgufFile f = GgufFile::open(kData + "/dequant.gguf");
  int checked = 0;
  for (const char* type : {"F32", "F16", "BF16", "Q4_0", "Q4_1", "Q5_0", "Q5_1", "Q8_0", "Q4_K", "Q5_K", "Q6_K"}) {
    const GgufTensorInfo* t = f.find_tensor(type);
    const GgufTensorInfo* ref = f.find_tensor(std::string(type) + ".ref");
    ASSERT_TRUE(t && ref) << type;
    EXPECT_EQ(ggml_type_name(t->type), type);
    const auto got = f.dequantize(*t);
    const auto want = f.dequantize(*ref);
    ASSERT_EQ(got.size(), want.size()) << type;
    EXPECT_EQ(std::memcmp(got.data(), want.data(), got.size() * 4), 0) << type << " differs from gguf-py";
    ++checked;
  }
  EXPECT_EQ(checked, 11);
}

TEST(Gguf, HalfConversionsRoundTripAndRoundToNearestEven) {
  for (uint32_t h = 0; h < 0x10000; ++h) {
    const float f = half_to_float(static_cast<uint16_t>(h));
    if (std::isnan(f)) continue;
    ASSERT_EQ(float_to_half(f), h) << h;
  }
  EXPECT_EQ(float_to_half(1.0f + 1.0f / 2048), 0x3C00);   // a tie rounds to even (down)
  EXPECT_EQ(float_to_half(1.0f + 3.0f / 2048), 0x3C02);   // a tie rounds to even (up)
  EXPECT_EQ(float_to_half(65520.0f), 0x7C00);             // rounds up past the largest half: inf
  EXPECT_EQ(float_to_half(65519.0f), 0x7BFF);
  EXPECT_EQ(float_to_half(std::ldexp(1.0f, -25)), 0x0000);  // half the smallest subnormal: ties to zero
  EXPECT_EQ(float_to_half(std::ldexp(1.5f, -25)), 0x0001);
}

TEST(Gguf, WriterEncodingsMatchGgufPyAndNumpyBitForBit) {
  // The same float32 input quantised to Q8_0 by gguf-py and rounded to float16 by numpy (scripts/make_gguf_fixtures.py).
  const GgufFile f = GgufFile::open(kData + "/dequant.gguf");
  const auto src = f.dequantize(*f.find_tensor("encode.source"));
  const GgufTensorInfo* q = f.find_tensor("encode.q8_0");
  const GgufTensorInfo* h = f.find_tensor("encode.f16");
  ASSERT_TRUE(q && h);
  const std::string mine = ggml_quantize_q8_0(src.data(), static_cast<int64_t>(src.size()));
  ASSERT_EQ(mine.size(), q->bytes);
  EXPECT_EQ(std::memcmp(mine.data(), f.tensor_data(*q), mine.size()), 0) << "Q8_0 differs from gguf-py's quantize";
  int64_t same = 0;
  for (size_t i = 0; i < src.size(); ++i) {
    uint16_t ref;
    std::memcpy(&ref, f.tensor_data(*h) + 2 * i, 2);
    same += float_to_half(src[i]) == ref;
  }
  EXPECT_EQ(same, static_cast<int64_t>(src.size())) << "float16 rounding differs from numpy's";
  std::vector<float> zeros(32, 0.0f);
  EXPECT_EQ(ggml_quantize_q8_0(zeros.data(), 32), std::string(34, '\0'));
}

TEST(Gguf, MetadataAndTensorsRoundTripThroughTheWriter) {
  const std::string bytes = small_file();
  const GgufFile f = GgufFile::parse(bytes.data(), bytes.size(), "mem");
  EXPECT_EQ(f.version(), 3u);
  EXPECT_EQ(f.keys(), (std::vector<std::string>{"general.architecture", "k.u32", "k.strs", "k.ints"}));
  EXPECT_EQ(f.get_string("general.architecture"), "llama");
  EXPECT_EQ(f.get_int("k.u32"), 7);
  EXPECT_EQ(f.get_strings("k.strs"), (std::vector<std::string>{"a", "bc", ""}));
  EXPECT_EQ(f.get_ints("k.ints"), (std::vector<int64_t>{1, -2, 3}));
  EXPECT_EQ(f.get_int_or("missing", 5), 5);
  EXPECT_THROW(f.get_string("k.u32"), russ::Error);
  EXPECT_THROW(f.get_int("missing"), russ::Error);
  ASSERT_EQ(f.tensors().size(), 2u);
  EXPECT_EQ(f.tensors()[0].torch_shape(), (std::vector<int64_t>{2, 32}));
  EXPECT_EQ(f.tensors()[1].offset % 32, 0u);
  EXPECT_EQ(f.dequantize(*f.find_tensor("b"))[31], -1.0f);
}

TEST(Gguf, EveryTruncationOfAValidFileIsACleanError) {
  const std::string bytes = small_file();
  for (size_t n = 0; n < bytes.size(); ++n) {
    const std::string cut = bytes.substr(0, n);
    try {
      GgufFile::parse(cut.data(), cut.size(), "cut.gguf");
      ADD_FAILURE() << "a file cut to " << n << " of " << bytes.size() << " bytes was accepted";
    } catch (const russ::Error& e) {
      EXPECT_NE(std::string(e.what()).find("cut.gguf"), std::string::npos);
    }
  }
}

TEST(Gguf, LyingCountsAndSizesAreRefusedBeforeAllocation) {
  const std::string good = small_file();
  std::string s = good;
  poke<uint64_t>(s, 8, 1ull << 60);  // tensor count
  expect_refused(s, "tensors");
  s = good;
  poke<uint64_t>(s, 16, 1ull << 60);  // metadata count
  expect_refused(s, "metadata entries");
  s = good;
  poke<uint64_t>(s, kFirstKey, 1ull << 40);  // first key's length
  expect_refused(s, "claims");
  s = good;
  poke<uint64_t>(s, kFirstKey, 1000000);  // a key longer than the file
  expect_refused(s, "truncated");
  // The string array: find "k.strs" and lie about its element count.
  const size_t at = good.find("k.strs") + 6;
  s = good;
  poke<uint32_t>(s, at, 9);               // value type: array
  poke<uint32_t>(s, at + 4, 8);           // elements: strings
  poke<uint64_t>(s, at + 8, 1ull << 50);  // count
  expect_refused(s, "cannot fit");
}

TEST(Gguf, UnknownTypesVersionsAndShapesAreRefused) {
  const std::string good = small_file();
  std::string s = good;
  s[0] = 'X';
  expect_refused(s, "magic");
  s = good;
  poke<uint32_t>(s, 4, 1);
  expect_refused(s, "version 1");
  s = good;
  poke<uint32_t>(s, 4, 0x03000000);
  expect_refused(s, "big-endian");
  const size_t type_at = good.find("general.architecture") + 20;
  s = good;
  poke<uint32_t>(s, type_at, 13);
  expect_refused(s, "unknown metadata value type");
  // Tensor "w": name, n_dims, dims..., type, offset.
  const size_t w_at = good.rfind(std::string("\x01\0\0\0\0\0\0\0w", 9)) + 9;
  s = good;
  poke<uint32_t>(s, w_at, 0);
  expect_refused(s, "dimensions");
  s = good;
  poke<uint32_t>(s, w_at, 5);
  expect_refused(s, "dimensions");
  s = good;
  poke<int64_t>(s, w_at + 4, -32);
  expect_refused(s, "dimension -32");
  s = good;
  poke<int64_t>(s, w_at + 4, 1ll << 40);
  poke<int64_t>(s, w_at + 12, 1ll << 40);
  expect_refused(s, "overflows");
  s = good;
  poke<uint32_t>(s, w_at + 20, 77);
  expect_refused(s, "cannot read");
  s = good;
  poke<uint32_t>(s, w_at + 20, static_cast<uint32_t>(GgmlType::Q4_0));  // 32 elements a row fits one block...
  poke<int64_t>(s, w_at + 4, 33);                                        // ...33 does not
  expect_refused(s, "not a multiple");
  s = good;
  poke<uint64_t>(s, w_at + 24, 1ull << 40);
  expect_refused(s, "past the end");
  s = good;
  poke<uint64_t>(s, w_at + 24, 3);
  expect_refused(s, "not aligned");
}

TEST(Gguf, OverlappingAndDuplicateTensorsAreRefused) {
  const std::string path = russ::model::testing::temp_dir("gguf_dup") + "/d.gguf";
  std::vector<float> w(32, 1.0f);
  const std::string blob(reinterpret_cast<char*>(w.data()), 128);
  write_gguf(path, {}, {{"a", {32}, 0, blob}, {"b", {32}, 0, blob}});
  std::string s = russ::read_file(path);
  const size_t b_at = s.find(std::string("\x01\0\0\0\0\0\0\0b", 9)) + 9;
  std::string o = s;
  poke<uint64_t>(o, b_at + 4 + 8 + 4, 32);  // b starts inside a
  expect_refused(o, "overlap");
  std::string d = s;
  d[b_at - 1] = 'a';
  expect_refused(d, "appears twice");
}

TEST(Gguf, RandomCorruptionNeverCrashes) {
  const std::string good = small_file();
  std::mt19937_64 rng(7);
  int refused = 0;
  for (int it = 0; it < 3000; ++it) {
    std::string s = good;
    const int flips = 1 + static_cast<int>(rng() % 4);
    for (int k = 0; k < flips; ++k) s[rng() % s.size()] = static_cast<char>(rng());
    try {
      const GgufFile f = GgufFile::parse(s.data(), s.size(), "fuzz.gguf");
      for (const auto& t : f.tensors()) (void)f.dequantize(t);
    } catch (const russ::Error&) {
      ++refused;
    }
  }
  EXPECT_GT(refused, 0);
}

TEST(Gguf, NonRegularFilesAreRefused) {
  EXPECT_THROW(GgufFile::open(russ::model::testing::temp_dir("gguf_dir")), russ::Error);
  EXPECT_THROW(GgufFile::open("/nonexistent/x.gguf"), russ::Error);
}

TEST(GgufModel, PermutationIsLlamaCppsAndItsInverse) {
  // HF rows j and j + d/2 of a head become GGUF rows 2j and 2j + 1.
  const int64_t heads = 2, head_dim = 4;
  const auto w = torch::arange(heads * head_dim, torch::kFloat32).reshape({heads * head_dim, 1});
  const auto p = gguf_permute_qk(w, heads).flatten();
  EXPECT_TRUE(torch::equal(p, torch::tensor({0.f, 2.f, 1.f, 3.f, 4.f, 6.f, 5.f, 7.f})));
  EXPECT_TRUE(torch::equal(gguf_unpermute_qk(gguf_permute_qk(w, heads), heads), w));
}

namespace {

std::string tokenizer_gguf(int64_t vocab) {
  const std::string path = russ::model::testing::temp_dir("gguf_tok") + "/tok.gguf";
  std::vector<std::string> tokens;
  for (int64_t i = 0; i < vocab; ++i) tokens.push_back("t" + std::to_string(i));
  write_gguf(path, {{"tokenizer.ggml.model", GgufValue::string("gpt2")}, {"tokenizer.ggml.tokens", GgufValue::strings_array(tokens)}}, {});
  return path;
}

void export_then_load_gives_the_same_logits(const std::string& type, const std::string& gguf_type, double tol) {
  CausalLM m(russ::model::testing::tiny_config(type));
  m->init_weights(11);
  m->eval();
  const std::string path = russ::model::testing::temp_dir("gguf_export_" + type + gguf_type) + "/m.gguf";
  GgufExportOptions opt;
  opt.type = gguf_type;
  opt.tokenizer_gguf = tokenizer_gguf(m->config().vocab_size);
  export_gguf(m, path, opt);
  CausalLM back = load_gguf_model(path);
  const ModelConfig& c = back->config();
  EXPECT_EQ(c.model_type, type);
  EXPECT_EQ(c.num_key_value_heads, m->config().num_key_value_heads);
  EXPECT_EQ(c.head_dim, m->config().head_dim);
  EXPECT_EQ(c.tie_word_embeddings, m->config().tie_word_embeddings);
  const auto ids = torch::tensor({{3, 17, 5, 99, 42, 7, 1}}, torch::kInt64);
  torch::NoGradGuard ng;
  const auto a = m->forward(ids), b = back->forward(ids);
  EXPECT_LE((a - b).abs().max().item<double>(), tol) << type << " " << gguf_type;
}

}  // namespace

TEST(GgufModel, ExportedLlamaLoadsBackWithIdenticalLogits) { export_then_load_gives_the_same_logits("llama", "f32", 0.0); }
TEST(GgufModel, ExportedQwen3LoadsBackWithIdenticalLogits) { export_then_load_gives_the_same_logits("qwen3", "f32", 0.0); }
TEST(GgufModel, F16AndQ8_0ExportsStayClose) {
  export_then_load_gives_the_same_logits("llama", "f16", 2e-3);
  export_then_load_gives_the_same_logits("llama", "q8_0", 3e-2);
}

TEST(GgufModel, MetadataThatDisagreesWithTheTensorsIsRefusedBeforeAllocation) {
  CausalLM m(russ::model::testing::tiny_config("llama"));
  m->init_weights(1);
  const std::string dir = russ::model::testing::temp_dir("gguf_lie");
  GgufExportOptions opt;
  opt.type = "f32";
  opt.tokenizer_gguf = tokenizer_gguf(m->config().vocab_size);
  export_gguf(m, dir + "/m.gguf", opt);
  // Rewrite block_count to a huge number: the tensor table has 2 layers, so the config is refused by name.
  std::string s = russ::read_file(dir + "/m.gguf");
  const size_t at = s.find("llama.block_count") + std::string("llama.block_count").size() + 4;
  for (const uint32_t lie : {1000u, 1000000u}) {  // within the config bound (the tensor table refuses it) and beyond
    poke<uint32_t>(s, at, lie);
    try {
      const GgufFile f = GgufFile::parse(s.data(), s.size(), "lie.gguf");
      gguf_model_config(f);
      FAIL() << "accepted " << lie << " layers with 2 in the file";
    } catch (const russ::Error& e) {
      const std::string w = e.what();
      EXPECT_TRUE(w.find("block_count is " + std::to_string(lie)) != std::string::npos ||
                  w.find("'num_hidden_layers' = " + std::to_string(lie) + " is beyond") != std::string::npos)
          << w;
      EXPECT_NE(w.find("lie.gguf"), std::string::npos) << w;
    }
  }
}

// The real SmolLM2 file (fetched by scripts/setup.sh; skipped where it was not).
TEST(GgufSmolLM2, EveryTensorDequantisesAsGgufPyDoes) {
  if (!std::filesystem::exists(smollm2_path())) GTEST_SKIP() << "models/smollm2 not fetched (scripts/fetch_model.sh)";
  const auto ref = nlohmann::json::parse(russ::read_file(kData + "/smollm2_dequant.json"))["tensors"];
  const GgufFile f = GgufFile::open(smollm2_path());
  ASSERT_EQ(f.tensors().size(), ref.size());
  for (const auto& t : f.tensors()) {
    ASSERT_TRUE(ref.contains(t.name)) << t.name;
    EXPECT_EQ(ggml_type_name(t.type), ref[t.name]["type"].get<std::string>()) << t.name;
    EXPECT_EQ(t.torch_shape(), ref[t.name]["shape"].get<std::vector<int64_t>>()) << t.name;
    const auto v = f.dequantize(t);
    EXPECT_EQ(sha256_of(v.data(), v.size() * 4), ref[t.name]["sha256"].get<std::string>()) << t.name;
  }
}

TEST(GgufSmolLM2, ConfigIsTheLlamaShapeOfSmolLM2) {
  if (!std::filesystem::exists(smollm2_path())) GTEST_SKIP() << "models/smollm2 not fetched (scripts/fetch_model.sh)";
  const GgufFile f = GgufFile::open(smollm2_path());
  const ModelConfig c = gguf_model_config(f);
  EXPECT_EQ(c.model_type, "llama");
  EXPECT_EQ(c.num_hidden_layers, 30);
  EXPECT_EQ(c.hidden_size, 576);
  EXPECT_EQ(c.num_attention_heads, 9);
  EXPECT_EQ(c.num_key_value_heads, 3);
  EXPECT_EQ(c.head_dim, 64);
  EXPECT_EQ(c.intermediate_size, 1536);
  EXPECT_EQ(c.vocab_size, 49152);
  EXPECT_TRUE(c.tie_word_embeddings);
  EXPECT_DOUBLE_EQ(c.rope_theta, 100000.0);
}

// transformers (4.46, loading the same GGUF, float32) against russ: per position the argmax, the maximum logit and
// the next token's logit, and every logit at each prompt's last position (scripts/make_gguf_fixtures.py --logits).
TEST(GgufSmolLM2, LogitsAgreeWithTransformersWithin1e3) {
  if (!std::filesystem::exists(smollm2_path())) GTEST_SKIP() << "models/smollm2 not fetched (scripts/fetch_model.sh)";
  const auto fx = nlohmann::json::parse(russ::read_file(kData + "/smollm2_logits.json"));
  const std::string last = russ::read_file(kData + "/smollm2_logits.last.f32");
  CausalLM m = load_gguf_model(smollm2_path());
  torch::NoGradGuard ng;
  const int64_t vocab = m->config().vocab_size;
  ASSERT_EQ(last.size(), fx["prompts"].size() * vocab * 4);
  double worst = 0;
  int64_t top1_same = 0, positions = 0;
  for (size_t k = 0; k < fx["prompts"].size(); ++k) {
    const auto& p = fx["prompts"][k];
    const auto ids = p["ids"].get<std::vector<int64_t>>();
    const auto lg = m->forward(torch::tensor(ids).unsqueeze(0))[0].contiguous();
    for (size_t i = 0; i < ids.size(); ++i) {
      const int64_t nxt = i + 1 < ids.size() ? ids[i + 1] : ids[0];
      worst = std::max(worst, std::abs(lg[i].max().item<double>() - p["max_logit"][i].get<double>()));
      worst = std::max(worst, std::abs(lg[i][nxt].item<double>() - p["next_logit"][i].get<double>()));
      top1_same += lg[i].argmax().item<int64_t>() == p["top1"][i].get<int64_t>();
      ++positions;
    }
    const auto ref = torch::from_blob(const_cast<char*>(last.data()) + k * vocab * 4, {vocab}, torch::kFloat32);
    worst = std::max(worst, (lg[static_cast<int64_t>(ids.size()) - 1] - ref).abs().max().item<double>());
  }
  EXPECT_LE(worst, 1e-3) << "max |Δlogit| against transformers";
  EXPECT_EQ(top1_same, positions);
}

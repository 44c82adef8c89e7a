// Transformer: parity with the reference forward (Qwen3, Llama), KV-cache decoding == full forward (also for
// left-padded batches and for independent rows of different lengths), and the LoRA contract (merged == unmerged, adapters off == base, gradients only on LoRA).
#include <gtest/gtest.h>

#include <fstream>
#include <thread>

#include "common/error.h"
#include "model/checkpoint.h"
#include "model/runtime.h"

#include <ATen/autocast_mode.h>
#include "model/transformer.h"
#include "tests/model/test_util.h"

using namespace russ::model;
using russ::model::testing::tiny_config;

namespace {

double max_abs(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).abs().max().item<double>(); }

CausalLM random_model(const ModelConfig& c, uint64_t seed = 1, double std = 0.2) {
  CausalLM m(c);
  m->init_weights(seed, std);
  m->eval();
  return m;
}

// Gives every LoRA B a non-zero value so the adapters change the output.
void randomize_lora(CausalLM& m, uint64_t seed) {
  torch::NoGradGuard g;
  torch::manual_seed(seed);
  for (auto& p : m->lora_parameters()) p.normal_(0.0, 0.1);
}

void check_parity(const std::string& name) {
  const std::string dir = std::string(RUSS_TEST_DATA) + "/model/" + name;
  CausalLM m = load_pretrained(dir);
  std::ifstream in(dir + "/expected_logits.json");
  const auto ref = nlohmann::json::parse(in);
  const auto ids_v = ref["ids"].get<std::vector<std::vector<int64_t>>>();
  const int64_t B = ids_v.size(), L = ids_v[0].size();
  torch::Tensor ids = torch::empty({B, L}, torch::kInt64);
  for (int64_t b = 0; b < B; ++b)
    for (int64_t i = 0; i < L; ++i) ids[b][i] = ids_v[b][i];
  const auto exp_v = ref["logits"].get<std::vector<std::vector<std::vector<float>>>>();
  torch::Tensor expected = torch::empty({B, L, m->config().vocab_size});
  for (int64_t b = 0; b < B; ++b)
    for (int64_t i = 0; i < L; ++i) expected[b][i] = torch::tensor(exp_v[b][i]);
  torch::NoGradGuard g;
  const torch::Tensor logits = m->forward(ids);
  EXPECT_GT(expected.abs().max().item<double>(), 0.5) << "fixture logits are too flat to test anything";
  EXPECT_LE(max_abs(logits, expected), 1e-4) << name;
}

}  // namespace

TEST(Transformer, Qwen3LogitsMatchTheReferenceForward) { check_parity("tiny_qwen3"); }

TEST(Transformer, LlamaShardedBf16CheckpointMatchesTheReferenceForward) { check_parity("tiny_llama"); }

TEST(Transformer, KvCacheDecodingGivesTheFullForwardLogits) {
  for (const std::string type : {"qwen3", "llama"}) {
    CausalLM m = random_model(tiny_config(type));
    torch::NoGradGuard g;
    const torch::Tensor ids = torch::randint(0, 128, {2, 12}, torch::kInt64);
    const torch::Tensor full = m->forward(ids);
    KvCache cache = m->new_cache(2, 16);
    std::vector<torch::Tensor> steps = {m->logits(m->forward_cached(ids.narrow(1, 0, 5), cache))};  // chunked prefill
    for (int64_t t = 5; t < 12; ++t) steps.push_back(m->logits(m->forward_cached(ids.narrow(1, t, 1), cache)));
    EXPECT_LE(max_abs(torch::cat(steps, 1), full), 1e-5) << type;
  }
}

TEST(Transformer, LeftPaddedBatchMatchesEachRowAlone) {
  CausalLM m = random_model(tiny_config());
  torch::NoGradGuard g;
  const torch::Tensor a = torch::randint(0, 128, {1, 9}, torch::kInt64);
  const torch::Tensor b = torch::randint(0, 128, {1, 5}, torch::kInt64);
  torch::Tensor ids = torch::zeros({2, 9}, torch::kInt64), mask = torch::zeros({2, 9}, torch::kInt64);
  ids[0] = a[0];
  mask[0].fill_(1);
  ids[1].narrow(0, 4, 5).copy_(b[0]);
  mask[1].narrow(0, 4, 5).fill_(1);
  // Full forward with the mask, and cached decoding of two more tokens per row.
  const torch::Tensor batched = m->forward(ids, mask);
  EXPECT_LE(max_abs(batched[0], m->forward(a)[0]), 1e-5);
  EXPECT_LE(max_abs(batched[1].narrow(0, 4, 5), m->forward(b)[0]), 1e-5);
  KvCache cache = m->new_cache(2, 12);
  m->forward_cached(ids, cache, mask);
  const torch::Tensor next = torch::randint(0, 128, {2, 1}, torch::kInt64);
  const torch::Tensor step = m->logits(m->forward_cached(next, cache)).squeeze(1);
  EXPECT_LE(max_abs(step[0], m->forward(torch::cat({a, next.narrow(0, 0, 1)}, 1))[0][-1]), 1e-5);
  EXPECT_LE(max_abs(step[1], m->forward(torch::cat({b, next.narrow(0, 1, 1)}, 1))[0][-1]), 1e-5);
}

TEST(Transformer, ChunkedAttentionGivesTheSameLogitsAndGradients) {
  // Same logits at every real position and the same gradients of a loss over real positions; the outputs at
  // left-padding positions (which attend to nothing) are meaningless either way and left out.
  CausalLM m = random_model(tiny_config());
  const torch::Tensor ids = torch::randint(0, 128, {2, 70}, torch::TensorOptions().dtype(torch::kInt64));
  torch::Tensor mask = torch::ones({2, 70}, torch::kInt64);
  mask.narrow(1, 0, 9).select(0, 1).fill_(0);  // row 1 left-padded
  auto run = [&](int64_t chunk_elements, const torch::Tensor& attention_mask) {
    const int64_t before = attention_chunk_elements();
    set_attention_chunk_elements(chunk_elements);
    m->zero_grad();
    const torch::Tensor real = (attention_mask.defined() ? attention_mask : torch::ones({2, 70}, torch::kInt64))
                                   .to(torch::kFloat32).unsqueeze(-1);
    const torch::Tensor logits = m->forward(ids, attention_mask) * real;
    logits.pow(2).mean().backward();
    set_attention_chunk_elements(before);
    std::vector<torch::Tensor> grads;
    for (const auto& p : m->parameters()) grads.push_back(p.grad().clone());
    return std::make_pair(logits.detach(), grads);
  };
  for (const torch::Tensor& am : {torch::Tensor(), mask}) {
    const auto whole = run(int64_t(1) << 30, am);
    const auto chunked = run(2 * 4 * 32 * 70, am);  // 32-query chunks of 70 keys, 3 chunks, the last one short
    EXPECT_TRUE(torch::allclose(whole.first, chunked.first, 1e-5, 1e-5))
        << "max |diff| " << (whole.first - chunked.first).abs().max().item<double>() << " padded " << am.defined();
    for (size_t i = 0; i < whole.second.size(); ++i)
      EXPECT_TRUE(torch::allclose(whole.second[i], chunked.second[i], 1e-5, 1e-6)) << "parameter " << i;
  }
}

TEST(Transformer, RowsOfDifferentLengthsDecodeAsEachSequenceAlone) {
  // Three independent sequences in one cache: each row prefilled on its own (the third in two chunks, as a
  // conversation that grows), then decoded together, one token per listed row at its own length, in an order
  // that is not the row order and with one row left out of a step (a finished row costs nothing).
  for (const std::string type : {"qwen3", "llama"}) {
    CausalLM m = random_model(tiny_config(type));
    torch::NoGradGuard g;
    const std::vector<int64_t> lens = {9, 3, 14};
    std::vector<torch::Tensor> seqs;
    for (int64_t n : lens) seqs.push_back(torch::randint(0, 128, {1, n + 2}, torch::kInt64));
    KvCache cache = m->new_cache(3, 20);
    m->prefill_row(seqs[0].narrow(1, 0, 9), cache, 0, 0);
    m->prefill_row(seqs[1].narrow(1, 0, 3), cache, 1, 0);
    m->prefill_row(seqs[2].narrow(1, 0, 6), cache, 2, 0);
    const torch::Tensor mid = m->logits(m->prefill_row(seqs[2].narrow(1, 6, 8), cache, 2, 6));
    EXPECT_LE(max_abs(mid[0], m->forward(seqs[2].narrow(1, 0, 14))[0].narrow(0, 6, 8)), 1e-5) << type;
    auto token = [&](int r, int64_t i) { return seqs[static_cast<size_t>(r)][0][i].item<int64_t>(); };
    auto expect_rows = [&](const torch::Tensor& step, const std::vector<int64_t>& rows, const std::vector<int64_t>& at) {
      for (size_t k = 0; k < rows.size(); ++k) {
        const torch::Tensor ref = m->forward(seqs[static_cast<size_t>(rows[k])].narrow(1, 0, at[k] + 1))[0][-1];
        EXPECT_LE(max_abs(step[static_cast<int64_t>(k)], ref), 1e-5) << type << " row " << rows[k];
      }
    };
    const std::vector<int64_t> rows1 = {2, 0, 1}, at1 = {14, 9, 3};
    const torch::Tensor ids1 = torch::tensor({token(2, 14), token(0, 9), token(1, 3)}, torch::kInt64);
    expect_rows(m->logits(m->decode_rows(ids1, cache, rows1, at1)), rows1, at1);
    const std::vector<int64_t> rows2 = {0, 2}, at2 = {10, 15};  // row 1 sits this step out
    const torch::Tensor ids2 = torch::tensor({token(0, 10), token(2, 15)}, torch::kInt64);
    expect_rows(m->logits(m->decode_rows(ids2, cache, rows2, at2)), rows2, at2);
    EXPECT_THROW(m->decode_rows(ids2, cache, {0, 2}, {10, 20}), russ::Error) << "past the capacity";
  }
}

TEST(Transformer, ThreadsSharingAModelGrowItsPositionTablesSafely) {
  // Forked evaluation policies share one model; each thread prefills a row at ever later positions, so the
  // rotary tables grow (256 → … → 16k) while the other threads read them. Every result equals the one computed
  // alone (an unguarded growth crashed `russ eval --workers 2` with "index out of range").
  const std::vector<int64_t> at = {100, 300, 700, 1500, 3100, 6300, 12700};
  const torch::Tensor ids = torch::tensor({{5, 7, 11}}, torch::kInt64);
  auto run_row = [&](CausalLM& m, int64_t length) {
    KvCache cache = m->new_cache(1, length + 3);
    for (auto& t : cache.k) t.zero_();  // the earlier cells stand for a conversation: zeros, the same every time
    for (auto& t : cache.v) t.zero_();
    return m->prefill_row(ids, cache, 0, length);
  };
  CausalLM alone = random_model(tiny_config());
  std::vector<torch::Tensor> ref;
  {
    torch::NoGradGuard g;
    for (int64_t n : at) ref.push_back(run_row(alone, n));
  }
  for (int round = 0; round < 8; ++round) {
    CausalLM m = random_model(tiny_config());  // fresh tables each round
    std::vector<std::thread> threads;
    std::vector<double> worst(4, 0.0);
    for (int t = 0; t < 4; ++t)
      threads.emplace_back([&, t] {
        torch::NoGradGuard g;
        for (size_t i = 0; i < at.size(); ++i) {
          const size_t k = (i + static_cast<size_t>(t)) % at.size();  // threads ask for different lengths at once
          worst[static_cast<size_t>(t)] = std::max(worst[static_cast<size_t>(t)], max_abs(run_row(m, at[k]), ref[k]));
        }
      });
    for (auto& th : threads) th.join();
    for (int t = 0; t < 4; ++t) EXPECT_LE(worst[static_cast<size_t>(t)], 1e-6) << "round " << round << " thread " << t;
  }
}

TEST(Transformer, CacheOverflowIsAnError) {
  CausalLM m = random_model(tiny_config());
  torch::NoGradGuard g;
  KvCache cache = m->new_cache(1, 4);
  EXPECT_THROW(m->forward_cached(torch::zeros({1, 5}, torch::kInt64), cache), russ::Error);
}

TEST(Lora, MergedEqualsUnmergedAndUnmergeRestoresTheBase) {
  CausalLM m = random_model(tiny_config("llama"));
  torch::NoGradGuard g;
  const torch::Tensor ids = torch::randint(0, 128, {2, 7}, torch::kInt64);
  const torch::Tensor base = m->forward(ids);
  m->add_lora({8, 16.0});
  randomize_lora(m, 5);
  const torch::Tensor unmerged = m->forward(ids);
  EXPECT_GT(max_abs(unmerged, base), 1e-3) << "adapters had no effect";
  m->merge_lora();
  EXPECT_LE(max_abs(m->forward(ids), unmerged), 1e-4);
  m->unmerge_lora();
  EXPECT_LE(max_abs(m->forward(ids), unmerged), 1e-4);
  m->set_adapters_enabled(false);
  EXPECT_LE(max_abs(m->forward(ids), base), 1e-4) << "unmerge did not restore the base weights";
}

TEST(Lora, AdaptersOffEqualsTheBaseModel) {
  CausalLM m = random_model(tiny_config());
  torch::NoGradGuard g;
  const torch::Tensor ids = torch::randint(0, 128, {1, 6}, torch::kInt64);
  const torch::Tensor base = m->forward(ids);
  LoraConfig cfg;
  cfg.r = 4;
  cfg.target_modules = {"q_proj", "v_proj", "down_proj"};
  m->add_lora(cfg);
  randomize_lora(m, 9);
  EXPECT_GT(max_abs(m->forward(ids), base), 1e-3);
  m->set_adapters_enabled(false);
  EXPECT_TRUE(torch::equal(m->forward(ids), base));
  m->set_adapters_enabled(true);
  m->merge_lora();
  EXPECT_THROW(m->set_adapters_enabled(false), russ::Error);
}

TEST(Lora, GradientsReachOnlyTheLoraParameters) {
  CausalLM m = random_model(tiny_config("qwen3"));
  LoraConfig cfg;
  cfg.r = 4;
  cfg.dropout = 0.1;
  m->add_lora(cfg);
  randomize_lora(m, 2);
  m->train();
  const torch::Tensor ids = torch::randint(0, 128, {2, 8}, torch::kInt64);
  const torch::Tensor logits = m->forward(ids);
  torch::nn::functional::cross_entropy(logits.reshape({-1, 128}), ids.reshape({-1})).backward();
  int lora = 0;
  for (const auto& p : m->named_parameters()) {
    const bool is_lora = p.key().find(".lora_") != std::string::npos;
    EXPECT_EQ(p.value().requires_grad(), is_lora) << p.key();
    if (is_lora) {
      ++lora;
      ASSERT_TRUE(p.value().grad().defined()) << p.key();
      EXPECT_GT(p.value().grad().abs().sum().item<double>(), 0.0) << p.key();
    } else {
      EXPECT_FALSE(p.value().grad().defined()) << p.key();
    }
  }
  EXPECT_EQ(lora, 2 * 7 * 2);  // A and B on 7 linears x 2 layers
}

TEST(Lora, PeftScalingAndShapes) {
  CausalLM m = random_model(tiny_config());
  LoraConfig cfg;
  cfg.r = 4;
  cfg.alpha = 8;
  m->add_lora(cfg);
  for (auto& [path, lin] : m->linear_layers()) {
    EXPECT_EQ(lin->lora_A.sizes(), (std::vector<int64_t>{4, lin->in_features})) << path;
    EXPECT_EQ(lin->lora_B.sizes(), (std::vector<int64_t>{lin->out_features, 4})) << path;
    EXPECT_DOUBLE_EQ(lin->scaling, 2.0);
    EXPECT_EQ(lin->lora_B.abs().sum().item<double>(), 0.0) << "B must start at zero";
  }
  EXPECT_THROW(m->add_lora(cfg), russ::Error);
}

TEST(Transformer, HfParameterNamesAndGqaShapes) {
  ModelConfig c = tiny_config();
  c.num_attention_heads = 6;
  c.num_key_value_heads = 2;
  c.head_dim = 8;  // 6 * 8 = 48 != hidden 32: head_dim decoupled
  CausalLM m = random_model(c);
  std::map<std::string, std::vector<int64_t>> shapes;
  for (const auto& [n, t] : m->hf_state()) shapes[n] = t.sizes().vec();
  EXPECT_EQ(shapes.at("model.layers.1.self_attn.q_proj.weight"), (std::vector<int64_t>{48, 32}));
  EXPECT_EQ(shapes.at("model.layers.1.self_attn.k_proj.weight"), (std::vector<int64_t>{16, 32}));
  EXPECT_EQ(shapes.at("model.layers.1.self_attn.o_proj.weight"), (std::vector<int64_t>{32, 48}));
  EXPECT_EQ(shapes.at("model.layers.0.self_attn.q_norm.weight"), (std::vector<int64_t>{8}));
  EXPECT_FALSE(shapes.count("lm_head.weight")) << "tied embeddings have no lm_head";
  torch::NoGradGuard g;
  EXPECT_EQ(m->forward(torch::zeros({1, 3}, torch::kInt64)).sizes(), (std::vector<int64_t>{1, 3, 128}));
}

TEST(Transformer, Bf16ModelRunsAndStaysCloseToFp32) {
  CausalLM m = random_model(tiny_config(), 4, 0.1);
  CausalLM h(tiny_config(), torch::kBFloat16);
  {
    torch::NoGradGuard g;
    for (auto& [n, t] : h->hf_state()) {
      for (auto& [n2, t2] : m->hf_state())
        if (n == n2) t.copy_(t2);
    }
  }
  torch::NoGradGuard g;
  const torch::Tensor ids = torch::randint(0, 128, {1, 6}, torch::kInt64);
  const torch::Tensor a = m->forward(ids), b = h->forward(ids).to(torch::kFloat32);
  EXPECT_EQ(h->forward(ids).scalar_type(), torch::kBFloat16);
  EXPECT_LE(max_abs(a, b), 0.1);
}

TEST(Lora, Bf16AutocastIsOnlyTakenWhereTheCpuRunsItFast) {
  CausalLM m = random_model(tiny_config("qwen3"), 6, 0.05);
  const torch::Tensor ids = torch::randint(0, 128, {1, 4}, torch::kInt64);
  {
    CpuAutocastBf16 autocast(true);
    EXPECT_EQ(at::autocast::is_cpu_enabled(), cpu_has_fast_bf16());
    EXPECT_EQ(m->forward(ids).scalar_type(), cpu_has_fast_bf16() ? torch::kBFloat16 : torch::kFloat32);
  }
  EXPECT_FALSE(at::autocast::is_cpu_enabled());
  EXPECT_EQ(bf16_autocast_description(false), "off");
  EXPECT_EQ(bf16_autocast_description(true).rfind(cpu_has_fast_bf16() ? "on" : "off (fp32", 0), 0u);
}

TEST(Lora, Bf16AutocastGradientsFollowTheFp32Ones) {
  CausalLM m = random_model(tiny_config("qwen3"), 6, 0.05);
  m->add_lora({8, 16.0});
  randomize_lora(m, 3);
  const torch::Tensor ids = torch::randint(0, 128, {2, 16}, torch::kInt64);
  auto grads = [&](bool bf16) {
    for (auto& p : m->lora_parameters()) p.mutable_grad() = torch::Tensor();
    CpuAutocastBf16 autocast(bf16, /*only_if_fast=*/false);
    const torch::Tensor logits = m->forward(ids);
    if (bf16) EXPECT_EQ(logits.scalar_type(), torch::kBFloat16);
    torch::nn::functional::cross_entropy(logits.reshape({-1, 128}).to(torch::kFloat32), ids.reshape({-1})).backward();
    std::vector<torch::Tensor> g;
    for (auto& p : m->lora_parameters()) g.push_back(p.grad().flatten());
    return torch::cat(g);
  };
  const torch::Tensor g32 = grads(false), g16 = grads(true);
  EXPECT_FALSE(at::autocast::is_cpu_enabled()) << "the guard must restore the autocast state";
  const double cosine = (g32 * g16).sum().item<double>() / (g32.norm() * g16.norm()).item<double>();
  EXPECT_GT(cosine, 0.99);
}

// bench_model: the model-core figures of docs/performance.md on the default model size (ModelConfig defaults:
// hidden 256, 4 layers, 4 heads / 2 KV heads, head_dim 64, intermediate 768, vocab 4000), random weights.
//   bench_model train   [--steps N] [--autocast bf16]  forward + backward + AdamW on LoRA r16 (all linear), batch 8 x 256
//   bench_model decode  [--batch B] [--new N] greedy generation from 16-token prompts, tokens/s over all rows
//   bench_model kvcache [--new N]            256 tokens with the KV cache vs recomputing the prefix every step
// Common: --dtype float32|bfloat16 (decode, kvcache), --threads T (default 1), --malloc tuned|default (tcmalloc: LD_PRELOAD it and pass --malloc default).
// Prints one JSON line with the figure, the settings and the peak RSS.
#include <sys/resource.h>
#include <time.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>

#include "model/generate.h"
#include "model/runtime.h"
#include "model/transformer.h"

using namespace russ::model;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// CPU seconds of the whole process (all threads). On a shared machine wall time includes waiting for a core;
// with one intra-op and one OpenBLAS thread, tokens per CPU second is the single-core throughput.
double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}
double g_cpu_s = 0;  // CPU seconds of the last timed region

double peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

torch::ScalarType g_dtype = torch::kFloat32;  // --dtype: weights and activations of the decode benchmarks

bool g_smollm2 = false;     // --shape smollm2: SmolLM2-135M's shape (30 layers, hidden 576, vocab 49,152)
int64_t g_batch_train = 8, g_seq = 256;
double g_loss_fraction = 1.0;  // --loss-fraction: logits and loss on this share of positions (SFT: assistant tokens)

ModelConfig bench_config() {
  ModelConfig c;
  if (g_smollm2) {
    c.model_type = "llama";
    c.vocab_size = 49152;
    c.hidden_size = 576;
    c.intermediate_size = 1536;
    c.num_hidden_layers = 30;
    c.num_attention_heads = 9;
    c.num_key_value_heads = 3;
    c.head_dim = 64;
    c.qk_norm = false;
    c.rope_theta = 100000.0;
    c.rms_norm_eps = 1e-5;
    c.max_position_embeddings = 8192;
  }
  return c;
}

CausalLM default_model() {
  CausalLM m(bench_config(), g_dtype);
  m->init_weights(1);
  return m;
}

double bench_train(int steps, bool autocast_bf16) {
  CausalLM m = default_model();
  LoraConfig lc;
  lc.r = 16;
  lc.alpha = 32;
  m->add_lora(lc);
  m->train();
  torch::optim::AdamW opt(m->lora_parameters(), torch::optim::AdamWOptions(1e-3));
  const int64_t B = g_batch_train, L = g_seq, V = m->config().vocab_size;
  const torch::Tensor ids = torch::randint(0, V, {B, L + 1}, torch::kInt64);
  const torch::Tensor x = ids.narrow(1, 0, L), y = ids.narrow(1, 1, L);
  // The positions whose logits are taken: every k-th one (the loss fraction), as SFT takes the assistant tokens.
  const int64_t every = std::max<int64_t>(1, static_cast<int64_t>(1.0 / g_loss_fraction + 0.5));
  const torch::Tensor sel = torch::arange(0, B * L, every, torch::kInt64);
  CpuAutocastBf16 autocast(autocast_bf16);  // linear/matmul in bf16 (oneDNN, avx512_bf16), norms/softmax/loss fp32
  auto step = [&] {
    opt.zero_grad();
    const torch::Tensor h = m->hidden_states(x, torch::Tensor());
    const torch::Tensor logits = m->logits(h.reshape({-1, h.size(-1)}).index_select(0, sel)).to(torch::kFloat32);
    const torch::Tensor loss = torch::nn::functional::cross_entropy(logits, y.reshape({-1}).index_select(0, sel));
    loss.backward();
    opt.step();
  };
  for (int i = 0; i < (g_smollm2 ? 1 : 2); ++i) step();  // warm-up
  const auto t0 = Clock::now();
  const double c0 = cpu_seconds();
  for (int i = 0; i < steps; ++i) step();
  g_cpu_s = cpu_seconds() - c0;
  return double(B * L * steps) / seconds_since(t0);
}

double bench_decode(int batch, int new_tokens) {
  CausalLM m = default_model();
  m->eval();
  Generator gen(m, nullptr);
  GenerationOptions opt;
  opt.max_new_tokens = new_tokens;
  opt.eos_ids = {-1};
  std::vector<std::vector<int>> prompts(batch);
  for (int b = 0; b < batch; ++b)
    for (int i = 0; i < 16; ++i) prompts[b].push_back((b * 31 + i * 7) % 4000);
  gen.generate(prompts, opt);  // warm-up
  const auto t0 = Clock::now();
  const double c0 = cpu_seconds();
  const auto out = gen.generate(prompts, opt);
  g_cpu_s = cpu_seconds() - c0;
  size_t n = 0;
  for (const auto& o : out) n += o.tokens.size();
  return double(n) / seconds_since(t0);
}

// CPU seconds to produce `n` tokens at batch 1 from a 1-token prompt: cached vs full recomputation each step.
std::pair<double, double> bench_kvcache(int n) {
  CausalLM m = default_model();
  m->eval();
  c10::InferenceMode guard;
  const torch::Tensor first = torch::zeros({1, 1}, torch::kInt64);
  auto cached = [&] {
    KvCache cache = m->new_cache(1, n + 1);
    torch::Tensor next = first;
    for (int i = 0; i < n; ++i) next = m->logits(m->forward_cached(next, cache)).argmax(-1);
  };
  auto recompute = [&] {
    torch::Tensor seq = first;
    for (int i = 0; i < n; ++i) seq = torch::cat({seq, m->forward(seq).select(1, -1).argmax(-1, true)}, 1);
  };
  cached();
  double c0 = cpu_seconds();
  cached();
  const double with_cache = cpu_seconds() - c0;
  c0 = cpu_seconds();
  recompute();
  return {with_cache, cpu_seconds() - c0};
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_model train|decode|kvcache [--threads T] [--malloc tuned|default] ...\n");
    return 2;
  }
  const std::string mode = argv[1];
  RuntimeOptions ro;
  int steps = 10, batch = 1, new_tokens = 256;
  bool autocast_bf16 = false;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--threads") ro.threads = std::stoi(v);
    else if (k == "--malloc") ro.tune_malloc = v == "tuned";
    else if (k == "--steps") steps = std::stoi(v);
    else if (k == "--autocast") autocast_bf16 = v == "bf16";
    else if (k == "--dtype") g_dtype = dtype_from_name(v);
    else if (k == "--batch") batch = std::stoi(v);
    else if (k == "--new") new_tokens = std::stoi(v);
    else if (k == "--shape") g_smollm2 = v == "smollm2";
    else if (k == "--train-batch") g_batch_train = std::stoi(v);
    else if (k == "--seq") g_seq = std::stoi(v);
    else if (k == "--loss-fraction") g_loss_fraction = std::stod(v);
    else {
      std::fprintf(stderr, "unknown option %s\n", k.c_str());
      return 2;
    }
  }
  const std::string runtime = configure_runtime(ro);
  const char* preload = std::getenv("LD_PRELOAD");
  const std::string alloc = preload && std::strstr(preload, "tcmalloc") ? "tcmalloc" : "glibc";
  if (mode == "train") {
    const double tps = bench_train(steps, autocast_bf16);
    std::printf("{\"bench\": \"train_lora_r16\", \"tokens_per_s\": %.0f, \"tokens_per_cpu_s\": %.0f, \"precision\": \"%s\", \"runtime\": \"%s\", "
                "\"allocator\": \"%s\", \"shape\": \"%s\", \"batch\": %lld, \"seq\": %lld, \"loss_fraction\": %.2f, \"peak_rss_mib\": %.0f}\n", tps,
                steps * g_batch_train * g_seq / g_cpu_s, autocast_bf16 ? "autocast-bf16" : "fp32",
                runtime.c_str(), alloc.c_str(), g_smollm2 ? "smollm2" : "default", (long long)g_batch_train, (long long)g_seq,
                g_loss_fraction, peak_rss_mib());
  } else if (mode == "decode") {
    const double tps = bench_decode(batch, new_tokens);
    std::printf("{\"bench\": \"decode\", \"batch\": %d, \"new_tokens\": %d, \"tokens_per_s\": %.0f, \"tokens_per_cpu_s\": %.0f, \"dtype\": \"%s\", "
                "\"runtime\": \"%s\", \"allocator\": \"%s\", \"peak_rss_mib\": %.0f}\n", batch, new_tokens, tps, batch * new_tokens / g_cpu_s,
                dtype_name(g_dtype).c_str(), runtime.c_str(), alloc.c_str(), peak_rss_mib());
  } else if (mode == "kvcache") {
    const auto [c, r] = bench_kvcache(new_tokens);
    std::printf("{\"bench\": \"kvcache\", \"tokens\": %d, \"cached_cpu_s\": %.3f, \"recompute_cpu_s\": %.3f, \"speedup\": %.1f, "
                "\"dtype\": \"%s\", \"runtime\": \"%s\", \"peak_rss_mib\": %.0f}\n", new_tokens, c, r, r / c,
                dtype_name(g_dtype).c_str(), runtime.c_str(), peak_rss_mib());
  } else {
    std::fprintf(stderr, "unknown mode %s\n", mode.c_str());
    return 2;
  }
  return 0;
}

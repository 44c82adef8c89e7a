// Qwen3/Llama decoder forward (HF modeling_qwen3.py semantics), LoRA linear layers and the KV-cache path.
#include "model/transformer.h"

#include <atomic>
#include <cmath>

#include <ATen/CPUGeneratorImpl.h>

#include "common/error.h"

namespace russ::model {

namespace {

// y = x Wᵀ + b. A single-row fp32 input goes through gemv: OpenBLAS's sgemm with M = 1 measured 4x slower than
// mv for a 1536x256 weight here (170 vs 39 µs), and single rows are every batch-1 decode step.
torch::Tensor dense(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b = {}) {
  if (x.numel() == x.size(-1) && x.scalar_type() == torch::kFloat32 && x.device().is_cpu()) {
    std::vector<int64_t> shape = x.sizes().vec();
    shape.back() = w.size(0);
    torch::Tensor y = torch::mv(w, x.reshape({-1}));
    if (b.defined()) y = y + b;
    return y.view(shape);
  }
  return torch::nn::functional::linear(x, w, b);
}

}  // namespace

// ---- small modules -------------------------------------------------------------------------------------------

struct WeightImpl : torch::nn::Module {  // a module holding one "weight" (embed_tokens, lm_head)
  WeightImpl(int64_t rows, int64_t cols, const torch::TensorOptions& opts) {
    weight = register_parameter("weight", torch::empty({rows, cols}, opts));
  }
  torch::Tensor weight;
};

// Inference-only concatenation of several linear weights ([q; k; v] or [gate; up]) so one GEMM streams them all.
// Rebuilt whenever a source weight changes (tensor version counter or storage), used only without autograd and
// when none of the sources has an active unmerged LoRA adapter.
struct FusedLinear {
  torch::Tensor weight, bias;
  std::vector<std::pair<const void*, uint32_t>> stamp;

  static bool usable(const std::vector<LoraLinear>& parts) {
    if (torch::GradMode::is_enabled()) return false;
    for (const auto& p : parts)
      if (p->has_adapter() && p->adapter_enabled && !p->merged) return false;
    return true;
  }
  const FusedLinear& refresh(const std::vector<LoraLinear>& parts) {
    std::vector<std::pair<const void*, uint32_t>> now;
    for (const auto& p : parts) now.emplace_back(p->weight.data_ptr(), p->weight._version());
    if (now != stamp || !weight.defined() || weight.device() != parts[0]->weight.device() ||
        weight.scalar_type() != parts[0]->weight.scalar_type()) {
      c10::InferenceMode normal_tensors(false);  // usable later outside inference mode too
      torch::NoGradGuard no_grad;
      std::vector<torch::Tensor> ws, bs;
      for (const auto& p : parts) {
        ws.push_back(p->weight);
        if (p->bias.defined()) bs.push_back(p->bias);
      }
      weight = torch::cat(ws, 0);
      bias = bs.size() == parts.size() ? torch::cat(bs, 0) : torch::Tensor();
      stamp = now;
    }
    return *this;
  }
};

struct AttentionImpl : torch::nn::Module {
  AttentionImpl(const ModelConfig& c, const torch::TensorOptions& o) {
    q_proj = register_module("q_proj", LoraLinear(c.hidden_size, c.q_dim(), c.attention_bias, o));
    k_proj = register_module("k_proj", LoraLinear(c.hidden_size, c.kv_dim(), c.attention_bias, o));
    v_proj = register_module("v_proj", LoraLinear(c.hidden_size, c.kv_dim(), c.attention_bias, o));
    // Qwen2's attention_bias means q/k/v only (modeling_qwen2.py: o_proj has no bias).
    o_proj = register_module("o_proj", LoraLinear(c.q_dim(), c.hidden_size, c.attention_bias && c.model_type != "qwen2", o));
    if (c.qk_norm) {
      q_norm = register_module("q_norm", RMSNorm(c.head_dim, c.rms_norm_eps, o));
      k_norm = register_module("k_norm", RMSNorm(c.head_dim, c.rms_norm_eps, o));
    }
  }
  LoraLinear q_proj{nullptr}, k_proj{nullptr}, v_proj{nullptr}, o_proj{nullptr};
  RMSNorm q_norm{nullptr}, k_norm{nullptr};
  FusedLinear qkv;
};

struct MlpImpl : torch::nn::Module {
  MlpImpl(const ModelConfig& c, const torch::TensorOptions& o) {
    gate_proj = register_module("gate_proj", LoraLinear(c.hidden_size, c.intermediate_size, false, o));
    up_proj = register_module("up_proj", LoraLinear(c.hidden_size, c.intermediate_size, false, o));
    down_proj = register_module("down_proj", LoraLinear(c.intermediate_size, c.hidden_size, false, o));
  }
  torch::Tensor forward(const torch::Tensor& x) {
    const std::vector<LoraLinear> parts = {gate_proj, up_proj};
    if (FusedLinear::usable(parts)) {
      const int64_t I = gate_proj->out_features;
      const torch::Tensor gu = dense(x, gate_up.refresh(parts).weight);
      return down_proj->forward(torch::silu(gu.narrow(-1, 0, I)).mul_(gu.narrow(-1, I, I)));
    }
    return down_proj->forward(torch::silu(gate_proj->forward(x)) * up_proj->forward(x));
  }
  LoraLinear gate_proj{nullptr}, up_proj{nullptr}, down_proj{nullptr};
  FusedLinear gate_up;
};

struct DecoderLayerImpl : torch::nn::Module {
  DecoderLayerImpl(const ModelConfig& c, const torch::TensorOptions& o) {
    self_attn = register_module("self_attn", std::make_shared<AttentionImpl>(c, o));
    mlp = register_module("mlp", std::make_shared<MlpImpl>(c, o));
    input_layernorm = register_module("input_layernorm", RMSNorm(c.hidden_size, c.rms_norm_eps, o));
    post_attention_layernorm = register_module("post_attention_layernorm", RMSNorm(c.hidden_size, c.rms_norm_eps, o));
  }
  std::shared_ptr<AttentionImpl> self_attn;
  std::shared_ptr<MlpImpl> mlp;
  RMSNorm input_layernorm{nullptr}, post_attention_layernorm{nullptr};
};

struct DecoderModelImpl : torch::nn::Module {
  DecoderModelImpl(const ModelConfig& c, const torch::TensorOptions& o) {
    embed_tokens = register_module("embed_tokens", std::make_shared<WeightImpl>(c.vocab_size, c.hidden_size, o));
    layers = register_module("layers", torch::nn::ModuleList());
    for (int64_t i = 0; i < c.num_hidden_layers; ++i) {
      auto layer = std::make_shared<DecoderLayerImpl>(c, o);
      layers->push_back(layer);
      layer_ptrs.push_back(layer);
    }
    norm = register_module("norm", RMSNorm(c.hidden_size, c.rms_norm_eps, o));
  }
  std::shared_ptr<WeightImpl> embed_tokens;
  torch::nn::ModuleList layers{nullptr};
  std::vector<std::shared_ptr<DecoderLayerImpl>> layer_ptrs;
  RMSNorm norm{nullptr};
};

// ---- LoRA linear -----------------------------------------------------------------------------------------------

double LoraConfig::scaling() const { return use_rslora ? alpha / std::sqrt(double(r)) : alpha / double(r); }

LoraLinearImpl::LoraLinearImpl(int64_t in, int64_t out, bool with_bias, const torch::TensorOptions& opts)
    : in_features(in), out_features(out) {
  weight = register_parameter("weight", torch::empty({out, in}, opts));
  if (with_bias) bias = register_parameter("bias", torch::zeros({out}, opts));
}

torch::Tensor LoraLinearImpl::forward(const torch::Tensor& x) {
  torch::Tensor y = dense(x, weight, bias);
  if (lora_A.defined() && adapter_enabled && !merged) {
    const torch::Tensor xd = (dropout > 0.0 && is_training()) ? torch::dropout(x, dropout, true) : x;
    y = torch::add(y, dense(dense(xd, lora_A), lora_B), scaling);
  }
  return y;
}

void LoraLinearImpl::add_adapter(const LoraConfig& cfg) {
  if (has_adapter()) fail("a LoRA adapter is already attached to this layer");
  torch::NoGradGuard no_grad;
  const auto opts = weight.options().requires_grad(false);
  const double bound = 1.0 / std::sqrt(double(in_features));  // kaiming_uniform(a=sqrt(5))
  lora_A = register_parameter("lora_A", torch::empty({cfg.r, in_features}, opts).uniform_(-bound, bound));
  lora_B = register_parameter("lora_B", torch::zeros({out_features, cfg.r}, opts));
  scaling = cfg.scaling();
  dropout = cfg.dropout;
}

void LoraLinearImpl::merge() {
  if (!has_adapter() || merged) return;
  torch::NoGradGuard no_grad;
  weight.add_(torch::mm(lora_B, lora_A).to(weight.scalar_type()), scaling);
  merged = true;
}

void LoraLinearImpl::unmerge() {
  if (!has_adapter() || !merged) return;
  torch::NoGradGuard no_grad;
  weight.sub_(torch::mm(lora_B, lora_A).to(weight.scalar_type()), scaling);
  merged = false;
}

// ---- RMSNorm ---------------------------------------------------------------------------------------------------

RMSNormImpl::RMSNormImpl(int64_t dim, double eps_, const torch::TensorOptions& opts) : eps(eps_) {
  weight = register_parameter("weight", torch::ones({dim}, opts));
}

namespace {

// Inference fast path: one pass per row instead of five tensor ops (pow, mean, add, rsqrt, two muls), which
// dominate small decode steps. CPU fp32/bf16 tensors whose last dimension is contiguous, any leading strides (q/k
// come as strided views of the fused qkv output); HF's rounding order (normalise in fp32, cast, then multiply by
// the weight in the input dtype) and double accumulation, so it matches the op chain to ~1e-7.
template <class T>
void rms_norm_rows_impl(const torch::Tensor& x, const torch::Tensor& w, double eps, torch::Tensor& out) {
  const int64_t D = x.size(-1), dims = x.dim();
  const T* wp = w.data_ptr<T>();
  const T* xp = x.data_ptr<T>();
  T* op = out.data_ptr<T>();
  const int64_t s0 = dims >= 4 ? x.stride(dims - 4) : 0, s1 = dims >= 3 ? x.stride(dims - 3) : 0,
                s2 = dims >= 2 ? x.stride(dims - 2) : 0;
  const int64_t n0 = dims >= 4 ? x.size(dims - 4) : 1, n1 = dims >= 3 ? x.size(dims - 3) : 1,
                n2 = dims >= 2 ? x.size(dims - 2) : 1;
  for (int64_t a = 0; a < n0; ++a)
    for (int64_t b = 0; b < n1; ++b)
      for (int64_t c = 0; c < n2; ++c) {
        const T* row = xp + a * s0 + b * s1 + c * s2;
        double ss = 0;
        for (int64_t i = 0; i < D; ++i) ss += double(float(row[i])) * float(row[i]);
        const float r = static_cast<float>(1.0 / std::sqrt(ss / D + eps));
        for (int64_t i = 0; i < D; ++i) *op++ = static_cast<T>(float(static_cast<T>(float(row[i]) * r)) * float(wp[i]));
      }
}

torch::Tensor rms_norm_rows(const torch::Tensor& x, const torch::Tensor& w, double eps) {
  torch::Tensor out = torch::empty(x.sizes(), x.options().memory_format(torch::MemoryFormat::Contiguous));
  if (x.scalar_type() == torch::kFloat32) rms_norm_rows_impl<float>(x, w, eps, out);
  else rms_norm_rows_impl<c10::BFloat16>(x, w, eps, out);
  return out;
}

}  // namespace

torch::Tensor RMSNormImpl::forward(const torch::Tensor& x) {
  if (!torch::GradMode::is_enabled() && x.device().is_cpu() && x.dim() <= 4 && x.stride(-1) == 1 &&
      (x.scalar_type() == torch::kFloat32 || x.scalar_type() == torch::kBFloat16) &&
      weight.scalar_type() == x.scalar_type() && weight.is_contiguous())
    return rms_norm_rows(x, weight, eps);
  // HF: variance in fp32, normalise, cast back to the input dtype, then scale by the weight.
  if (x.scalar_type() == torch::kFloat32) return x * x.pow(2).mean(-1, true).add_(eps).rsqrt_() * weight;
  const torch::Tensor xf = x.to(torch::kFloat32);
  return (xf * xf.pow(2).mean(-1, true).add_(eps).rsqrt_()).to(x.scalar_type()) * weight;
}

// ---- CausalLM --------------------------------------------------------------------------------------------------

namespace {

double mask_value(torch::ScalarType t) { return t == torch::kFloat16 ? -65504.0 : -1e30; }

// x [B, L, H, D]; cos [b, L, 1, D]; sin_half [b, L, 1, D/2]. x·cos + rotate_half(x)·sin with
// rotate_half(x) = cat(-x2, x1) and sin = cat(s, s), written as two in-place half updates.
torch::Tensor apply_rope(const torch::Tensor& x, const torch::Tensor& cos, const torch::Tensor& sin_half) {
  const int64_t h = x.size(-1) / 2;
  torch::Tensor out = x * cos;
  out.narrow(-1, 0, h).addcmul_(x.narrow(-1, h, h), sin_half, -1);
  out.narrow(-1, h, h).addcmul_(x.narrow(-1, 0, h), sin_half, 1);
  return out;
}

std::atomic<int64_t>& chunk_elements() {
  static std::atomic<int64_t> n{int64_t(4) << 20};
  return n;
}

// One decode step of independent cache rows (decode_rows): row rows[b] of the cache holds lengths[b] tokens.
struct RowDecode {
  const std::vector<int64_t>* rows;
  const std::vector<int64_t>* lengths;
};

// Attention of one new query per listed cache row over that row's own keys [0, n] (n = lengths[b], the new token's
// key included), written by hand: OpenBLAS packs the whole key and value matrices for every [G, D] x [D, S] call
// (sgemm_itcopy / incopy were a quarter of a batch-1 eval's profile), whereas this reads each key and value row
// once for all G query heads of its kv head. Float accumulation; softmax in fp32 as in the batched path.
// qs [B, H, 1, D] scaled queries (contiguous), kc / vc the cache tensors [R, KV, cap, D]; returns [B, H, 1, D].
template <class T>
void attend_rows_impl(const torch::Tensor& qs, const torch::Tensor& kc, const torch::Tensor& vc, const RowDecode& rd,
                      int64_t KV, int64_t G, int64_t D, torch::Tensor& out) {
  constexpr int64_t kMaxD = 256;  // head_dim upper bound of the stack buffers (checked by the caller)
  const int64_t B = qs.size(0);
  const float* qp = qs.data_ptr<float>();
  float* op = out.data_ptr<float>();
  const T* kp = kc.data_ptr<T>();
  const T* vp = vc.data_ptr<T>();
  const int64_t s_row = kc.stride(0), s_head = kc.stride(1), s_cell = kc.stride(2);
  std::vector<float> scores;
  for (int64_t b = 0; b < B; ++b) {
    const int64_t row = (*rd.rows)[static_cast<size_t>(b)], n = (*rd.lengths)[static_cast<size_t>(b)] + 1;
    scores.resize(static_cast<size_t>(G * n));
    for (int64_t j = 0; j < KV; ++j) {
      const T* kj = kp + row * s_row + j * s_head;
      const T* vj = vp + row * s_row + j * s_head;
      const float* qj = qp + (b * KV + j) * G * D;  // the G query heads of kv head j are consecutive
      for (int64_t g = 0; g < G; ++g) {
        const float* q = qj + g * D;
        float* sc = scores.data() + g * n;
        float mx = -INFINITY;
        for (int64_t t = 0; t < n; ++t) {
          const T* k = kj + t * s_cell;
          float lanes[8] = {0, 0, 0, 0, 0, 0, 0, 0};
          int64_t d = 0;
          for (; d + 8 <= D; d += 8)
            for (int l = 0; l < 8; ++l) lanes[l] += q[d + l] * float(k[d + l]);
          float dot = ((lanes[0] + lanes[1]) + (lanes[2] + lanes[3])) + ((lanes[4] + lanes[5]) + (lanes[6] + lanes[7]));
          for (; d < D; ++d) dot += q[d] * float(k[d]);
          sc[t] = dot;
          mx = std::max(mx, dot);
        }
        double sum = 0;
        for (int64_t t = 0; t < n; ++t) sum += (sc[t] = std::exp(sc[t] - mx));
        const float inv = static_cast<float>(1.0 / sum);
        for (int64_t t = 0; t < n; ++t) sc[t] *= inv;
      }
      float acc[8][kMaxD];
      for (int64_t g = 0; g < G; ++g) std::fill(acc[g], acc[g] + D, 0.0f);
      for (int64_t t = 0; t < n; ++t) {
        const T* v = vj + t * s_cell;
        for (int64_t g = 0; g < G; ++g) {
          const float p = scores[static_cast<size_t>(g * n + t)];
          float* a = acc[g];
          for (int64_t d = 0; d < D; ++d) a[d] += p * float(v[d]);
        }
      }
      for (int64_t g = 0; g < G; ++g) std::copy(acc[g], acc[g] + D, op + ((b * KV + j) * G + g) * D);
    }
  }
}

// Writes the new keys/values k, v [B, KV, 1, D] at column lengths[b] of cache row rows[b] and attends.
torch::Tensor attend_rows(const torch::Tensor& qs, const torch::Tensor& k, const torch::Tensor& v, KvCache& cache,
                          size_t layer, const RowDecode& rd, int64_t KV, int64_t G, int64_t D) {
  torch::Tensor& kc = cache.k[layer];
  torch::Tensor& vc = cache.v[layer];
  for (int64_t b = 0; b < k.size(0); ++b) {
    const int64_t row = (*rd.rows)[static_cast<size_t>(b)], col = (*rd.lengths)[static_cast<size_t>(b)];
    kc.select(0, row).narrow(1, col, 1).copy_(k.select(0, b));
    vc.select(0, row).narrow(1, col, 1).copy_(v.select(0, b));
  }
  const torch::Tensor q = qs.to(torch::kFloat32).contiguous();
  torch::Tensor out = torch::empty(q.sizes(), q.options());
  if (kc.scalar_type() == torch::kFloat32) attend_rows_impl<float>(q, kc, vc, rd, KV, G, D, out);
  else attend_rows_impl<c10::BFloat16>(q, kc, vc, rd, KV, G, D, out);
  return out.to(qs.scalar_type());
}

torch::Tensor attention(AttentionImpl& a, const ModelConfig& c, const torch::Tensor& h, const torch::Tensor& cos,
                        const torch::Tensor& sin_half, const torch::Tensor& mask, KvCache* cache, size_t layer,
                        const RowDecode* rd = nullptr) {
  const int64_t B = h.size(0), L = h.size(1), H = c.num_attention_heads, KV = c.num_key_value_heads, D = c.head_dim;
  const int64_t G = H / KV;
  torch::Tensor q, k, v;
  const std::vector<LoraLinear> parts = {a.q_proj, a.k_proj, a.v_proj};
  if (FusedLinear::usable(parts)) {
    const FusedLinear& f = a.qkv.refresh(parts);
    const torch::Tensor qkv = dense(h, f.weight, f.bias);
    q = qkv.narrow(-1, 0, H * D).view({B, L, H, D});
    k = qkv.narrow(-1, H * D, KV * D).view({B, L, KV, D});
    v = qkv.narrow(-1, (H + KV) * D, KV * D).view({B, L, KV, D});
  } else {
    q = a.q_proj->forward(h).view({B, L, H, D});
    k = a.k_proj->forward(h).view({B, L, KV, D});
    v = a.v_proj->forward(h).view({B, L, KV, D});
  }
  if (c.qk_norm) {
    q = a.q_norm->forward(q);
    k = a.k_norm->forward(k);
  }
  q = apply_rope(q, cos, sin_half).transpose(1, 2);  // [B, H, L, D]
  k = apply_rope(k, cos, sin_half).transpose(1, 2);  // [B, KV, L, D]
  v = v.transpose(1, 2);
  if (rd) {  // one token per listed row, each row at its own length
    const torch::Tensor qs = q * (1.0 / std::sqrt(double(D)));
    const torch::Tensor o = attend_rows(qs, k, v, *cache, layer, *rd, KV, G, D);
    return a.o_proj->forward(o.view({B, H, L, D}).transpose(1, 2).reshape({B, L, H * D}));
  }
  if (cache) {
    cache->k[layer].narrow(2, cache->length, L).copy_(k);
    cache->v[layer].narrow(2, cache->length, L).copy_(v);
    k = cache->k[layer].narrow(2, 0, cache->length + L);
    v = cache->v[layer].narrow(2, 0, cache->length + L);
  }
  const int64_t S = k.size(2), past = S - L;
  // GQA without repeating K/V: query head h uses kv head h / G, so group the G query heads of a kv head as rows.
  // Long inputs go in query chunks: each chunk sees only the keys up to its last query (causal: the rest are
  // masked anyway, so the result is the same and about half the work is skipped), and every score buffer stays
  // below glibc's largest mmap threshold (32 MiB), so the heap reuses it instead of faulting fresh pages per
  // step (measured: docs/performance.md "Attention chunks").
  const torch::Tensor qs = (q * (1.0 / std::sqrt(double(D)))).contiguous();  // [B, H, L, D]
  const int64_t budget = attention_chunk_elements();          // score elements per chunk (16 MiB in fp32)
  const int64_t chunk = std::max<int64_t>(32, budget / std::max<int64_t>(1, B * H * S));
  auto attend = [&](int64_t q0, int64_t n) {  // queries [q0, q0 + n) → [B, KV, G, n, D]
    const int64_t keys = mask.defined() ? std::min(S, past + q0 + n) : S;
    const torch::Tensor qg = qs.view({B, KV, G, L, D}).narrow(3, q0, n).reshape({B, KV, G * n, D});
    const torch::Tensor kk = k.narrow(2, 0, keys), vv = v.narrow(2, 0, keys);
    torch::Tensor scores = torch::matmul(qg, kk.transpose(2, 3));  // [B, KV, G*n, keys]
    if (mask.defined())
      scores = scores.view({B, KV, G, n, keys})
                   .add_(mask.narrow(2, q0, n).narrow(3, 0, keys).unsqueeze(1))
                   .view({B, KV, G * n, keys});
    const torch::Tensor probs = scores.scalar_type() == torch::kFloat32
                                    ? torch::softmax(scores, -1)
                                    : torch::softmax(scores, -1, torch::kFloat32).to(scores.scalar_type());
    return torch::matmul(probs, vv).view({B, KV, G, n, D});
  };
  torch::Tensor o;
  if (L <= chunk) {
    o = attend(0, L);
  } else {
    std::vector<torch::Tensor> parts;
    for (int64_t q0 = 0; q0 < L; q0 += chunk) parts.push_back(attend(q0, std::min(chunk, L - q0)));
    o = torch::cat(parts, 3);
  }
  const torch::Tensor out = o.view({B, H, L, D}).transpose(1, 2).reshape({B, L, H * D});
  return a.o_proj->forward(out);
}

}  // namespace

int64_t attention_chunk_elements() { return chunk_elements().load(); }
void set_attention_chunk_elements(int64_t n) { chunk_elements() = std::max<int64_t>(1, n); }

CausalLMImpl::CausalLMImpl(const ModelConfig& cfg, const torch::TensorOptions& opts) : cfg_(cfg) {
  validate_model_config(cfg_, "<model config>");
  model_ = register_module("model", std::make_shared<DecoderModelImpl>(cfg_, opts));
  if (!cfg_.tie_word_embeddings)
    lm_head_weight_ = register_module("lm_head", std::make_shared<WeightImpl>(cfg_.vocab_size, cfg_.hidden_size, opts))
                          ->weight;
  init_weights(0);
}

const torch::Tensor& CausalLMImpl::embed_weight() const { return model_->embed_tokens->weight; }

void CausalLMImpl::init_weights(uint64_t seed, double std) {
  torch::NoGradGuard no_grad;
  auto gen = at::detail::createCPUGenerator(seed);  // local: never reseeds the global generator
  for (auto& p : named_parameters()) {
    const std::string& n = p.key();
    if (n.find("lora_") != std::string::npos) continue;
    if (n.find("norm") != std::string::npos) p.value().fill_(1.0);
    else if (n.size() >= 4 && n.compare(n.size() - 4, 4, "bias") == 0) p.value().zero_();
    else p.value().copy_(torch::empty(p.value().sizes(), torch::kFloat32).normal_(0.0, std, gen));
  }
}

std::pair<torch::Tensor, torch::Tensor> CausalLMImpl::rope(const torch::Tensor& positions, int64_t len,
                                                           int64_t max_position) {
  const int64_t need = std::max(len, max_position);
  const int64_t D = cfg_.head_dim;
  std::unique_lock<std::mutex> lock(*rope_mutex_);
  if (!rope_cos_.defined() || rope_cos_.size(0) < need || rope_cos_.scalar_type() != dtype() ||
      rope_cos_.device() != device()) {
    // Tables are constants: build them outside inference mode so training may save them for backward.
    c10::InferenceMode normal_mode(false);
    torch::NoGradGuard no_grad;
    const int64_t n = std::max<int64_t>({need, 2 * (rope_cos_.defined() ? rope_cos_.size(0) : 0), 256});
    const auto f32 = torch::TensorOptions().dtype(torch::kFloat32).device(device());
    const torch::Tensor inv_freq =
        1.0 / torch::pow(cfg_.rope_theta, torch::arange(0, D, 2, f32.dtype(torch::kInt64)).to(torch::kFloat32) / double(D));
    const torch::Tensor freqs = torch::outer(torch::arange(n, f32.dtype(torch::kInt64)).to(torch::kFloat32), inv_freq);
    rope_cos_ = torch::cat({freqs, freqs}, -1).cos().to(dtype());
    rope_sin_ = freqs.sin().to(dtype());  // the half table: sin(cat(f, f)) repeats it
  }
  const torch::Tensor cos = rope_cos_, sin = rope_sin_;  // this call's handles; a later growth replaces the members
  lock.unlock();
  if (!positions.defined())
    return {cos.narrow(0, 0, len).view({1, len, 1, D}), sin.narrow(0, 0, len).view({1, len, 1, D / 2})};
  const int64_t B = positions.size(0), L = positions.size(1);
  const torch::Tensor flat = positions.reshape({-1});
  return {cos.index_select(0, flat).view({B, L, 1, D}), sin.index_select(0, flat).view({B, L, 1, D / 2})};
}

torch::Tensor CausalLMImpl::run(const torch::Tensor& ids, const torch::Tensor& positions, int64_t max_position,
                                const torch::Tensor& mask, KvCache* cache, const void* row_decode) {
  const auto* rd = static_cast<const RowDecode*>(row_decode);
  if (ids.dim() != 2) fail("model input ids must be [batch, length]");
  const int64_t L = ids.size(1);
  auto [cos, sin_half] = rope(positions, L, max_position);
  torch::Tensor x = torch::embedding(embed_weight(), ids);
  for (size_t i = 0; i < model_->layer_ptrs.size(); ++i) {
    DecoderLayerImpl& layer = *model_->layer_ptrs[i];
    x = x + attention(*layer.self_attn, cfg_, layer.input_layernorm->forward(x), cos, sin_half, mask, cache, i, rd);
    x = x + layer.mlp->forward(layer.post_attention_layernorm->forward(x));
  }
  return model_->norm->forward(x);
}

torch::Tensor CausalLMImpl::hidden_states(const torch::Tensor& ids, const torch::Tensor& attention_mask) {
  const int64_t L = ids.size(1);
  const auto bool_opts = torch::TensorOptions().dtype(torch::kBool).device(ids.device());
  const torch::Tensor causal = torch::ones({L, L}, bool_opts).tril();
  if (!attention_mask.defined()) {
    const torch::Tensor mask =
        L > 1 ? torch::zeros({L, L}, embed_weight().options().requires_grad(false))
                    .masked_fill_(causal.logical_not(), mask_value(dtype()))
                    .view({1, 1, L, L})
              : torch::Tensor();
    return run(ids, {}, L, mask, nullptr);
  }
  const torch::Tensor valid = attention_mask.to(torch::kBool);
  const torch::Tensor positions = (valid.to(torch::kInt64).cumsum(1) - 1).clamp_min(0);
  const torch::Tensor allowed = causal.unsqueeze(0) & valid.unsqueeze(1);  // [B, L(query), L(key)]
  const torch::Tensor mask = torch::zeros(allowed.sizes(), embed_weight().options().requires_grad(false))
                                 .masked_fill_(allowed.logical_not(), mask_value(dtype()))
                                 .unsqueeze(1);
  return run(ids, positions, L, mask, nullptr);
}

torch::Tensor CausalLMImpl::logits(const torch::Tensor& hidden) {
  return dense(hidden, cfg_.tie_word_embeddings ? embed_weight() : lm_head_weight_);
}

torch::Tensor CausalLMImpl::forward(const torch::Tensor& ids, const torch::Tensor& attention_mask) {
  return logits(hidden_states(ids, attention_mask));
}

KvCache CausalLMImpl::new_cache(int64_t batch, int64_t capacity) const {
  KvCache c;
  c.batch = batch;
  c.capacity = capacity;
  const auto opts = embed_weight().options().requires_grad(false);
  for (int64_t i = 0; i < cfg_.num_hidden_layers; ++i) {
    c.k.push_back(torch::empty({batch, cfg_.num_key_value_heads, capacity, cfg_.head_dim}, opts));
    c.v.push_back(torch::empty({batch, cfg_.num_key_value_heads, capacity, cfg_.head_dim}, opts));
  }
  c.key_valid = torch::zeros({batch, capacity}, opts.dtype(torch::kBool));
  c.next_pos = torch::zeros({batch}, opts.dtype(torch::kInt64));
  return c;
}

torch::Tensor CausalLMImpl::forward_cached(const torch::Tensor& ids, KvCache& cache, const torch::Tensor& attention_mask) {
  const int64_t B = ids.size(0), L = ids.size(1), past = cache.length, S = past + L;
  if (B != cache.batch) fail("KV cache was made for batch " + std::to_string(cache.batch) + ", got " + std::to_string(B));
  if (S > cache.capacity)
    fail("KV cache capacity " + std::to_string(cache.capacity) + " exceeded (" + std::to_string(S) + " tokens)",
         "allocate the cache with room for prompt + max_new_tokens");
  torch::Tensor positions;  // each row's RoPE positions: padding does not advance them
  if (attention_mask.defined()) {
    const torch::Tensor valid = attention_mask.to(torch::kBool);
    if (!cache.any_padding && !valid.all().item<bool>()) cache.any_padding = true;
    positions = (cache.next_pos.unsqueeze(1) + valid.to(torch::kInt64).cumsum(1) - 1).clamp_min(0);
    cache.key_valid.narrow(1, past, L).copy_(valid);
    cache.next_pos.add_(valid.sum(1));
  } else {
    positions = cache.next_pos.unsqueeze(1) + torch::arange(L, ids.options().dtype(torch::kInt64)).unsqueeze(0);
    cache.key_valid.narrow(1, past, L).fill_(true);
    cache.next_pos.add_(L);
  }
  torch::Tensor mask;
  if (L > 1 || cache.any_padding) {
    const auto i64 = ids.options().dtype(torch::kInt64);
    const torch::Tensor causal =
        torch::arange(S, i64).unsqueeze(0) <= (torch::arange(L, i64) + past).unsqueeze(1);  // [L, S]
    const torch::Tensor allowed = causal.unsqueeze(0) & cache.key_valid.narrow(1, 0, S).unsqueeze(1);  // [B, L, S]
    mask = torch::zeros(allowed.sizes(), embed_weight().options().requires_grad(false))
               .masked_fill_(allowed.logical_not(), mask_value(dtype()))
               .unsqueeze(1);
  }
  torch::Tensor hidden = run(ids, positions, S, mask, &cache);  // positions never exceed the cell index
  cache.length = S;
  return hidden;
}

torch::Tensor CausalLMImpl::prefill_row(const torch::Tensor& ids, KvCache& cache, int64_t row, int64_t length) {
  if (row < 0 || row >= cache.batch) fail("KV cache row " + std::to_string(row) + " outside [0, " + std::to_string(cache.batch) + ")");
  if (ids.dim() != 2 || ids.size(0) != 1) fail("prefill_row takes ids [1, L]");
  KvCache view;  // the row as a batch-1 cache whose first `length` cells are kept; writes go to the shared tensors
  view.batch = 1;
  view.capacity = cache.capacity;
  view.length = length;
  for (size_t l = 0; l < cache.k.size(); ++l) {
    view.k.push_back(cache.k[l].narrow(0, row, 1));
    view.v.push_back(cache.v[l].narrow(0, row, 1));
  }
  view.key_valid = cache.key_valid.narrow(0, row, 1);
  view.key_valid.narrow(1, 0, length).fill_(true);
  view.next_pos = cache.next_pos.narrow(0, row, 1);
  view.next_pos.fill_(length);
  return forward_cached(ids, view);
}

torch::Tensor CausalLMImpl::decode_rows(const torch::Tensor& ids, KvCache& cache, const std::vector<int64_t>& rows,
                                        const std::vector<int64_t>& lengths) {
  const int64_t B = ids.size(0);
  if (ids.dim() != 1 || static_cast<size_t>(B) != rows.size() || rows.size() != lengths.size())
    fail("decode_rows takes ids [B] with one row and one length each");
  if (cfg_.head_dim > 256 || cfg_.num_attention_heads / cfg_.num_key_value_heads > 8)
    fail("decode_rows supports head_dim <= 256 and at most 8 query heads per kv head");
  int64_t max_len = 0;
  for (int64_t b = 0; b < B; ++b) {
    if (rows[b] < 0 || rows[b] >= cache.batch) fail("KV cache row " + std::to_string(rows[b]) + " outside the cache");
    if (lengths[b] < 0 || lengths[b] >= cache.capacity)
      fail("KV cache capacity " + std::to_string(cache.capacity) + " exceeded", "allocate the cache with room for prompt + max_new_tokens");
    max_len = std::max(max_len, lengths[b]);
  }
  const torch::Tensor positions =
      torch::from_blob(const_cast<int64_t*>(lengths.data()), {B, 1}, torch::kInt64).to(ids.device());
  const RowDecode rd{&rows, &lengths};
  return run(ids.unsqueeze(1), positions, max_len + 1, torch::Tensor(), &cache, &rd).squeeze(1);
}

// ---- LoRA management -------------------------------------------------------------------------------------------

std::vector<std::pair<std::string, LoraLinear>> CausalLMImpl::linear_layers() const {
  std::vector<std::pair<std::string, LoraLinear>> out;
  for (size_t i = 0; i < model_->layer_ptrs.size(); ++i) {
    const auto& l = *model_->layer_ptrs[i];
    const std::string p = "model.layers." + std::to_string(i) + ".";
    out.emplace_back(p + "self_attn.q_proj", l.self_attn->q_proj);
    out.emplace_back(p + "self_attn.k_proj", l.self_attn->k_proj);
    out.emplace_back(p + "self_attn.v_proj", l.self_attn->v_proj);
    out.emplace_back(p + "self_attn.o_proj", l.self_attn->o_proj);
    out.emplace_back(p + "mlp.gate_proj", l.mlp->gate_proj);
    out.emplace_back(p + "mlp.up_proj", l.mlp->up_proj);
    out.emplace_back(p + "mlp.down_proj", l.mlp->down_proj);
  }
  return out;
}

void CausalLMImpl::add_lora(const LoraConfig& cfg) {
  if (has_lora_) fail("the model already has LoRA adapters", "load or add adapters once per model");
  if (cfg.r <= 0) fail("LoRA rank r must be positive");
  static const std::vector<std::string> known = {"q_proj", "k_proj", "v_proj", "o_proj", "gate_proj", "up_proj", "down_proj"};
  for (const auto& t : cfg.target_modules)
    if (std::find(known.begin(), known.end(), t) == known.end())
      fail("unknown LoRA target module '" + t + "'", "choose among q_proj, k_proj, v_proj, o_proj, gate_proj, up_proj, down_proj");
  for (auto& p : parameters()) p.set_requires_grad(false);
  for (auto& [path, lin] : linear_layers()) {
    const std::string leaf = path.substr(path.rfind('.') + 1);
    if (std::find(cfg.target_modules.begin(), cfg.target_modules.end(), leaf) == cfg.target_modules.end()) continue;
    lin->add_adapter(cfg);
    lin->lora_A.set_requires_grad(true);
    lin->lora_B.set_requires_grad(true);
  }
  lora_cfg_ = cfg;
  has_lora_ = true;
  adapters_enabled_ = true;
  merged_ = false;
}

void CausalLMImpl::set_adapters_enabled(bool on) {
  if (!has_lora_) fail("the model has no LoRA adapters to switch");
  if (merged_ && !on) fail("cannot switch adapters off while they are merged", "call unmerge_lora() first");
  for (auto& [path, lin] : linear_layers()) lin->adapter_enabled = on;
  adapters_enabled_ = on;
}

void CausalLMImpl::merge_lora() {
  if (!has_lora_) fail("the model has no LoRA adapters to merge");
  for (auto& [path, lin] : linear_layers()) lin->merge();
  merged_ = true;
}

void CausalLMImpl::unmerge_lora() {
  if (!has_lora_) fail("the model has no LoRA adapters to unmerge");
  for (auto& [path, lin] : linear_layers()) lin->unmerge();
  merged_ = false;
}

std::vector<torch::Tensor> CausalLMImpl::lora_parameters() const {
  std::vector<torch::Tensor> out;
  for (auto& [path, lin] : linear_layers())
    if (lin->has_adapter()) {
      out.push_back(lin->lora_A);
      out.push_back(lin->lora_B);
    }
  return out;
}

std::vector<std::pair<std::string, torch::Tensor>> CausalLMImpl::hf_state() const {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (const auto& p : named_parameters())
    if (p.key().find(".lora_") == std::string::npos) out.emplace_back(p.key(), p.value());
  return out;
}

int64_t CausalLMImpl::num_parameters() const {
  int64_t n = 0;
  for (const auto& p : parameters()) n += p.numel();
  return n;
}

torch::ScalarType dtype_from_name(const std::string& name) {
  if (name == "float32" || name == "fp32" || name == "F32") return torch::kFloat32;
  if (name == "bfloat16" || name == "bf16" || name == "BF16") return torch::kBFloat16;
  if (name == "float16" || name == "fp16" || name == "F16") return torch::kFloat16;
  fail("unknown dtype '" + name + "'", "use float32, bfloat16 or float16");
}

std::string dtype_name(torch::ScalarType t) {
  if (t == torch::kFloat32) return "float32";
  if (t == torch::kBFloat16) return "bfloat16";
  if (t == torch::kFloat16) return "float16";
  fail(std::string("unsupported tensor dtype ") + c10::toString(t));
}

}  // namespace russ::model

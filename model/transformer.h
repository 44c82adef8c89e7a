// CausalLM: the decoder-only transformer of the Qwen3 and Llama families (HF modeling_qwen3.py / modeling_llama.py
// forward, rewritten on libtorch 1.13), with LoRA adapters on its linear layers and a preallocated KV cache.
//
//   ids ─ embed_tokens ─┬─ layer × N ───────────────────────────────────────────────── norm ─ lm_head ─ logits
//                        │  x += o_proj(attn(rope(q_norm(q_proj(rms(x)))), rope(k_norm(k_proj(rms(x)))), v_proj))
//                        │  x += down_proj(silu(gate_proj(rms(x))) * up_proj(rms(x)))
//
// Module and parameter names mirror Hugging Face's (model.layers.3.self_attn.q_proj.weight), so checkpoints map
// one to one; LoRA parameters are `<linear>.lora_A` / `.lora_B`. Attention is written by hand: GQA by reshaping
// the queries onto the un-repeated key/value heads, RMSNorm in fp32, softmax in fp32. Loading and saving live in
// checkpoint.h, sampling in generate.h.
#pragma once

#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "model/model_config.h"

namespace russ::model {

struct LoraConfig {
  int64_t r = 16;
  double alpha = 32.0;
  double dropout = 0.0;
  // Module names (the last path component: q_proj, ..., down_proj); the default is PEFT's "all-linear".
  std::vector<std::string> target_modules = {"q_proj", "k_proj", "v_proj", "o_proj", "gate_proj", "up_proj", "down_proj"};
  bool use_rslora = false;
  double scaling() const;
};

// nn.Linear with an optional LoRA adapter: y = x Wᵀ + b + scaling · B(A(dropout(x))).
class LoraLinearImpl : public torch::nn::Module {
 public:
  LoraLinearImpl(int64_t in_features, int64_t out_features, bool bias, const torch::TensorOptions& opts);
  torch::Tensor forward(const torch::Tensor& x);

  void add_adapter(const LoraConfig& cfg);  // A ~ kaiming_uniform(a=√5), B = 0, as PEFT initialises them
  bool has_adapter() const { return lora_A.defined(); }
  void merge();    // W += scaling · B A
  void unmerge();  // W -= scaling · B A

  int64_t in_features, out_features;
  torch::Tensor weight, bias, lora_A, lora_B;
  double scaling = 0.0;
  double dropout = 0.0;
  bool adapter_enabled = true;
  bool merged = false;
};
TORCH_MODULE(LoraLinear);

class RMSNormImpl : public torch::nn::Module {
 public:
  RMSNormImpl(int64_t dim, double eps, const torch::TensorOptions& opts);
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor weight;
  double eps;
};
TORCH_MODULE(RMSNorm);

// Per-layer K/V buffers of fixed capacity, written in place (never grown by cat). Rows may hold prompts of
// different lengths: key_valid marks real (non-padding) cells and next_pos is each row's next RoPE position.
struct KvCache {
  std::vector<torch::Tensor> k, v;  // per layer [B, n_kv, capacity, head_dim]
  torch::Tensor key_valid;          // [B, capacity] bool
  torch::Tensor next_pos;           // [B] int64
  int64_t batch = 0, capacity = 0, length = 0;
  bool any_padding = false;
};

// Attention over long inputs runs in query chunks of at most this many score elements (batch × heads × queries ×
// keys; default 4 Mi = 16 MiB in fp32); the result does not depend on it (tests pin that).
int64_t attention_chunk_elements();
void set_attention_chunk_elements(int64_t n);

struct AttentionImpl;
struct DecoderLayerImpl;
struct DecoderModelImpl;

class CausalLMImpl : public torch::nn::Module {
 public:
  explicit CausalLMImpl(const ModelConfig& cfg, const torch::TensorOptions& opts = torch::kFloat32);

  // ids [B, L] int64; attention_mask [B, L] (1 real, 0 padding; left or right padding) or undefined.
  // Returns logits [B, L, vocab].
  torch::Tensor forward(const torch::Tensor& ids, const torch::Tensor& attention_mask = {});
  // Final-norm hidden states [B, L, hidden]; logits() projects any subset of them.
  torch::Tensor hidden_states(const torch::Tensor& ids, const torch::Tensor& attention_mask = {});
  torch::Tensor logits(const torch::Tensor& hidden);

  KvCache new_cache(int64_t batch, int64_t capacity) const;
  // Appends ids [B, L] (mask as in forward) to the cache and returns final-norm hidden states [B, L, hidden].
  torch::Tensor forward_cached(const torch::Tensor& ids, KvCache& cache, const torch::Tensor& attention_mask = {});
  // A cache whose rows are independent sequences (generate_rows): row r keeps its first `length` cells and
  // appends ids [1, L] after them (RoPE positions length..length+L-1); returns hidden states [1, L, hidden].
  torch::Tensor prefill_row(const torch::Tensor& ids, KvCache& cache, int64_t row, int64_t length);
  // One token per listed row: ids [B], row rows[b] holds lengths[b] tokens in cells [0, lengths[b]); the token goes
  // to cell lengths[b] at RoPE position lengths[b] and attends to that row's cells only. Returns hidden [B, hidden].
  // The other rows of the cache are not touched, so rows that finished need no compute.
  torch::Tensor decode_rows(const torch::Tensor& ids, KvCache& cache, const std::vector<int64_t>& rows,
                            const std::vector<int64_t>& lengths);

  // LoRA: adds adapters to the target modules and freezes every base parameter.
  void add_lora(const LoraConfig& cfg);
  bool has_lora() const { return has_lora_; }
  const LoraConfig& lora_config() const { return lora_cfg_; }
  void set_adapters_enabled(bool on);  // off = the base model (PPO's reference policy)
  bool adapters_enabled() const { return adapters_enabled_; }
  void merge_lora();
  void unmerge_lora();
  bool lora_merged() const { return merged_; }
  std::vector<torch::Tensor> lora_parameters() const;
  // (HF module path, module): every linear layer, e.g. ("model.layers.0.self_attn.q_proj", ...).
  std::vector<std::pair<std::string, LoraLinear>> linear_layers() const;

  // HF initialisation: normal(0, 0.02) weights, ones for norms; deterministic for a seed.
  void init_weights(uint64_t seed, double std = 0.02);
  // Every base tensor under its Hugging Face name (lm_head.weight omitted when tied).
  std::vector<std::pair<std::string, torch::Tensor>> hf_state() const;

  const ModelConfig& config() const { return cfg_; }
  torch::Device device() const { return embed_weight().device(); }
  torch::ScalarType dtype() const { return embed_weight().scalar_type(); }
  const torch::Tensor& embed_weight() const;
  int64_t num_parameters() const;

 private:
  torch::Tensor run(const torch::Tensor& ids, const torch::Tensor& positions, int64_t max_position,
                    const torch::Tensor& mask, KvCache* cache, const void* row_decode = nullptr);
  // cos [b, L, 1, D] and sin half-table [b, L, 1, D/2] for positions (or 0..len-1 when undefined); every
  // position is below max_position.
  std::pair<torch::Tensor, torch::Tensor> rope(const torch::Tensor& positions, int64_t len, int64_t max_position);

  ModelConfig cfg_;
  std::shared_ptr<DecoderModelImpl> model_;
  torch::Tensor lm_head_weight_;  // undefined when tied
  torch::Tensor rope_cos_, rope_sin_;  // [max_pos, head_dim] fp32 tables, grown on demand
  // Guards the tables: policies forked for parallel evaluation share one model, and whichever thread first needs
  // a longer table grows it (unguarded, a reader could index a table being replaced: "index out of range").
  std::shared_ptr<std::mutex> rope_mutex_ = std::make_shared<std::mutex>();
  LoraConfig lora_cfg_;
  bool has_lora_ = false, adapters_enabled_ = true, merged_ = false;
};
TORCH_MODULE(CausalLM);

torch::ScalarType dtype_from_name(const std::string& name);  // "float32" | "bfloat16" | "float16"
std::string dtype_name(torch::ScalarType t);

}  // namespace russ::model

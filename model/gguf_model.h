// GGUF checkpoints <-> CausalLM: the `llama`, `qwen2` and `qwen3` architectures' metadata onto ModelConfig, ggml
// tensor names onto Hugging Face ones (blk.N.attn_q.weight → model.layers.N.self_attn.q_proj.weight), weights
// dequantised to float32, and llama.cpp's converter's Q/K row permutation (Llama family only: its interleaved
// rotary layout) undone so the rotate-half RoPE of transformer.cpp applies. The export writes the inverse: a GGUF
// llama.cpp loads (F32 norms, F16 or Q8_0 matrices, the tokenizer's metadata).
#pragma once

#include <map>
#include <string>

#include <torch/torch.h>

#include "model/checkpoint.h"
#include "model/gguf.h"
#include "model/model_config.h"
#include "model/transformer.h"

namespace russ::model {

// The transformer's shape from a GGUF's metadata and tensor table (checked against the tensors' shapes, so an
// absurd size is refused before anything is allocated).
ModelConfig gguf_model_config(const GgufFile& f);
// Every weight under its Hugging Face name, float32, Q/K rows in HF order.
std::map<std::string, torch::Tensor> gguf_hf_tensors(const GgufFile& f, const ModelConfig& c);
CausalLM load_gguf_model(const std::string& path, const LoadOptions& opt = {});

// llama.cpp's LlamaModel.permute (HF → GGUF row order) and its inverse, on a [n_head * head_dim, ...] weight.
torch::Tensor gguf_permute_qk(const torch::Tensor& w, int64_t n_head);
torch::Tensor gguf_unpermute_qk(const torch::Tensor& w, int64_t n_head);

struct GgufExportOptions {
  std::string type = "f16";  // "f16" | "q8_0" | "f32": the 2-D weight matrices; norms stay F32
  std::string name;          // general.name
  // Tokenizer metadata (tokenizer.ggml.*, tokenizer.chat_template) is copied from this GGUF when given
  // (the tuned model's base); otherwise written from the tokenizer (byte-level BPE only).
  std::string tokenizer_gguf;
  const Tokenizer* tokenizer = nullptr;
  std::string chat_template;  // written as tokenizer.chat_template when not copied
};
// Writes `model` (LoRA merged first if it has adapters) as a GGUF version 3 file, atomically.
void export_gguf(CausalLM& model, const std::string& path, const GgufExportOptions& opt);

}  // namespace russ::model

// Checkpoints in Hugging Face layout: safetensors tensors <-> torch, model directories (config.json +
// model.safetensors or a sharded index + tokenizer files) and PEFT LoRA adapters (adapter_config.json +
// adapter_model.safetensors with PEFT's tensor names and shapes). Bad files are russ::Error, never a crash.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <torch/torch.h>

#include "model/tokenizer.h"
#include "model/transformer.h"

namespace russ::model {

using NamedTensors = std::vector<std::pair<std::string, torch::Tensor>>;

// Reads every tensor of one .safetensors file into owned CPU tensors (F32/BF16/F16 and integer dtypes).
std::map<std::string, torch::Tensor> load_safetensors(const std::string& path);
// Writes tensors (moved to CPU, contiguous) atomically; `dtype` converts floating tensors when given.
void save_safetensors(const std::string& path, const NamedTensors& tensors,
                      const std::map<std::string, std::string>& metadata = {{"format", "pt"}},
                      std::optional<torch::ScalarType> dtype = std::nullopt);

// model.safetensors, or every shard listed by model.safetensors.index.json (checked against the shards).
std::map<std::string, torch::Tensor> load_checkpoint_tensors(const std::string& dir);

struct LoadOptions {
  std::string device = "cpu";
  std::string dtype;  // "" = config.json's torch_dtype
};
// A model directory as transformers writes it (Qwen3ForCausalLM / Qwen2ForCausalLM / LlamaForCausalLM), or a .gguf
// file (gguf_model.h: dequantised to float32). Base weights are loaded without autograd history and with
// requires_grad=false only once LoRA is added.
CausalLM load_pretrained(const std::string& dir, const LoadOptions& opt = {});
// Copies named HF tensors into the model: names and shapes must match exactly (tied lm_head.weight and
// rotary inv_freq buffers are skipped); `where` names the source in errors.
void assign_hf_tensors(CausalLM& model, const std::map<std::string, torch::Tensor>& tensors, const std::string& where);

// The tokenizer that belongs to a model path: a .gguf file's own (tokenizer.ggml.*), or a directory's
// tokenizer.model (SentencePiece; Llama-2-style directories ship both) or tokenizer.json (byte-level BPE).
Tokenizer load_tokenizer_for(const std::string& model_path);

struct SaveOptions {
  std::string dtype;  // "" = the model's dtype
  const Tokenizer* tokenizer = nullptr;  // writes tokenizer.model (BPE: tokenizer.json) + tokenizer_config.json when given
};
// Writes config.json, generation_config.json, model.safetensors (and tokenizer files). The base weights are written
// as they are: merge LoRA first to ship a merged model.
void save_pretrained(CausalLM& model, const std::string& dir, const SaveOptions& opt = {});

// PEFT: "base_model.model.<module path>.lora_A.weight" [r, in] and ".lora_B.weight" [out, r].
void save_peft_adapter(CausalLM& model, const std::string& dir, const std::string& base_model_name = "");
// Adds adapters from adapter_config.json and fills them from adapter_model.safetensors.
void load_peft_adapter(CausalLM& model, const std::string& dir);
LoraConfig read_peft_config(const std::string& path);

}  // namespace russ::model

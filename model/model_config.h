// ModelConfig: the transformer's shape read from (and written back to) a Hugging Face config.json, for the
// Qwen3 and Llama families. Torch-free: a plain struct plus the JSON it came from.
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

namespace russ::model {

struct ModelConfig {
  std::string model_type = "qwen3";  // "qwen3" or "llama"
  int64_t vocab_size = 4000;
  int64_t hidden_size = 256;
  int64_t intermediate_size = 768;
  int64_t num_hidden_layers = 4;
  int64_t num_attention_heads = 4;
  int64_t num_key_value_heads = 2;
  int64_t head_dim = 64;  // decoupled from hidden_size / heads (Qwen3); Llama defaults to hidden / heads
  double rms_norm_eps = 1e-6;
  double rope_theta = 1000000.0;
  int64_t max_position_embeddings = 4096;
  bool tie_word_embeddings = true;
  bool attention_bias = false;
  bool qk_norm = true;  // per-head q/k RMSNorm: Qwen3 yes, Llama no
  std::string torch_dtype = "float32";  // "float32", "bfloat16" or "float16"
  int64_t bos_token_id = -1;
  int64_t eos_token_id = -1;
  int64_t pad_token_id = -1;

  // The config.json this came from (unknown keys are kept so saving writes them back).
  nlohmann::json original = nlohmann::json::object();

  int64_t q_dim() const { return num_attention_heads * head_dim; }
  int64_t kv_dim() const { return num_key_value_heads * head_dim; }
  int64_t group() const { return num_attention_heads / num_key_value_heads; }
};

// Parses a config.json document; `where` names it in errors. Accepts rope_parameters and dtype (transformers >= 5)
// as well as rope_theta and torch_dtype. Rejects rope scaling other than "default" and unknown model types.
ModelConfig parse_model_config(const nlohmann::json& j, const std::string& where);
ModelConfig load_model_config(const std::string& path);
// The config.json a transformers installation loads (architectures, model_type, every shape key).
nlohmann::json model_config_to_json(const ModelConfig& c);
// Checks divisibility and positivity; throws russ::Error naming the key.
void validate_model_config(const ModelConfig& c, const std::string& where);

}  // namespace russ::model

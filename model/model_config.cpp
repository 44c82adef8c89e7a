// Hugging Face config.json <-> ModelConfig for Qwen3 and Llama (both key spellings of transformers 4.x and 5.x).
#include "model/model_config.h"

#include <cmath>
#include <limits>
#include <type_traits>

#include "common/error.h"
#include "common/source_map.h"

namespace russ::model {
namespace {

// The largest model validate_model_config accepts (parameters): far beyond any CPU, a bound for hostile files.
constexpr double kMaxModelParameters = 1e12;

template <class T>
T get_or(const nlohmann::json& j, const char* key, T fallback, const std::string& where) {
  if (!j.contains(key) || j[key].is_null()) return fallback;
  const nlohmann::json& v = j[key];
  if constexpr (std::is_same_v<T, int64_t>) {  // no silent truncation of 30.5 or wrap of 2^64 - 1
    if (!v.is_number_integer() ||
        (v.is_number_unsigned() && v.get<uint64_t>() > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())))
      fail(Location{where, 0, 0, std::string("/") + key}, std::string("config key '") + key + "' must be an integer within 64 bits",
           "compare it with a config.json written by transformers");
  }
  try {
    return v.get<T>();
  } catch (const nlohmann::json::exception&) {
    fail(Location{where, 0, 0, std::string("/") + key}, std::string("config key '") + key + "' has the wrong type",
         "compare it with a config.json written by transformers");
  }
}

}  // namespace

ModelConfig parse_model_config(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) fail(Location{where}, "a model config must be a JSON object");
  ModelConfig c;
  c.original = j;
  c.model_type = get_or<std::string>(j, "model_type", "", where);
  if (c.model_type != "qwen3" && c.model_type != "llama" && c.model_type != "qwen2")
    fail(Location{where, 0, 0, "/model_type"}, "unsupported model_type '" + c.model_type + "'",
         "russ implements the 'qwen3', 'qwen2' and 'llama' families");
  c.qk_norm = c.model_type == "qwen3";
  c.vocab_size = get_or<int64_t>(j, "vocab_size", -1, where);
  c.hidden_size = get_or<int64_t>(j, "hidden_size", -1, where);
  c.intermediate_size = get_or<int64_t>(j, "intermediate_size", -1, where);
  c.num_hidden_layers = get_or<int64_t>(j, "num_hidden_layers", -1, where);
  c.num_attention_heads = get_or<int64_t>(j, "num_attention_heads", -1, where);
  // Defaults as transformers' config classes set them: Qwen3Config has num_key_value_heads = 32 and
  // head_dim = 128; LlamaConfig derives both (kv heads = attention heads, head_dim = hidden / heads).
  // An explicit null means "derive" in both.
  const bool qwen3 = c.model_type == "qwen3";
  const int64_t derived_head_dim = c.num_attention_heads > 0 ? c.hidden_size / c.num_attention_heads : -1;
  if (!j.contains("num_key_value_heads")) c.num_key_value_heads = qwen3 ? 32 : c.num_attention_heads;
  else if (j["num_key_value_heads"].is_null()) c.num_key_value_heads = c.num_attention_heads;
  else c.num_key_value_heads = get_or<int64_t>(j, "num_key_value_heads", c.num_attention_heads, where);
  if (!j.contains("head_dim")) c.head_dim = qwen3 ? 128 : derived_head_dim;
  else if (j["head_dim"].is_null()) c.head_dim = derived_head_dim;
  else c.head_dim = get_or<int64_t>(j, "head_dim", derived_head_dim, where);

  c.rms_norm_eps = get_or<double>(j, "rms_norm_eps", 1e-6, where);
  c.max_position_embeddings = get_or<int64_t>(j, "max_position_embeddings", 4096, where);
  c.tie_word_embeddings = get_or<bool>(j, "tie_word_embeddings", false, where);
  // Qwen2 always has q/k/v biases (and none on o_proj); its config.json has no attention_bias key.
  c.attention_bias = c.model_type == "qwen2" ? true : get_or<bool>(j, "attention_bias", false, where);
  if (get_or<bool>(j, "mlp_bias", false, where))
    fail(Location{where, 0, 0, "/mlp_bias"}, "mlp_bias=true is not supported", "use a checkpoint without MLP biases");
  const std::string act = get_or<std::string>(j, "hidden_act", "silu", where);
  if (act != "silu")
    fail(Location{where, 0, 0, "/hidden_act"}, "hidden_act '" + act + "' is not supported", "only SwiGLU (silu)");

  // RoPE: top-level rope_theta (4.x) or rope_parameters {rope_type, rope_theta} (5.x); only unscaled RoPE.
  c.rope_theta = get_or<double>(j, "rope_theta", 10000.0, where);
  if (j.contains("rope_parameters") && j["rope_parameters"].is_object()) {
    const auto& rp = j["rope_parameters"];
    c.rope_theta = get_or<double>(rp, "rope_theta", c.rope_theta, where);
    const std::string type = get_or<std::string>(rp, "rope_type", "default", where);
    if (type != "default")
      fail(Location{where, 0, 0, "/rope_parameters/rope_type"}, "rope_type '" + type + "' is not supported",
           "russ implements unscaled RoPE only");
  }
  if (j.contains("rope_scaling") && !j["rope_scaling"].is_null()) {
    const auto& rs = j["rope_scaling"];
    const std::string type = rs.is_object() ? get_or<std::string>(rs, "rope_type", get_or<std::string>(rs, "type", "", where), where) : "";
    if (type != "default")
      fail(Location{where, 0, 0, "/rope_scaling"}, "rope_scaling '" + type + "' is not supported",
           "russ implements unscaled RoPE only");
  }
  auto partial = [&](const nlohmann::json& obj, const std::string& ptr) {
    if (obj.contains("partial_rotary_factor") && !obj["partial_rotary_factor"].is_null() &&
        get_or<double>(obj, "partial_rotary_factor", 1.0, where) != 1.0)
      fail(Location{where, 0, 0, ptr + "/partial_rotary_factor"}, "partial rotary embeddings are not supported",
           "russ rotates the whole head_dim; transformers 4.x would rotate only part of it");
  };
  partial(j, "");
  if (j.contains("rope_parameters") && j["rope_parameters"].is_object()) partial(j["rope_parameters"], "/rope_parameters");
  if (get_or<bool>(j, "use_sliding_window", false, where))
    fail(Location{where, 0, 0, "/use_sliding_window"}, "sliding-window attention is not supported");

  // transformers 5 keeps `dtype` when both keys are present (`torch_dtype` is the 4.x spelling).
  c.torch_dtype = get_or<std::string>(j, "dtype", get_or<std::string>(j, "torch_dtype", "float32", where), where);
  auto id_or = [&](const char* key) -> int64_t {
    if (!j.contains(key) || j[key].is_null()) return -1;
    if (j[key].is_array()) {
      if (j[key].empty()) return -1;
      const nlohmann::json first = {{key, j[key][0]}};
      return get_or<int64_t>(first, key, -1, where);
    }
    return get_or<int64_t>(j, key, -1, where);
  };
  c.bos_token_id = id_or("bos_token_id");
  c.eos_token_id = id_or("eos_token_id");
  c.pad_token_id = id_or("pad_token_id");
  validate_model_config(c, where);
  return c;
}

void validate_model_config(const ModelConfig& c, const std::string& where) {
  auto positive = [&](int64_t v, const char* key) {
    if (v <= 0)
      fail(Location{where, 0, 0, std::string("/") + key}, std::string("'") + key + "' must be a positive integer",
           "set it in config.json");
  };
  positive(c.vocab_size, "vocab_size");
  positive(c.hidden_size, "hidden_size");
  positive(c.intermediate_size, "intermediate_size");
  positive(c.num_hidden_layers, "num_hidden_layers");
  positive(c.num_attention_heads, "num_attention_heads");
  positive(c.num_key_value_heads, "num_key_value_heads");
  positive(c.head_dim, "head_dim");
  // Bounds before anything is allocated: each dimension within what any released checkpoint uses, many times
  // over, so that products below cannot overflow and a hostile config.json cannot ask for exabytes.
  auto at_most = [&](int64_t v, int64_t limit, const char* key) {
    if (v > limit)
      fail(Location{where, 0, 0, std::string("/") + key},
           std::string("'") + key + "' = " + std::to_string(v) + " is beyond " + std::to_string(limit), "check the model's configuration");
  };
  at_most(c.vocab_size, int64_t{1} << 24, "vocab_size");
  at_most(c.hidden_size, int64_t{1} << 17, "hidden_size");
  at_most(c.intermediate_size, int64_t{1} << 19, "intermediate_size");
  at_most(c.num_hidden_layers, 1024, "num_hidden_layers");
  at_most(c.num_attention_heads, 1024, "num_attention_heads");
  at_most(c.num_key_value_heads, 1024, "num_key_value_heads");
  at_most(c.head_dim, 4096, "head_dim");
  at_most(c.max_position_embeddings, int64_t{1} << 24, "max_position_embeddings");
  if (c.max_position_embeddings <= 0)
    fail(Location{where, 0, 0, "/max_position_embeddings"}, "'max_position_embeddings' must be a positive integer");
  const double params = static_cast<double>(c.vocab_size) * static_cast<double>(c.hidden_size) * (c.tie_word_embeddings ? 1 : 2) +
                        static_cast<double>(c.num_hidden_layers) *
                            (static_cast<double>(c.hidden_size) * static_cast<double>(2 * c.q_dim() + 2 * c.kv_dim()) +
                             3.0 * static_cast<double>(c.hidden_size) * static_cast<double>(c.intermediate_size));
  if (params > kMaxModelParameters)
    fail(Location{where}, "the config describes " + std::to_string(static_cast<int64_t>(params / 1e9)) +
                              " billion parameters, beyond russ's limit of " +
                              std::to_string(static_cast<int64_t>(kMaxModelParameters / 1e9)) + " billion",
         "check the dimensions in config.json");
  if (!std::isfinite(c.rope_theta) || c.rope_theta <= 0)
    fail(Location{where, 0, 0, "/rope_theta"}, "'rope_theta' must be a finite number > 0");
  if (!std::isfinite(c.rms_norm_eps) || c.rms_norm_eps <= 0 || c.rms_norm_eps >= 1)
    fail(Location{where, 0, 0, "/rms_norm_eps"}, "'rms_norm_eps' must be in (0, 1)");
  if (c.head_dim % 2 != 0) fail(Location{where, 0, 0, "/head_dim"}, "head_dim must be even for RoPE");
  if (c.model_type == "llama" && (c.hidden_size % c.num_attention_heads != 0 || c.head_dim != c.hidden_size / c.num_attention_heads))
    fail(Location{where, 0, 0, "/head_dim"},
         "a llama model needs hidden_size divisible by num_attention_heads and head_dim = hidden_size / num_attention_heads",
         "transformers' LlamaConfig rejects or ignores other shapes; use model_type qwen3 for a decoupled head_dim");
  if (c.num_attention_heads % c.num_key_value_heads != 0)
    fail(Location{where, 0, 0, "/num_key_value_heads"},
         "num_attention_heads (" + std::to_string(c.num_attention_heads) + ") is not a multiple of num_key_value_heads (" +
             std::to_string(c.num_key_value_heads) + ")");
  if (c.torch_dtype != "float32" && c.torch_dtype != "bfloat16" && c.torch_dtype != "float16")
    fail(Location{where, 0, 0, "/torch_dtype"}, "unsupported dtype '" + c.torch_dtype + "'",
         "use float32, bfloat16 or float16");
}

ModelConfig load_model_config(const std::string& path) {
  const Document doc = load_document(path);
  return parse_model_config(doc.value, path);
}

nlohmann::json model_config_to_json(const ModelConfig& c) {
  nlohmann::json j = c.original.is_object() ? c.original : nlohmann::json::object();
  j.erase("rope_parameters");
  j.erase("dtype");
  j["architectures"] = {c.model_type == "qwen3" ? "Qwen3ForCausalLM"
                        : c.model_type == "qwen2" ? "Qwen2ForCausalLM" : "LlamaForCausalLM"};
  j["model_type"] = c.model_type;
  j["vocab_size"] = c.vocab_size;
  j["hidden_size"] = c.hidden_size;
  j["intermediate_size"] = c.intermediate_size;
  j["num_hidden_layers"] = c.num_hidden_layers;
  j["num_attention_heads"] = c.num_attention_heads;
  j["num_key_value_heads"] = c.num_key_value_heads;
  j["head_dim"] = c.head_dim;
  j["hidden_act"] = "silu";
  j["rms_norm_eps"] = c.rms_norm_eps;
  j["rope_theta"] = c.rope_theta;
  j["rope_scaling"] = nullptr;
  j["max_position_embeddings"] = c.max_position_embeddings;
  j["tie_word_embeddings"] = c.tie_word_embeddings;
  if (c.model_type != "qwen2") j["attention_bias"] = c.attention_bias;
  j["attention_dropout"] = 0.0;
  j["torch_dtype"] = c.torch_dtype;
  if (c.model_type == "llama") j["mlp_bias"] = false;
  if (c.model_type == "qwen3") j["use_sliding_window"] = false;
  if (c.bos_token_id >= 0) j["bos_token_id"] = c.bos_token_id;
  if (c.eos_token_id >= 0) j["eos_token_id"] = c.eos_token_id;
  if (c.pad_token_id >= 0) j["pad_token_id"] = c.pad_token_id;
  j["use_cache"] = true;
  return j;
}

}  // namespace russ::model

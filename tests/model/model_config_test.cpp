// Tests that config.json defaults follow transformers' config classes (Qwen3Config, LlamaConfig) and that
// shapes or RoPE variants russ does not implement are refused instead of silently mis-loaded.
#include <gtest/gtest.h>

#include "common/error.h"
#include "model/model_config.h"

using namespace russ::model;
using nlohmann::json;

namespace {
json base(const std::string& type) {
  return {{"model_type", type}, {"vocab_size", 100}, {"hidden_size", 64}, {"intermediate_size", 96},
          {"num_hidden_layers", 2}, {"num_attention_heads", 4}};
}
}  // namespace

TEST(ModelConfig, Qwen3DefaultsAreTheConfigClassDefaults) {
  json j = base("qwen3");
  j["num_attention_heads"] = 32;
  const ModelConfig c = parse_model_config(j, "config.json");
  EXPECT_EQ(c.head_dim, 128) << "Qwen3Config.head_dim defaults to 128, not hidden / heads";
  EXPECT_EQ(c.num_key_value_heads, 32) << "Qwen3Config.num_key_value_heads defaults to 32";
  j["num_key_value_heads"] = nullptr;
  j["head_dim"] = nullptr;
  const ModelConfig d = parse_model_config(j, "config.json");
  EXPECT_EQ(d.num_key_value_heads, 32) << "null means: as many as attention heads";
  EXPECT_EQ(d.head_dim, 2);
}

TEST(ModelConfig, LlamaDerivesHeadDimAndKvHeads) {
  const ModelConfig c = parse_model_config(base("llama"), "config.json");
  EXPECT_EQ(c.head_dim, 16);
  EXPECT_EQ(c.num_key_value_heads, 4);
}

TEST(ModelConfig, LlamaWithDecoupledHeadDimIsRefused) {
  json j = base("llama");
  j["head_dim"] = 32;
  EXPECT_THROW(parse_model_config(j, "config.json"), russ::Error);
  json k = base("llama");
  k["num_attention_heads"] = 5;  // 64 % 5 != 0
  EXPECT_THROW(parse_model_config(k, "config.json"), russ::Error);
}

TEST(ModelConfig, PartialRotaryIsRefusedAndDtypeWinsOverTorchDtype) {
  json j = base("qwen3");
  j["head_dim"] = 16;
  j["num_key_value_heads"] = 4;
  j["partial_rotary_factor"] = 0.5;
  EXPECT_THROW(parse_model_config(j, "config.json"), russ::Error);
  j.erase("partial_rotary_factor");
  j["rope_parameters"] = {{"rope_type", "default"}, {"rope_theta", 1e6}, {"partial_rotary_factor", 0.25}};
  EXPECT_THROW(parse_model_config(j, "config.json"), russ::Error);
  j["rope_parameters"].erase("partial_rotary_factor");
  j["dtype"] = "bfloat16";
  j["torch_dtype"] = "float32";
  EXPECT_EQ(parse_model_config(j, "config.json").torch_dtype, "bfloat16");
}

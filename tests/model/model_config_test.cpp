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

// Issue 22: a hostile config.json is refused with the field named before anything is allocated.
TEST(ModelConfig, HostileDimensionsAndConstantsAreRefusedNamingTheField) {
  auto pointer_of = [](const json& j) -> std::string {
    try {
      parse_model_config(j, "config.json");
    } catch (const russ::Error& e) {
      return e.where().pointer.empty() ? std::string("(whole file)") : e.where().pointer;
    }
    return "";
  };
  const std::vector<std::pair<std::pair<std::string, json>, std::string>> cases = {
      {{"num_hidden_layers", 1000000}, "/num_hidden_layers"},
      {{"num_hidden_layers", 30.5}, "/num_hidden_layers"},            // no silent truncation
      {{"vocab_size", 18446744073709551615ull}, "/vocab_size"},      // no wrap to -1
      {{"hidden_size", 1e30}, "/hidden_size"},
      {{"max_position_embeddings", 0}, "/max_position_embeddings"},
      {{"rope_theta", -1.0}, "/rope_theta"},
      {{"rms_norm_eps", 0.0}, "/rms_norm_eps"},
      {{"rms_norm_eps", 5.0}, "/rms_norm_eps"},
      {{"eos_token_id", json::array({"two"})}, "/eos_token_id"},
  };
  for (const auto& [kv, pointer] : cases) {
    json j = base("llama");
    j[kv.first] = kv.second;
    EXPECT_EQ(pointer_of(j), pointer) << kv.first << " = " << kv.second.dump();
  }
  json big = base("llama");  // each dimension in range, their product a few trillion parameters
  big["hidden_size"] = 65536;
  big["num_attention_heads"] = 512;
  big["intermediate_size"] = 262144;
  big["num_hidden_layers"] = 1000;
  EXPECT_EQ(pointer_of(big), "(whole file)");
  EXPECT_EQ(pointer_of(base("llama")), "") << "the ordinary config still parses";
}

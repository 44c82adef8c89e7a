// Shared fixtures of the model tests: a tiny config, a tokenizer trained once on protocol-style text, the handbook's
// tool catalog, temporary directories and a JSON-schema check of generated tool calls.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <unistd.h>
#include <string>

#include <nlohmann/json.hpp>

#include "model/model_config.h"
#include "model/tokenizer.h"

namespace russ::model::testing {

inline ModelConfig tiny_config(const std::string& type = "qwen3", int64_t vocab = 128) {
  ModelConfig c;
  c.model_type = type;
  c.qk_norm = type == "qwen3";
  c.vocab_size = vocab;
  c.hidden_size = 32;
  c.intermediate_size = 64;
  c.num_hidden_layers = 2;
  c.num_attention_heads = 4;
  c.num_key_value_heads = 2;
  c.head_dim = type == "llama" ? 8 : 16;  // llama: head_dim = hidden / heads (transformers' LlamaConfig)
  c.rope_theta = 10000.0;
  c.max_position_embeddings = 512;
  c.tie_word_embeddings = type == "qwen3";
  return c;
}

inline std::string temp_dir(const std::string& name) {
  const auto p = std::filesystem::temp_directory_path() / ("russ_model_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

inline nlohmann::json handbook_tools() {
  const std::string path = std::string(RUSS_DEFAULT_HANDBOOK) + "/tools.json";
  std::ifstream in(path);
  return nlohmann::json::parse(in)["tools"];
}

// {"name": "...", "arguments": {...}} with ", " and ": " separators, name first (the protocol renderer's form).
std::string render_call(const std::string& name, const nlohmann::json& args);

// Renders calls the way the protocol does and trains a small tokenizer on them (once per process).
const Tokenizer& protocol_tokenizer();

// "" when `call` (a parsed {"name", "arguments"} object) satisfies the catalog's schema, else the reason.
std::string schema_violation(const nlohmann::json& tools, const nlohmann::json& call);

}  // namespace russ::model::testing

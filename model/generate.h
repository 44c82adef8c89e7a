// Batched autoregressive generation over a preallocated KV cache: prompts of different lengths (left padded,
// per-row RoPE positions), greedy / temperature / top-k / top-p sampling, stop strings, end-of-sequence ids,
// the log-probability of every sampled token, and optional tool-call constrained decoding (tool_constraint.h).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/tokenizer.h"
#include "model/tool_constraint.h"
#include "model/transformer.h"

namespace russ::model {

struct GenerationOptions {
  int max_new_tokens = 128;
  double temperature = 0.0;  // 0 = greedy
  int top_k = 0;             // 0 = off
  double top_p = 1.0;        // 1 = off
  uint64_t seed = 0;
  std::vector<std::string> stop;  // stop strings: generation ends once the text contains one (text is cut before it)
  std::vector<int> eos_ids;       // empty = the tokenizer's </s> and <|im_end|>, else config.json's eos_token_id
  bool constrained = false;       // force <think>…</think><tool>{schema-valid call}</tool>
  ToolGrammarOptions grammar;
};

struct Generation {
  std::vector<int> tokens;      // generated ids (including a final end-of-sequence id)
  std::vector<float> logprobs;  // log p(token) under softmax(logits / T) over the whole vocabulary (T = 1 if greedy),
                                // i.e. what a forward pass of the same policy recomputes; masks and top-k/p excluded
  std::string text;             // decoded generated text, cut before a stop string
  std::string finish_reason;    // "eos", "stop", "length" or "constraint" (no token fits the grammar)
};

class Generator {
 public:
  // `tokenizer` may be null (no text, no stop strings, no constraint); `tools` is the catalog's tools array and
  // is required for constrained decoding.
  Generator(CausalLM model, const Tokenizer* tokenizer, const nlohmann::json& tools = nlohmann::json());
  ~Generator();

  std::vector<Generation> generate(const std::vector<std::vector<int>>& prompts, const GenerationOptions& opt);
  // One prompt, keeping the KV cache of this prompt + its response for the next call: the longest common prefix
  // of the next prompt with the cached tokens is not recomputed (an agent's prompt grows by appending the
  // response and the observation, so each step prefills only its new tokens). Same output as generate({prompt}).
  Generation generate_cached(const std::vector<int>& prompt, const GenerationOptions& opt);
  // Tokens whose keys/values the cache of generate_cached() holds, and how many the last call reused.
  const std::vector<int>& cached_tokens() const { return cached_tokens_; }
  int64_t reused_tokens() const { return reused_tokens_; }
  const ToolCallGrammar* grammar() const { return grammar_.get(); }

 private:
  std::vector<Generation> run(const std::vector<std::vector<int>>& prompts, const GenerationOptions& opt, bool reuse);

  CausalLM model_;
  const Tokenizer* tok_;
  std::unique_ptr<ToolCallGrammar> grammar_;
  nlohmann::json tools_;
  std::unique_ptr<KvCache> prefix_cache_;
  std::vector<int> cached_tokens_;
  int64_t reused_tokens_ = 0;
};

}  // namespace russ::model

// Batched autoregressive generation over a preallocated KV cache: prompts of different lengths (left padded,
// per-row RoPE positions) or rows of a persistent cache that keep each conversation's prefix; greedy /
// temperature / top-k / top-p sampling, stop strings, end-of-sequence ids, the log-probability of every sampled
// token, and optional tool-call constrained decoding (tool_constraint.h).
#pragma once

#include <functional>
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
  // Constrained decoding with a grammar per prompt (e.g. enums restricted to each row's context; the caller
  // compiles them, with `grammar`'s options, and keeps them alive during the call); empty = the generator's
  // own grammar of its tool catalog for every row. Sized like the prompts when set.
  std::vector<const ToolCallGrammar*> row_grammars;
};

struct Generation {
  std::vector<int> tokens;      // generated ids (including a final end-of-sequence id)
  std::vector<float> logprobs;  // log p(token) under softmax(logits / T) over the whole vocabulary (T = 1 if greedy),
                                // i.e. what a forward pass of the same policy recomputes; masks and top-k/p excluded
  std::string text;             // decoded generated text, cut before a stop string
  std::string finish_reason;    // "eos", "stop", "length" or "constraint" (no token fits the grammar)
};

// Token counts of the row-cached calls (generate_cached / generate_rows), for throughput reports.
struct GenerationStats {
  int64_t calls = 0;
  int64_t prompt_tokens = 0;     // prompt tokens asked for
  int64_t prefilled_tokens = 0;  // of those, computed (the rest came from the row caches)
  int64_t generated_tokens = 0;
};

class Generator {
 public:
  // `tokenizer` may be null (no text, no stop strings, no constraint); `tools` is the catalog's tools array and
  // is required for constrained decoding.
  Generator(CausalLM model, const Tokenizer* tokenizer, const nlohmann::json& tools = nlohmann::json());
  ~Generator();

  // One left-padded batch over a fresh cache; every row is fed until all are done.
  std::vector<Generation> generate(const std::vector<std::vector<int>>& prompts, const GenerationOptions& opt);
  // Several prompts over a persistent cache of independent rows: each prompt continues the free row whose cached
  // tokens share the longest prefix with it, so only its new tokens are prefilled (an agent's prompt grows by
  // appending the response and the observation); the rows then decode together, one token per unfinished row per
  // step, each attending to its own cells (no padding). Rows not used by a call keep their tokens for later
  // calls. Same output as generate({p}) for each prompt p (greedy: up to the rounding of batched products).
  std::vector<Generation> generate_rows(const std::vector<std::vector<int>>& prompts, const GenerationOptions& opt);
  // generate_rows({prompt}).
  Generation generate_cached(const std::vector<int>& prompt, const GenerationOptions& opt);
  // Tokens whose keys/values the row of the last call's first prompt holds, and how many of them it reused.
  const std::vector<int>& cached_tokens() const;
  int64_t reused_tokens() const { return reused_tokens_; }
  const GenerationStats& stats() const { return stats_; }
  const ToolCallGrammar* grammar() const { return grammar_.get(); }

 private:
  // Advance(rows fed, their tokens) -> logits of the next position, one row per fed row (compact) or per batch row.
  using Advance = std::function<torch::Tensor(const std::vector<int>&, const std::vector<int64_t>&)>;
  std::vector<Generation> decode(int B, torch::Tensor logits, const GenerationOptions& opt, const Advance& advance,
                                 bool compact);
  void check_prompts(const std::vector<std::vector<int>>& prompts) const;
  std::vector<int> eos_ids(const GenerationOptions& opt) const;
  const ToolCallGrammar* grammar_for(const GenerationOptions& opt);
  void ensure_rows(int rows, int64_t capacity);

  CausalLM model_;
  const Tokenizer* tok_;
  std::unique_ptr<ToolCallGrammar> grammar_;
  std::unique_ptr<ToolCallGrammar> call_grammar_;  // compiled with call_grammar_opt_
  ToolGrammarOptions call_grammar_opt_;
  nlohmann::json tools_;
  std::unique_ptr<KvCache> rows_cache_;
  std::vector<std::vector<int>> row_tokens_;  // per row: the tokens its cells hold
  int last_row_ = -1;
  int64_t reused_tokens_ = 0;
  GenerationStats stats_;
};

}  // namespace russ::model

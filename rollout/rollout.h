// Rollout: experience for PPO from the current policy. A Sample is one sampled response to one state (prompt
// tokens, response tokens, the dense reward of the response against the expert's reference call at that
// state) plus, after score_samples(), the per-token log-probabilities under the policy, under the reference
// policy (the same network with its LoRA adapter switched off — no second copy) and the value-head values.
//   step mode:    states are the trace dataset's contexts (one per step record), one response each (the paper);
//   episode mode: the policy drives the simulator (run_sim_scan) and the expert supplies the reference call
//                 at every state the policy reaches, so the policy is scored on its own mistakes too.
// Generation is batched over the KV cache (model/generate.h), with tool-call constrained decoding by default.
// Constrained decoding samples from softmax(logits / T) restricted to the tokens the grammar allows (the decoder
// samples first and masks only on rejection, which draws from exactly that renormalised distribution), so that is
// the policy PPO must train: each sample records the allowed set at every response position (replayed from the
// grammar) and forward_batch() computes log-probabilities, entropy and hence ratio and KL under the same mask.
// Tokens the grammar forces (one allowed token) then have log-probability exactly 0 and no gradient. Without the
// record (unconstrained decoding, or cleared) the log-probabilities are over the whole vocabulary, as generate.h
// reports them. The value of response token j is the value head on the hidden state that predicts it (the state
// before the token).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "datasets/chat_template.h"
#include "guidelines/handbook.h"
#include "model/generate.h"
#include "model/tokenizer.h"
#include "model/transformer.h"
#include "reward/dense_reward.h"

namespace russ::rollout {

struct RolloutOptions {
  int max_new_tokens = 160;
  double temperature = 0.7;     // TRL PPOConfig default; 0 = greedy (evaluation)
  int top_k = 0;
  double top_p = 1.0;
  bool constrained = true;      // <think>…</think><tool>{schema-valid call}</tool>
  int max_think_chars = 400;    // constrained: then only </think> may follow
  bool record_allowed = true;   // constrained: keep each response position's allowed set (Sample::allowed)
  // The grammar evaluation decodes with (eval/model_policy.h ModelPolicyOptions), so PPO trains the distribution
  // that is evaluated: keys in sorted order, and the context keys' values only those each context's guideline
  // states (model::restrict_enums_to_context; one step's values together). Empty keys: the catalog's schemas.
  bool sorted_keys = true;
  std::vector<std::string> context_enum_keys;
  bool one_step_values = true;
  int generation_batch = 8;     // prompts per generate() call (step mode)
  uint64_t seed = 0;            // sampler seed of this rollout
};

// One state to act in: the prompt the policy sees and the expert's call there.
struct StepContext {
  std::string id;               // "<episode>#<step>"
  std::vector<int> prompt_ids;  // the rendered prompt, encoded as the runtime encodes it
  ToolCall reference;
  std::string guideline;        // the retrieved guideline as the prompt shows it (grounded decoding)
};

struct Sample {
  std::string context_id;
  std::vector<int64_t> prompt;          // prompt ids (no BOS, as the runtime encodes prompts)
  std::vector<int64_t> response;        // sampled ids, the final end-of-turn id included when it stopped
  std::string text;                     // response text without <|im_end|>
  std::string finish_reason;            // generate.h: eos | stop | length | constraint
  bool eos = false;                     // ended with an end-of-sequence id
  ToolCall reference;
  RewardBreakdown breakdown;
  double score = 0;                     // dense reward (eq. 1-4); trainer shaping comes on top
  std::vector<float> sampler_logprobs;  // from the sampler (whole vocabulary, see generate.h)
  // Constrained decoding: the grammar's allowed set at every response position, `allowed_words` 64-bit words of
  // vocabulary bits per position, and the size of each set (1 = forced). Empty when decoding was unconstrained.
  std::vector<uint64_t> allowed;
  int64_t allowed_words = 0;
  std::vector<int32_t> allowed_count;
  // Filled by score_samples(), one per response token:
  std::vector<float> logprobs, ref_logprobs, values;
};

// Value head: one linear map of the last (final-norm) hidden state to a scalar, in fp32. Saved as
// value_head.safetensors with TRL's AutoModelForCausalLMWithValueHead names (v_head.summary.weight/bias).
class ValueHeadImpl : public torch::nn::Module {
 public:
  explicit ValueHeadImpl(int64_t hidden);
  torch::Tensor forward(const torch::Tensor& hidden);  // [..., H] -> [...]
  torch::nn::Linear summary{nullptr};
};
TORCH_MODULE(ValueHead);

// Right-padded batch of (prompt + response) sequences and the response-token view of it.
struct TokenBatch {
  torch::Tensor ids;       // [B, L] int64
  torch::Tensor attn;      // [B, L] int64, undefined when no row is padded
  torch::Tensor gather;    // [B, T] int64: position of the hidden state that predicts response token j
  torch::Tensor targets;   // [B, T] int64: response ids (0 at padding)
  torch::Tensor mask;      // [B, T] float: 1 on response tokens, 0 on padding (prompts are never in this view)
  torch::Tensor choice;    // [B, T] float: the response tokens where the policy had a choice (more than one token
                           // allowed); equals mask when no row carries an allowed set
  torch::Tensor allowed;   // [B, T, V] bool: the grammar's allowed set per response token (all true at padding);
                           // undefined when no row carries one
  int64_t tokens = 0;      // real tokens (prompt + response) in the batch
};
// `vocab` is the model's vocabulary size (needed for the allowed-set view; 0 = leave it out).
TokenBatch make_batch(const std::vector<Sample>& samples, const std::vector<size_t>& rows, int64_t vocab = 0);

struct ForwardOut {
  torch::Tensor logprobs;  // [B, T] log softmax(logits / T) of the response tokens, restricted to batch.allowed when
                           // it is defined (0 at padding)
  torch::Tensor values;    // [B, T] (undefined if not asked)
  torch::Tensor entropy;   // [B, T] categorical entropy of the same distribution (undefined if not asked)
};
// One forward pass of the policy (and the value head when `head` is given); differentiable unless the caller
// holds a NoGradGuard. temperature <= 0 counts as 1. The value head reads the hidden states detached unless
// value_grad_into_policy: the value loss then trains the head only, not the policy's adapter (a separate critic, as
// TRL's value model and verl / OpenRLHF's critic are).
ForwardOut forward_batch(model::CausalLM& net, ValueHead* head, const TokenBatch& batch, double temperature, bool bf16,
                         bool entropy, bool value_grad_into_policy = false);

// Fills logprobs / values (adapters on) and ref_logprobs (adapters off) of every sample, `batch` rows per pass.
void score_samples(model::CausalLM& net, ValueHead& head, std::vector<Sample>& samples, double temperature, bool bf16,
                   int batch);

// Every record of a trace JSONL file as a state, its prompt rendered with the template of the record's own
// tools (records of another template version are an error); prompts over max_prompt_tokens (0 = no limit) are
// left out and counted in `skipped`.
std::vector<StepContext> load_step_contexts(const std::string& path, const ChatTemplateConfig& tmpl_cfg,
                                            const model::Tokenizer& tok, int max_prompt_tokens, size_t* skipped = nullptr);

// The sampler over the current weights of `net` (the generator shares the module, so updates are seen).
class Sampler {
 public:
  Sampler(model::CausalLM net, const model::Tokenizer& tok, const ChatTemplate& tmpl, const ToolCatalog& catalog);
  // Step mode: one response per context, generated `generation_batch` at a time, each scored.
  std::vector<Sample> sample_steps(const std::vector<StepContext>& contexts, const RolloutOptions& opt);
  // Episode mode: one closed-loop simulated examination per (guideline, seed); a sample per policy step.
  struct EpisodeSpec {
    const Guideline* guideline = nullptr;
    uint64_t seed = 0;
  };
  struct EpisodeStats {
    int episodes = 0, successes = 0, aborted = 0;  // aborted: the expert had no reference for the state
    double mean_steps = 0;
  };
  std::vector<Sample> sample_episodes(const Handbook& hb, const std::vector<EpisodeSpec>& specs, const RolloutOptions& opt,
                                      int max_episode_steps, EpisodeStats* stats = nullptr);

  std::vector<int> encode_prompt(const PromptInput& in) const;
  const model::Tokenizer& tokenizer() const { return tok_; }

 private:
  std::vector<Sample> generate(const std::vector<std::vector<int>>& prompts, const std::vector<ToolCall>& refs,
                               const std::vector<std::string>& ids, const std::vector<std::string>& guidelines,
                               const RolloutOptions& opt, uint64_t seed);
  // The grammar of one context under `opt` (cached by guideline text and options).
  const model::ToolCallGrammar& grammar_for(const std::string& guideline, const RolloutOptions& opt);

  model::CausalLM net_;
  const model::Tokenizer& tok_;
  const ChatTemplate& tmpl_;
  const ToolCatalog& catalog_;
  DenseArgumentReward reward_;
  model::Generator gen_;
  std::map<std::string, std::unique_ptr<model::ToolCallGrammar>> grammars_;
};

}  // namespace russ::rollout

// ModelPolicy — a CausalLM as an rt::Policy (and a BatchPolicy): renders the history with the ChatTemplate exactly as the SFT
// data was rendered (prompt = system, task + guideline, earlier responses and observations), generates
// greedily with the KV-cache Generator (tool-call constrained decoding on by default) and returns the
// response text. Every call goes through the generator's row cache (model/generate.h generate_rows): a history
// continues the cached row it extends, so each step prefills only its new tokens, single or batched. Part of
// russ_eval (links libtorch); the metrics stay in the torch-free russ_eval_core.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "datasets/chat_template.h"
#include "eval/evaluate.h"
#include "model/generate.h"
#include "model/tokenizer.h"
#include "model/transformer.h"
#include "agent/episode.h"

namespace russ {

struct ModelPolicyOptions {
  bool constrained = true;
  int max_new_tokens = 320;
  // Constrained decoding: after this many characters of <think> text only "</think>" may follow, so the call
  // always fits the token budget (a runaway rationale would otherwise end the step invalid at max_new_tokens).
  // The expert traces' rationales are at most 293 characters (configs/dataset.json), so 320 never cuts one short.
  int max_think_chars = 320;
  // Constrained decoding: the arguments' keys in sorted order, as every training target renders them.
  bool sorted_keys = true;
  // Constrained decoding grounded in the retrieved guideline (model::restrict_enums_to_context): these string
  // arguments keep only the enum values the guideline names (as the identifier or its words) and these numeric
  // arguments only the numbers it states, so the organ, landmarks, poses, instructions, speeds, forces and
  // thresholds of a call are ones the guideline gives. Empty = the catalog's schemas alone. Every guideline of the
  // handbook states each value its calls use for these keys (test
  // DeployModel.EveryGuidelineStatesTheValuesOfItsContextRestrictedArguments).
  std::vector<std::string> context_enum_keys = default_context_enum_keys();
  // With context_enum_keys: a call's grounded values come from one line of the guideline together (one step:
  // the validator requires each step's values in its own text), so the sweep's force comes with the sweep's speed.
  bool one_step_values = true;
  static std::vector<std::string> default_context_enum_keys() { return model::default_context_keys(); }
  static std::vector<std::string> name_context_enum_keys() { return model::name_context_keys(); }
  ChatTemplateConfig chat_template;  // must match the training data's template
  std::string adapter_dir;           // optional PEFT adapter on top of the model directory
};

class ModelPolicy : public BatchPolicy, public ForkablePolicy {
 public:
  // model_dir: an HF model directory with tokenizer.model; tools_openai: the catalog's OpenAI tools.
  ModelPolicy(const std::string& model_dir, const nlohmann::json& tools_openai, ModelPolicyOptions opt = {});
  ~ModelPolicy() override;
  std::string name() const override { return name_; }
  // One history: generation on the row cache (only the tokens new since the row's last call are prefilled).
  std::string respond(const rt::History& h) override;
  // A policy on the same weights and tokenizer with its own generator and cache (one per closed-loop worker).
  std::unique_ptr<rt::Policy> fork() const override;
  // Another tool set on the same weights (the copy probe's synthetic tasks): a new template and generator
  // (grammar), the row cache dropped.
  void set_tools(const nlohmann::json& tools_openai);
  std::string respond(const PromptInput& in);
  // Several histories in one batched generation on the row cache (evaluate_policy's lockstep mode).
  std::vector<std::string> respond_batch(const std::vector<const rt::History*>& histories) override;
  std::vector<std::string> respond_batch(const std::vector<PromptInput>& inputs);
  int64_t prompt_tokens() const { return prompt_tokens_; }  // of the last call
  // Token counts and generation wall time of this policy and all its forks so far: calls, prompt_tokens,
  // prefilled_tokens (not served by a row cache), generated_tokens, generation_s, generated_tokens_per_s.
  nlohmann::json generation_stats() const;

 private:
  std::string name_;
  ModelPolicyOptions opt_;
  std::shared_ptr<const model::Tokenizer> tok_;
  model::CausalLM model_{nullptr};
  ChatTemplate tmpl_;
  std::unique_ptr<model::Generator> gen_;
  int64_t prompt_tokens_ = 0;
  nlohmann::json tools_;
  struct Totals;  // shared by a policy and its forks
  std::shared_ptr<Totals> totals_;
  // Grammars with the context-restricted enums, one per guideline text (compiled on first use).
  std::map<std::string, std::unique_ptr<model::ToolCallGrammar>> context_grammars_;
  const model::ToolCallGrammar* context_grammar(const std::string& guideline);
  std::vector<model::Generation> generate(const std::vector<std::vector<int>>& prompts,
                                          const std::vector<const PromptInput*>& inputs);

  ModelPolicy(const ModelPolicy& other);  // fork()
};

// The prompt input of a runtime history: the task, the rendered guideline, every earlier (response, observation).
PromptInput prompt_input(const rt::History& h);

}  // namespace russ

// ModelPolicy — a CausalLM as an rt::Policy (and a BatchPolicy): renders the history with the ChatTemplate exactly as the SFT
// data was rendered (prompt = system, task + guideline, earlier responses and observations), generates
// greedily with the KV-cache Generator (tool-call constrained decoding on by default) and returns the
// response text. Single histories reuse the KV cache of the previous call's prompt + response (prefix cache). Part of russ_eval (links libtorch); the metrics stay in the torch-free russ_eval_core.
#pragma once

#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "datasets/chat_template.h"
#include "eval/evaluate.h"
#include "model/generate.h"
#include "model/tokenizer.h"
#include "model/transformer.h"
#include "runtime/episode.h"

namespace russ {

struct ModelPolicyOptions {
  bool constrained = true;
  int max_new_tokens = 320;
  ChatTemplateConfig chat_template;  // must match the training data's template
  std::string adapter_dir;           // optional PEFT adapter on top of the model directory
};

class ModelPolicy : public BatchPolicy, public ForkablePolicy {
 public:
  // model_dir: an HF model directory with tokenizer.model; tools_openai: the catalog's OpenAI tools.
  ModelPolicy(const std::string& model_dir, const nlohmann::json& tools_openai, ModelPolicyOptions opt = {});
  ~ModelPolicy() override;
  std::string name() const override { return name_; }
  // One history: generation with the prefix KV cache (only the tokens new since the last call are prefilled).
  std::string respond(const rt::History& h) override;
  // A policy on the same weights and tokenizer with its own generator and cache (one per closed-loop worker).
  std::unique_ptr<rt::Policy> fork() const override;
  std::string respond(const PromptInput& in);
  // One left-padded batched generation over several histories (evaluate_policy's batched mode).
  std::vector<std::string> respond_batch(const std::vector<const rt::History*>& histories) override;
  std::vector<std::string> respond_batch(const std::vector<PromptInput>& inputs);
  int64_t prompt_tokens() const { return prompt_tokens_; }  // of the last call

 private:
  std::string name_;
  ModelPolicyOptions opt_;
  std::shared_ptr<const model::Tokenizer> tok_;
  model::CausalLM model_{nullptr};
  ChatTemplate tmpl_;
  std::unique_ptr<model::Generator> gen_;
  int64_t prompt_tokens_ = 0;
  nlohmann::json tools_;

  ModelPolicy(const ModelPolicy& other);  // fork()
};

// The prompt input of a runtime history: the task, the rendered guideline, every earlier (response, observation).
PromptInput prompt_input(const rt::History& h);

}  // namespace russ

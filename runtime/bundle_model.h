// The model-facing side of a deployment bundle (russ_deploy, links libtorch): the bundle's merged model as
// the agent's policy (eval's ModelPolicy with the bundle's chat template, constrained decoding on by
// default) and as the ChatEngine behind `russ serve` (prompt → tokens → constrained generation → text).
#pragma once

#include <memory>
#include <string>

#include "eval/model_policy.h"
#include "model/generate.h"
#include "model/tokenizer.h"
#include "model/transformer.h"
#include "reward/catalog.h"
#include "runtime/bundle.h"
#include "runtime/openai_server.h"

namespace russ::rt {

// The grounded-decoding settings the run's evaluation used (eval_settings "context_enums", "sorted_keys",
// "one_step_values"), where
// recorded; a bundle from before they were recorded keeps ModelPolicyOptions' defaults.
void apply_decoding_settings(const Bundle& b, ModelPolicyOptions& mo);

// The bundle's merged model as the agent's policy, decoding as the run's evaluation did.
std::unique_ptr<ModelPolicy> bundle_policy(const Bundle& b, const ToolCatalog& catalog, bool constrained = true,
                                           int max_new_tokens = 320);

class ModelEngine : public ChatEngine {
 public:
  ModelEngine(const Bundle& b, const ToolCatalog& catalog, std::string model_id = "");
  std::string model_id() const override { return id_; }
  std::string system_prompt() const override { return tmpl_.system_prompt(); }
  int context_tokens() const override;
  CompletionOutput complete(const CompletionRequest& r) override;

 private:
  std::string id_;
  ChatTemplate tmpl_;
  model::Tokenizer tok_;
  model::CausalLM model_{nullptr};
  std::unique_ptr<model::Generator> gen_;
};

}  // namespace russ::rt

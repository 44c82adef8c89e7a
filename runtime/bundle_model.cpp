// Bundle model as policy and chat engine (see bundle_model.h).
#include "runtime/bundle_model.h"

#include "common/error.h"
#include "common/text.h"
#include "model/checkpoint.h"

namespace russ::rt {

void apply_decoding_settings(const Bundle& b, ModelPolicyOptions& mo) {
  const nlohmann::json keys = b.eval_setting_json("context_enums"), sorted = b.eval_setting_json("sorted_keys");
  if (keys.is_array()) {
    mo.context_enum_keys.clear();
    for (const auto& k : keys)
      if (k.is_string()) mo.context_enum_keys.push_back(k.get<std::string>());
  }
  if (sorted.is_boolean()) mo.sorted_keys = sorted.get<bool>();
  const nlohmann::json one_step = b.eval_setting_json("one_step_values");
  if (one_step.is_boolean()) mo.one_step_values = one_step.get<bool>();
}

std::unique_ptr<ModelPolicy> bundle_policy(const Bundle& b, const ToolCatalog& catalog, bool constrained, int max_new_tokens) {
  ModelPolicyOptions mo;
  mo.constrained = constrained;
  mo.max_new_tokens = max_new_tokens;
  mo.chat_template = b.chat_template;
  mo.max_think_chars = b.eval_setting("max_think_chars", mo.max_think_chars);  // as the run's evaluation decoded
  apply_decoding_settings(b, mo);
  return std::make_unique<ModelPolicy>(b.model_dir(), catalog.openai_tools(), mo);
}

ModelEngine::ModelEngine(const Bundle& b, const ToolCatalog& catalog, std::string model_id)
    : id_(model_id.empty() ? "russ-" + b.manifest.at("model").value("stage", std::string("model")) : std::move(model_id)),
      tmpl_(b.chat_template, catalog.openai_tools()) {
  tok_ = model::load_tokenizer_for(b.model_dir());
  model_ = model::load_pretrained(b.model_dir());
  model_->eval();
  gen_ = std::make_unique<model::Generator>(model_, &tok_, catalog.openai_tools());
}

int ModelEngine::context_tokens() const { return int(model_->config().max_position_embeddings); }

CompletionOutput ModelEngine::complete(const CompletionRequest& r) {
  const std::vector<int> ids = tok_.encode(tmpl_.render_chat(r.messages));
  if (int(ids.size()) + r.max_tokens > context_tokens())
    fail("the prompt is " + std::to_string(ids.size()) + " tokens; with max_tokens " + std::to_string(r.max_tokens) +
         " it exceeds the model's context of " + std::to_string(context_tokens()) + " tokens");
  model::GenerationOptions go;
  go.max_new_tokens = r.max_tokens;
  go.constrained = r.constrained;
  go.temperature = r.temperature;
  go.seed = r.seed;
  torch::NoGradGuard no_grad;
  model::Generation g = gen_->generate({ids}, go).at(0);
  CompletionOutput out;
  out.text = std::move(g.text);
  if (text::ends_with(out.text, ChatTemplate::kImEnd)) out.text.resize(out.text.size() - std::string(ChatTemplate::kImEnd).size());
  out.prompt_tokens = int(ids.size());
  out.completion_tokens = int(g.tokens.size());
  out.finish_reason = g.finish_reason;
  return out;
}

}  // namespace russ::rt

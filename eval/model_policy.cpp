// ModelPolicy (see model_policy.h).
#include "eval/model_policy.h"

#include <filesystem>

#include "common/error.h"
#include "common/files.h"
#include "common/text.h"
#include "model/checkpoint.h"

namespace russ {

PromptInput prompt_input(const rt::History& h) {
  PromptInput in;
  in.query = h.task;
  if (h.guideline) in.guideline = h.guideline->render();
  for (const auto& s : h.steps) in.history.push_back({s.response, s.observation});
  return in;
}

ModelPolicy::ModelPolicy(const std::string& model_dir, const nlohmann::json& tools_openai, ModelPolicyOptions opt)
    : name_("model:" + std::filesystem::path(model_dir).lexically_normal().string()),
      opt_(std::move(opt)),
      tmpl_(opt_.chat_template, tools_openai) {
  if (!file_exists(model_dir + "/tokenizer.model"))
    fail(Location{model_dir}, "no tokenizer.model in the model directory", "evaluate a directory written by russ train");
  tok_ = model::Tokenizer::load(model_dir + "/tokenizer.model");
  model_ = model::load_pretrained(model_dir);
  if (!opt_.adapter_dir.empty()) model::load_peft_adapter(model_, opt_.adapter_dir);
  model_->eval();
  gen_ = std::make_unique<model::Generator>(model_, &tok_, tools_openai);
}

ModelPolicy::~ModelPolicy() = default;

std::string ModelPolicy::respond(const rt::History& h) { return respond(prompt_input(h)); }

std::string ModelPolicy::respond(const PromptInput& in) { return respond_batch(std::vector<PromptInput>{in}).at(0); }

std::vector<std::string> ModelPolicy::respond_batch(const std::vector<const rt::History*>& histories) {
  std::vector<PromptInput> ins;
  for (const rt::History* h : histories) ins.push_back(prompt_input(*h));
  return respond_batch(ins);
}

std::vector<std::string> ModelPolicy::respond_batch(const std::vector<PromptInput>& inputs) {
  std::vector<std::vector<int>> prompts;
  for (const auto& in : inputs) prompts.push_back(tok_.encode(tmpl_.render_prompt(in)));
  if (!prompts.empty()) prompt_tokens_ = static_cast<int64_t>(prompts.back().size());
  model::GenerationOptions go;
  go.max_new_tokens = opt_.max_new_tokens;
  go.constrained = opt_.constrained;
  torch::NoGradGuard no_grad;
  std::vector<std::string> out;
  for (auto& g : gen_->generate(prompts, go)) {
    std::string text = std::move(g.text);
    if (text::ends_with(text, ChatTemplate::kImEnd)) text.resize(text.size() - std::string(ChatTemplate::kImEnd).size());
    out.push_back(std::move(text));
  }
  return out;
}

}  // namespace russ

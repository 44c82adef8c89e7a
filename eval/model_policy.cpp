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
      tmpl_(opt_.chat_template, tools_openai),
      tools_(tools_openai) {
  if (!file_exists(model_dir + "/tokenizer.model"))
    fail(Location{model_dir}, "no tokenizer.model in the model directory", "evaluate a directory written by russ train");
  tok_ = std::make_shared<const model::Tokenizer>(model::Tokenizer::load(model_dir + "/tokenizer.model"));
  model_ = model::load_pretrained(model_dir);
  if (!opt_.adapter_dir.empty()) model::load_peft_adapter(model_, opt_.adapter_dir);
  model_->eval();
  gen_ = std::make_unique<model::Generator>(model_, tok_.get(), tools_openai);
}

ModelPolicy::ModelPolicy(const ModelPolicy& o)
    : BatchPolicy(), ForkablePolicy(), name_(o.name_), opt_(o.opt_), tok_(o.tok_), model_(o.model_),
      tmpl_(o.opt_.chat_template, o.tools_), tools_(o.tools_) {
  gen_ = std::make_unique<model::Generator>(model_, tok_.get(), tools_);
}

ModelPolicy::~ModelPolicy() = default;

std::unique_ptr<rt::Policy> ModelPolicy::fork() const { return std::unique_ptr<rt::Policy>(new ModelPolicy(*this)); }

std::string ModelPolicy::respond(const rt::History& h) {
  const std::vector<int> ids = tok_->encode(tmpl_.render_prompt(prompt_input(h)));
  prompt_tokens_ = static_cast<int64_t>(ids.size());
  model::GenerationOptions go;
  go.max_new_tokens = opt_.max_new_tokens;
  go.constrained = opt_.constrained;
  torch::NoGradGuard no_grad;
  std::string text = gen_->generate_cached(ids, go).text;
  if (text::ends_with(text, ChatTemplate::kImEnd)) text.resize(text.size() - std::string(ChatTemplate::kImEnd).size());
  return text;
}

std::string ModelPolicy::respond(const PromptInput& in) { return respond_batch(std::vector<PromptInput>{in}).at(0); }

std::vector<std::string> ModelPolicy::respond_batch(const std::vector<const rt::History*>& histories) {
  std::vector<PromptInput> ins;
  for (const rt::History* h : histories) ins.push_back(prompt_input(*h));
  return respond_batch(ins);
}

std::vector<std::string> ModelPolicy::respond_batch(const std::vector<PromptInput>& inputs) {
  std::vector<std::vector<int>> prompts;
  for (const auto& in : inputs) prompts.push_back(tok_->encode(tmpl_.render_prompt(in)));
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

// ModelPolicy (see model_policy.h).
#include "eval/model_policy.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <mutex>

#include "common/error.h"
#include "common/files.h"
#include "common/text.h"
#include "model/checkpoint.h"

namespace russ {

struct ModelPolicy::Totals {
  std::mutex m;
  model::GenerationStats tokens;
  double seconds = 0;
};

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
      tools_(tools_openai),
      totals_(std::make_shared<Totals>()) {
  tok_ = std::make_shared<const model::Tokenizer>(model::load_tokenizer_for(model_dir));  // dir or .gguf
  model_ = model::load_pretrained(model_dir);
  if (!opt_.adapter_dir.empty()) model::load_peft_adapter(model_, opt_.adapter_dir);
  model_->eval();
  gen_ = std::make_unique<model::Generator>(model_, tok_.get(), tools_openai);
}

ModelPolicy::ModelPolicy(const ModelPolicy& o)
    : BatchPolicy(), ForkablePolicy(), name_(o.name_), opt_(o.opt_), tok_(o.tok_), model_(o.model_),
      tmpl_(o.opt_.chat_template, o.tools_), tools_(o.tools_), totals_(o.totals_) {
  gen_ = std::make_unique<model::Generator>(model_, tok_.get(), tools_);
}

ModelPolicy::~ModelPolicy() = default;

std::unique_ptr<rt::Policy> ModelPolicy::fork() const { return std::unique_ptr<rt::Policy>(new ModelPolicy(*this)); }

void ModelPolicy::set_tools(const nlohmann::json& tools_openai) {
  tools_ = tools_openai;
  tmpl_ = ChatTemplate(opt_.chat_template, tools_);
  gen_ = std::make_unique<model::Generator>(model_, tok_.get(), tools_);
  context_grammars_.clear();
}

const model::ToolCallGrammar* ModelPolicy::context_grammar(const std::string& guideline) {
  auto it = context_grammars_.find(guideline);
  if (it == context_grammars_.end()) {
    model::ToolGrammarOptions g;
    g.max_think_chars = opt_.max_think_chars;
    g.sorted_keys = opt_.sorted_keys;
    const nlohmann::json tools = model::restrict_enums_to_context(tools_, guideline, opt_.context_enum_keys, opt_.one_step_values);
    it = context_grammars_.emplace(guideline, std::make_unique<model::ToolCallGrammar>(tools, g)).first;
  }
  return it->second.get();
}

std::vector<model::Generation> ModelPolicy::generate(const std::vector<std::vector<int>>& prompts,
                                                     const std::vector<const PromptInput*>& inputs) {
  if (!prompts.empty()) prompt_tokens_ = static_cast<int64_t>(prompts.back().size());
  model::GenerationOptions go;
  go.max_new_tokens = opt_.max_new_tokens;
  go.constrained = opt_.constrained;
  go.grammar.max_think_chars = opt_.max_think_chars;
  go.grammar.sorted_keys = opt_.sorted_keys;
  const bool restrict = opt_.constrained && !opt_.context_enum_keys.empty() &&
                        std::any_of(inputs.begin(), inputs.end(), [](const PromptInput* in) { return !in->guideline.empty(); });
  if (restrict)  // rows without a guideline get the whole catalog (restricting to an empty context keeps every enum)
    for (const PromptInput* in : inputs) go.row_grammars.push_back(context_grammar(in->guideline));
  torch::NoGradGuard no_grad;
  const model::GenerationStats before = gen_->stats();
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<model::Generation> out = gen_->generate_rows(prompts, go);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const model::GenerationStats& after = gen_->stats();
  std::lock_guard<std::mutex> lk(totals_->m);
  totals_->tokens.calls += after.calls - before.calls;
  totals_->tokens.prompt_tokens += after.prompt_tokens - before.prompt_tokens;
  totals_->tokens.prefilled_tokens += after.prefilled_tokens - before.prefilled_tokens;
  totals_->tokens.generated_tokens += after.generated_tokens - before.generated_tokens;
  totals_->seconds += secs;
  for (auto& g : out)
    if (text::ends_with(g.text, ChatTemplate::kImEnd)) g.text.resize(g.text.size() - std::string(ChatTemplate::kImEnd).size());
  return out;
}

nlohmann::json ModelPolicy::generation_stats() const {
  std::lock_guard<std::mutex> lk(totals_->m);
  const model::GenerationStats& t = totals_->tokens;
  return {{"calls", t.calls}, {"prompt_tokens", t.prompt_tokens}, {"prefilled_tokens", t.prefilled_tokens},
          {"generated_tokens", t.generated_tokens}, {"generation_s", totals_->seconds},
          {"generated_tokens_per_s", totals_->seconds > 0 ? double(t.generated_tokens) / totals_->seconds : 0.0}};
}

std::string ModelPolicy::respond(const rt::History& h) {
  const PromptInput in = prompt_input(h);
  return std::move(generate({tok_->encode(tmpl_.render_prompt(in))}, {&in}).at(0).text);
}

std::string ModelPolicy::respond(const PromptInput& in) { return respond_batch(std::vector<PromptInput>{in}).at(0); }

std::vector<std::string> ModelPolicy::respond_batch(const std::vector<const rt::History*>& histories) {
  std::vector<PromptInput> ins;
  for (const rt::History* h : histories) ins.push_back(prompt_input(*h));
  return respond_batch(ins);
}

std::vector<std::string> ModelPolicy::respond_batch(const std::vector<PromptInput>& inputs) {
  std::vector<std::vector<int>> prompts;
  std::vector<const PromptInput*> ptrs;
  for (const auto& in : inputs) prompts.push_back(tok_->encode(tmpl_.render_prompt(in))), ptrs.push_back(&in);
  std::vector<std::string> out;
  for (auto& g : generate(prompts, ptrs)) out.push_back(std::move(g.text));
  return out;
}

}  // namespace russ

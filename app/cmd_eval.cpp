// russ eval | russ report — thin front ends over eval/evaluate.h (metrics, outputs) and eval/model_policy.h.
#include <cstdio>
#include <cstdlib>
#include <iostream>

#include "app/commands.h"
#include "common/error.h"
#include "common/files.h"
#include "common/text.h"
#include "eval/copy_probe.h"
#include "eval/endpoint_policy.h"
#include "eval/evaluate.h"
#include "eval/model_policy.h"
#include "model/runtime.h"
#include "eval/plots.h"
#include "guidelines/handbook.h"
#include "runtime/bundle.h"
#include "runtime/bundle_model.h"
#include "agent/expert.h"
#include "trainer/base.h"

namespace russ::app {

namespace {
// --context-enums: "default", "names", "none" or a comma-separated list of argument names.
std::vector<std::string> parse_context_enums(const std::string& v) {
  if (v == "default") return ModelPolicyOptions::default_context_enum_keys();
  if (v == "names") return ModelPolicyOptions::name_context_enum_keys();
  if (v == "none" || v.empty()) return {};
  std::vector<std::string> keys;
  for (const std::string& k : text::split(v, ','))
    if (!text::trim(k).empty()) keys.push_back(text::trim(k));
  return keys;
}
}  // namespace

void register_eval(CLI::App& app) {
  auto* e = app.add_subcommand("eval", "Step-wise accuracy, closed-loop success and validity of a model (or the expert) on a split");
  static std::string model_dir, adapter, out, metrics, bundle_dir;
  static bool expert = false, unconstrained = false, any_key_order = false, values_across_steps = false;
  static int max_new_tokens = ModelPolicyOptions{}.max_new_tokens;
  static ChatTemplateConfig eval_template;
  static std::string endpoint, api_key_env = "OPENAI_API_KEY";
  static OpenAIClientConfig endpoint_client;
  static int max_think_chars = ModelPolicyOptions{}.max_think_chars;
  static std::string context_enums = "default";
  static EvalOptions opt;
  e->add_option("--model", model_dir, "HF model directory, .gguf file or run model (e.g. runs/sft/model); with --endpoint: the served model's name");
  e->add_option("--api-key-env", api_key_env, "--endpoint: environment variable holding the API key (unset or empty: no key)");
  e->add_option("--concurrency", endpoint_client.concurrency, "--endpoint: requests in flight at once")->check(CLI::Range(1, 256));
  e->add_option("--timeout-s", endpoint_client.timeout_s, "--endpoint: per-request timeout in seconds (retried 3 times with backoff)")->check(CLI::Range(1.0, 3600.0));
  e->add_option("--bundle", bundle_dir, "Evaluate a bundle (russ export) as `russ run` runs it: its model, chat template, handbook and the run's eval limits")
      ->excludes("--model");
  static CLI::Option* format_opt = e->add_option("--chat-format", eval_template.chat_format, "--model: whose chat template frames the prompt (must match the training data): russ (default) | smollm2 | qwen3")
      ->check(CLI::IsMember({"russ", "smollm2", "qwen3"}));
  static CLI::Option* form_opt = e->add_option("--template-form", eval_template.form, "--model: prompt form, compact (default) | full")->check(CLI::IsMember({"compact", "full"}));
  static CLI::Option* history_opt = e->add_option("--max-history-turns", eval_template.max_history_turns, "--model: history turns shown (0 = all)")->check(CLI::Range(0, 1000));
  e->add_flag("--expert", expert, "Evaluate the expert policy instead (the grader's self-test)");
  e->add_option("--adapter", adapter, "PEFT adapter directory on top of --model");
  e->add_option("--endpoint", endpoint, "Evaluate the model an OpenAI-compatible server serves (vLLM, llama.cpp server, russ serve): its base URL, e.g. http://127.0.0.1:8000/v1")
      ->excludes("--bundle")->excludes("--expert")->excludes("--adapter");
  e->add_option("--split", opt.split, "heldout | train | all")->check(CLI::IsMember({"heldout", "train", "all"}));
  e->add_option("--guideline", opt.guidelines, "Only these guideline ids (repeatable)");
  e->add_option("--step-seeds", opt.step_seeds, "Expert episodes per guideline for step-wise accuracy");
  e->add_option("--max-steps-per-guideline", opt.max_steps_per_guideline, "Cap on scored steps per guideline (0 = all)");
  e->add_option("--success-seeds", opt.success_seeds, "Closed-loop episodes per guideline (paper: >= 10)");
  e->add_option("--first-seed", opt.first_seed, "First simulator seed");
  e->add_option("--batch-size", opt.batch_size, "Histories per batched generation and live closed-loop episodes (1 = one at a time)")
      ->check(CLI::Range(1, 256));
  e->add_option("--closed-loop", opt.closed_loop, "lockstep (one batched call per round over a row KV cache; default) | parallel (workers on forks)")
      ->check(CLI::IsMember({"parallel", "lockstep"}));
  e->add_option("--workers", opt.workers, "parallel: episodes at once on forks; lockstep: groups on forks sharing --batch-size")->check(CLI::Range(1, 64));
  static CLI::Option* steps_opt = e->add_option("--max-episode-steps", opt.max_episode_steps, "Step limit of a closed-loop episode (0 = the guideline's worst case: the longest walk its annotations allow)")->check(CLI::Range(0, 1000));
  static CLI::Option* tokens_opt = e->add_option("--max-new-tokens", max_new_tokens, "Generation limit per step")->check(CLI::Range(16, 100000));
  static CLI::Option* think_opt = e->add_option("--max-think-chars", max_think_chars, "Constrained decoding: think characters after which only </think> may follow (the call then fits the token budget)")->check(CLI::Range(0, 100000));
  static CLI::Option* ctx_opt = e->add_option("--context-enums", context_enums, "Constrained decoding: arguments that take only values the guideline states — default (" +
                text::join(ModelPolicyOptions::default_context_enum_keys(), ",") + "), names (the string ones), none, or a comma-separated list");
  e->add_flag("--values-across-steps", values_across_steps, "Constrained decoding: a call's grounded values may come from different guideline steps (default: all from one step's line)");
  e->add_flag("--any-key-order", any_key_order, "Constrained decoding: let the arguments' keys come in any order (default: sorted, as the training targets)");
  e->add_flag("--unconstrained", unconstrained, "Free decoding instead of tool-call constrained decoding");
  e->add_option("--metrics", metrics, "Training metrics JSONL to plot (default: <model>/../metrics.jsonl)");
  e->add_option("--out", out, "Output directory (eval.json, eval.md, steps.csv, episodes.jsonl, PNGs)")->required();
  e->callback([] {
    ModelPolicyOptions mo;
    ModelPolicyOptions from_bundle;  // the bundle run's grounded-decoding settings
    std::string hb_dir = handbook_dir();
    if (!bundle_dir.empty()) {  // exactly what `russ run --bundle` drives (runtime/bundle.h)
      const rt::Bundle b = rt::open_bundle(bundle_dir);
      rt::apply_decoding_settings(b, from_bundle);
      model_dir = b.model_dir();
      hb_dir = b.handbook_dir();
      mo.chat_template = b.chat_template;
      if (format_opt->count() || form_opt->count() || history_opt->count())
        fail("--chat-format, --template-form and --max-history-turns are for --model; a bundle carries its own template");
      if (steps_opt->count() == 0) opt.max_episode_steps = b.eval_setting("max_episode_steps", opt.max_episode_steps);
      if (tokens_opt->count() == 0) max_new_tokens = b.eval_setting("max_new_tokens", max_new_tokens);
      if (think_opt->count() == 0) max_think_chars = b.eval_setting("max_think_chars", max_think_chars);
    } else {
      mo.chat_template = eval_template;
    }
    const Handbook hb = Handbook::load(hb_dir);
    const std::vector<std::string> unknown = model::unknown_argument_keys(hb.catalog.openai_tools(), parse_context_enums(context_enums));
    if (!unknown.empty())
      fail("--context-enums: '" + unknown.front() + "' is no argument of any tool in " + hb_dir + "/tools.json",
           "use default, names, none or argument names such as organ,start,end");
    std::unique_ptr<rt::Policy> policy;
    ModelPolicy* model = nullptr;
    EndpointPolicy* served = nullptr;
    if (expert) {
      policy = std::make_unique<rt::ExpertPolicy>();
    } else if (!endpoint.empty()) {
      if (model_dir.empty()) throw CLI::RequiredError("--model NAME (the served model) with --endpoint");
      EndpointPolicyOptions eo;
      eo.client = endpoint_client;
      eo.client.base_url = endpoint;
      eo.client.model = model_dir;
      eo.client.max_tokens = max_new_tokens;
      const char* key = std::getenv(api_key_env.c_str());
      eo.client.api_key = key ? key : "";
      eo.chat_template = mo.chat_template;
      auto p = std::make_unique<EndpointPolicy>(hb.catalog.openai_tools(), eo);
      served = p.get();
      policy = std::move(p);
    } else {
      if (model_dir.empty()) throw CLI::RequiredError("--model, --bundle or --expert");
      mo.constrained = !unconstrained;
      mo.max_new_tokens = max_new_tokens;
      mo.max_think_chars = max_think_chars;
      mo.context_enum_keys = bundle_dir.empty() || ctx_opt->count() ? parse_context_enums(context_enums) : from_bundle.context_enum_keys;
      mo.sorted_keys = !any_key_order && (bundle_dir.empty() || from_bundle.sorted_keys);
      mo.one_step_values = !values_across_steps && (bundle_dir.empty() || from_bundle.one_step_values);
      mo.adapter_dir = adapter;
      auto m = std::make_unique<ModelPolicy>(model_dir, hb.catalog.openai_tools(), mo);
      model = m.get();
      policy = std::move(m);
      if (metrics.empty()) metrics = model_dir + "/../metrics.jsonl";
    }
    const model::ScopedBlasThreads blas(1);  // see model/runtime.h
    const EvalRun run = evaluate_policy(hb, *policy, opt);
    nlohmann::json extra = {{"policy", policy->name()}, {"constrained", !unconstrained},
                                  {"step_seeds", opt.step_seeds}, {"success_seeds", opt.success_seeds},
                                  {"first_seed", opt.first_seed}, {"max_episode_steps", opt.max_episode_steps},
                                  {"max_new_tokens", max_new_tokens}, {"max_think_chars", max_think_chars}, {"batch_size", opt.batch_size}, {"closed_loop", opt.closed_loop}, {"workers", opt.workers}};
    if (model) extra["context_enum_keys"] = mo.context_enum_keys, extra["sorted_keys"] = mo.sorted_keys, extra["one_step_values"] = mo.one_step_values;
    if (model) extra["generation"] = model->generation_stats();
    if (served) extra["endpoint"] = {{"url", endpoint}, {"model", model_dir}, {"requests", served->stats()}};
    write_eval_outputs(run, out, metrics, extra);
    std::cout << run.summary.markdown();
    if (model)
      std::cerr << "generation: " << extra["generation"].dump() << "; wall s: step-wise " << run.stepwise_s
                << ", closed loop " << run.closed_loop_s << "\n";
  });

  auto* pr = app.add_subcommand("probe", "Copy probe: exact tool calls of a model on freshly drawn synthetic tool-use tasks (names and numbers it must copy)");
  static std::string probe_model, probe_out, probe_base_config;
  static CopyProbeOptions probe;
  static int probe_tokens = ModelPolicyOptions{}.max_new_tokens;
  static int probe_think = ModelPolicyOptions{}.max_think_chars;
  pr->add_option("--model", probe_model, "HF model directory with tokenizer.model")->required();
  pr->add_option("--episodes", probe.episodes, "Fresh synthetic tasks (one reference episode each)")->check(CLI::Range(1, 100000));
  pr->add_option("--seed", probe.seed, "Task stream seed (the base corpus uses configs/base.json's seed)");
  pr->add_option("--base-config", probe_base_config, "Take the task distribution from this base config's \"tasks\" (default: SyntheticTaskConfig defaults)");
  pr->add_option("--max-new-tokens", probe_tokens, "Generation limit per step")->check(CLI::Range(16, 100000));
  pr->add_option("--max-think-chars", probe_think, "Think characters after which only </think> may follow")->check(CLI::Range(0, 100000));
  pr->add_option("--out", probe_out, "Output directory (probe.json, probe.md, responses.jsonl)")->required();
  pr->callback([] {
    if (!probe_base_config.empty()) probe.tasks = load_config<trainer::BaseConfig>(probe_base_config).tasks;
    ModelPolicyOptions mo;
    mo.max_new_tokens = probe_tokens;
    mo.max_think_chars = probe_think;
    std::unique_ptr<ModelPolicy> policy;  // made for the first task (the generator's grammar needs a tool set)
    const model::ScopedBlasThreads blas(1);
    const CopyProbeResult r = run_copy_probe(probe, [&](const SyntheticTask& task, const std::vector<PromptInput>& prompts) {
      if (!policy) policy = std::make_unique<ModelPolicy>(probe_model, task.tools_openai, mo);
      else policy->set_tools(task.tools_openai);
      return policy->respond_batch(prompts);
    });
    write_copy_probe(r, probe, probe_out, {{"policy", policy->name()}, {"max_new_tokens", probe_tokens}, {"max_think_chars", probe_think}, {"generation", policy->generation_stats()}});
    std::cout << r.markdown();
  });

  auto* r = app.add_subcommand("report", "Training curves (PNG) of a run directory and the markdown of its eval.json files");
  static std::string run_dir;
  r->add_option("RUN_DIR", run_dir, "Run directory (metrics.jsonl, eval*/eval.json)")->required();
  r->callback([] {
    if (file_exists(run_dir + "/metrics.jsonl"))
      for (const auto& p : plot_metrics_jsonl(run_dir + "/metrics.jsonl", run_dir, {"loss", "val_loss", "lr", "grad_norm", "tokens_per_s"}, "train_"))
        std::printf("wrote %s\n", p.c_str());
    for (const auto& f : list_files_recursive(run_dir, {"eval.md"})) std::cout << "\n## " << f << "\n\n" << read_file(f);
  });
}

}  // namespace russ::app

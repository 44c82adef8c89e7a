// The one-command pipeline (see pipeline.h): stage bookkeeping, path wiring between the stage configs, report.
#include "pipeline/pipeline.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iomanip>
#include <sstream>

#include "common/error.h"
#include "common/files.h"
#include "datasets/builder.h"
#include "eval/evaluate.h"
#include "eval/model_policy.h"
#include "model/runtime.h"
#include "eval/plots.h"
#include "guidelines/handbook.h"
#include "runtime/bundle.h"
#include "agent/expert.h"
#include "trainer/base.h"
#include "trainer/ppo.h"
#include "trainer/sft.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace russ {

void read_config(ConfigReader& r, EvalStageConfig& c) {
  r.accept("_comment");
  EvalOptions& e = c.run;
  r.one_of("split", e.split, {"heldout", "train", "all"});
  r.optional("step_seeds", e.step_seeds);
  r.optional("max_steps_per_guideline", e.max_steps_per_guideline);
  r.optional("success_seeds", e.success_seeds);
  int64_t first = static_cast<int64_t>(e.first_seed);
  r.optional("first_seed", first);
  e.first_seed = static_cast<uint64_t>(first);
  r.optional("max_episode_steps", e.max_episode_steps);
  r.optional("max_new_tokens", c.max_new_tokens);
  r.optional("max_think_chars", c.max_think_chars);
  r.optional("context_enums", c.context_enums);
  r.optional("sorted_keys", c.sorted_keys);
  r.optional("one_step_values", c.one_step_values);
  r.optional("batch_size", e.batch_size);
  r.one_of("closed_loop", e.closed_loop, {"parallel", "lockstep"});
  r.optional("workers", e.workers);
  r.optional("expert", c.expert);
  if (e.workers < 1 || e.workers > 64) r.error("workers", "workers must be in [1, 64]");
  if (first < 0) r.error("first_seed", "first_seed must be >= 0");
  if (e.step_seeds < 0) r.error("step_seeds", "step_seeds must be >= 0");
  if (e.success_seeds < 0) r.error("success_seeds", "success_seeds must be >= 0");
  if (e.max_episode_steps < 0) r.error("max_episode_steps", "max_episode_steps must be >= 0 (0 = each guideline's worst case)");
  if (c.max_new_tokens < 16) r.error("max_new_tokens", "max_new_tokens must be >= 16");
  if (c.max_think_chars < 0) r.error("max_think_chars", "max_think_chars must be >= 0");
  if (e.batch_size < 1 || e.batch_size > 256) r.error("batch_size", "batch_size must be in [1, 256]");
}

void read_config(ConfigReader& r, PipelineConfig& c) {
  r.accept("_comment");
  r.optional("out", c.out);
  r.required("dataset", c.dataset);
  r.optional("base_model", c.base_model);
  r.optional("base_config", c.base_config);
  r.optional("base_continue_config", c.base_continue_config);
  r.required("sft", c.sft);
  r.optional("ppo", c.ppo);
  r.section("eval", c.eval);
  if (c.base_model.empty() == c.base_config.empty())
    r.error(c.base_model.empty() ? "base_config" : "base_model", "give exactly one of base_model and base_config",
            "base_model: a base directory russ built (models/base); base_config: train one (configs/base.json)");
  auto must_exist = [&](const std::string& key, const std::string& path) {
    if (!path.empty() && !fs::exists(path)) r.error(key, "'" + path + "' does not exist", "paths are relative to the working directory");
  };
  must_exist("dataset", c.dataset);
  must_exist("base_model", c.base_model);
  must_exist("base_config", c.base_config);
  must_exist("base_continue_config", c.base_continue_config);
  if (!c.base_continue_config.empty() && c.base_config.empty())
    r.error("base_continue_config", "base_continue_config continues a base trained from base_config",
            "give base_config too, or drop base_continue_config and name the finished base as base_model");
  must_exist("sft", c.sft);
  must_exist("ppo", c.ppo);
  if (!c.base_model.empty() && !fs::exists(c.base_model + "/tokenizer.model") && !fs::exists(c.base_model + "/tokenizer.json") &&
      !(fs::is_regular_file(c.base_model) && c.base_model.size() > 5 && c.base_model.compare(c.base_model.size() - 5, 5, ".gguf") == 0))
    r.error("base_model", "'" + c.base_model + "' is neither a model directory with its tokenizer nor a .gguf file",
            "point at a model directory russ wrote or at a GGUF (scripts/fetch_model.sh fetches SmolLM2's)");
}

json to_json(const PipelineConfig& c) {
  const EvalOptions& e = c.eval.run;
  json j = {{"out", c.out},
          {"dataset", c.dataset},
          {"base_model", c.base_model},
          {"base_config", c.base_config},
          {"sft", c.sft},
          {"ppo", c.ppo},
          {"eval",
           {{"split", e.split}, {"step_seeds", e.step_seeds}, {"max_steps_per_guideline", e.max_steps_per_guideline},
            {"success_seeds", e.success_seeds}, {"first_seed", e.first_seed}, {"max_episode_steps", e.max_episode_steps},
            {"max_new_tokens", c.eval.max_new_tokens}, {"max_think_chars", c.eval.max_think_chars},
            {"context_enums", c.eval.context_enums}, {"sorted_keys", c.eval.sorted_keys},
            {"one_step_values", c.eval.one_step_values}, {"batch_size", e.batch_size},
            {"closed_loop", e.closed_loop}, {"workers", e.workers}, {"expert", c.eval.expert}}}};
  if (!c.base_continue_config.empty()) j["base_continue_config"] = c.base_continue_config;  // absent before it existed
  return j;
}

namespace {

// RUN/state.json: which stages have finished, with their wall time and a short summary.
class StageState {
 public:
  explicit StageState(std::string path) : path_(std::move(path)) {
    if (file_exists(path_)) {
      state_ = json::parse(read_file(path_), nullptr, false);
      if (state_.is_discarded() || !state_.is_object())
        fail(Location{path_}, "state.json is not a JSON object", "delete it to rerun every stage");
    }
    if (!state_.contains("stages")) state_["stages"] = json::object();
  }
  bool done(const std::string& stage) const { return state_["stages"].contains(stage); }
  void mark(const std::string& stage, json info) {
    state_["stages"][stage] = std::move(info);
    write_file_atomic(path_, state_.dump(2) + "\n");
  }

 private:
  std::string path_;
  json state_ = json::object();
};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void copy_dir(const std::string& from, const std::string& to) {
  const std::string tmp = to + ".tmp";
  fs::remove_all(tmp);
  fs::create_directories(fs::path(tmp).parent_path());
  fs::copy(from, tmp, fs::copy_options::recursive);
  fs::remove_all(to);
  fs::rename(tmp, to);
}

// SHA-256 of every stage config file's content, by pipeline key: a restart is refused when a stage file changed
// even though its path did not.
json stage_file_hashes(const PipelineConfig& c) {
  json h = json::object();
  for (const auto& [key, path] : std::vector<std::pair<std::string, std::string>>{
           {"dataset", c.dataset}, {"base_config", c.base_config}, {"base_continue_config", c.base_continue_config},
           {"sft", c.sft}, {"ppo", c.ppo}})
    if (!path.empty()) h[key] = rt::sha256_file(path);
  return h;
}

// A restart must use the config the run directory was started with: the same resolved pipeline config (stage file
// paths, eval settings; `out` may differ) and the same content of every stage file. A run directory from before
// the content hashes were recorded is checked on the paths only.
void check_same_config(const std::string& path, const json& resolved) {
  json before = json::parse(read_file(path), nullptr, false);
  if (before.is_discarded() || !before.is_object())
    fail(Location{path}, "not a JSON object", "delete the run directory to start again");
  before["out"] = resolved["out"];
  const json before_hashes = before.value("stage_sha256", json());
  before.erase("stage_sha256");
  json now = resolved;
  now.erase("stage_sha256");
  const std::string fix = "use another --out, or delete the run directory to start again";
  if (before != now) fail(Location{path}, "this run directory was started with a different pipeline config", fix);
  if (before_hashes.is_null()) return;
  for (const auto& [key, sha] : resolved["stage_sha256"].items())
    if (before_hashes.value(key, std::string()) != sha.get<std::string>())
      fail(Location{path}, "the " + key + " stage config " + now[key].get<std::string>() +
                               " changed since this run directory was started (its SHA-256 differs)",
           "restore the file, or " + fix);
}

bool has_checkpoint(const std::string& run_dir) { return !trainer::latest_checkpoint(run_dir).empty(); }

json eval_stage(const Handbook& hb, const EvalStageConfig& ec, const std::string& model_dir, const ChatTemplateConfig& tmpl,
                const std::string& metrics, const std::string& out_dir) {
  std::unique_ptr<rt::Policy> policy;
  ModelPolicy* model = nullptr;
  if (model_dir.empty()) {
    policy = std::make_unique<rt::ExpertPolicy>();
  } else {
    ModelPolicyOptions mo;
    mo.max_new_tokens = ec.max_new_tokens;
    mo.max_think_chars = ec.max_think_chars;
    mo.context_enum_keys = ec.context_enums;
    mo.sorted_keys = ec.sorted_keys;
    mo.one_step_values = ec.one_step_values;
    mo.chat_template = tmpl;
    auto m = std::make_unique<ModelPolicy>(model_dir, hb.catalog.openai_tools(), mo);
    model = m.get();
    policy = std::move(m);
  }
  const auto t0 = std::chrono::steady_clock::now();
  const model::ScopedBlasThreads blas(1);  // see model/runtime.h
  const EvalRun run = evaluate_policy(hb, *policy, ec.run);
  const EvalOptions& eo = ec.run;
  json extra = {{"policy", policy->name()}, {"constrained", true}, {"max_new_tokens", ec.max_new_tokens},
                {"max_think_chars", ec.max_think_chars}, {"context_enum_keys", ec.context_enums},
                {"sorted_keys", ec.sorted_keys}, {"one_step_values", ec.one_step_values}, {"step_seeds", eo.step_seeds},
                {"success_seeds", eo.success_seeds}, {"first_seed", eo.first_seed}, {"batch_size", eo.batch_size},
                {"closed_loop", eo.closed_loop}, {"workers", eo.workers}, {"wall_s", seconds_since(t0)}};
  if (model) extra["generation"] = model->generation_stats();
  write_eval_outputs(run, out_dir, metrics, extra);
  std::printf("%s", run.summary.markdown().c_str());
  return {{"step_accuracy", run.summary.step_accuracy.value()}, {"success_rate", run.summary.success.value()},
          {"validity", run.summary.validity.value()}};
}

std::string fmt3(double v) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(3) << v;
  return o.str();
}

}  // namespace

std::string run_pipeline(const PipelineConfig& cfg_in, const PipelineOptions& opt) {
  PipelineConfig cfg = cfg_in;
  if (!opt.out.empty()) cfg.out = opt.out;
  const std::string run = fs::absolute(cfg.out).lexically_normal().string();
  // Checked before the run directory is written: a typo would otherwise ground nothing, silently.
  const Handbook hb = Handbook::load(opt.handbook_dir);
  for (const std::string& k : model::unknown_argument_keys(hb.catalog.openai_tools(), cfg.eval.context_enums))
    fail(Location{opt.config_file, 0, 0, "/eval/context_enums"},
         "'" + k + "' is no argument of any tool in " + opt.handbook_dir + "/tools.json", "name tool arguments such as organ, start, end");
  make_dirs(run);
  json resolved = to_json(cfg);
  resolved["stage_sha256"] = stage_file_hashes(cfg);
  if (file_exists(run + "/config.json")) check_same_config(run + "/config.json", resolved);
  write_file_atomic(run + "/config.json", resolved.dump(2) + "\n");
  StageState state(run + "/state.json");

  auto stage = [&](const std::string& name, const std::function<json()>& body) {
    if (state.done(name)) {
      std::printf("pipeline: %s done already, skipped\n", name.c_str());
      return;
    }
    std::printf("\npipeline: === %s ===\n", name.c_str());
    std::fflush(stdout);
    const auto t0 = std::chrono::steady_clock::now();
    json info = body();
    info["wall_s"] = seconds_since(t0);
    state.mark(name, info);
    std::printf("pipeline: %s finished in %.1f s\n", name.c_str(), info["wall_s"].get<double>());
  };

  // 1. Dataset: expert traces over the training guidelines.
  const std::string data = run + "/dataset";
  stage("dataset", [&] {
    const DatasetConfig dc = load_config<DatasetConfig>(cfg.dataset);
    const DatasetReport rep = build_dataset(hb, dc, data);
    return json{{"episodes", rep.episodes}, {"train_records", rep.train_records}, {"val_records", rep.val_records}};
  });

  // 2. Base: the committed base copied in, or tokenizer + from-scratch training on the synthetic corpus,
  //    optionally followed by a second stage continuing it (its tokenizer kept).
  auto train_base = [&](const trainer::BaseConfig& bc, const std::string& out_dir, const std::string& from) {
    trainer::TrainOptions to;
    to.out_dir = out_dir;
    to.resume = has_checkpoint(to.out_dir) && file_exists(to.out_dir + "/sft.json");
    to.force = !to.resume;  // a stage killed before its first checkpoint starts over
    const trainer::SftConfig sc = to.resume ? trainer::load_sft_config(to.out_dir + "/sft.json")
                                            : trainer::prepare_base(bc, opt.handbook_dir, to.out_dir);
    const trainer::TrainResult r = trainer::train_sft(sc, to);
    return json{{"from", from}, {"steps", r.steps}, {"last_loss", r.last_loss}, {"val_loss", r.val_loss}};
  };
  stage("base", [&] {
    if (!cfg.base_model.empty()) {
      copy_dir(cfg.base_model, run + "/base/model");
      return json{{"from", fs::absolute(cfg.base_model).lexically_normal().string()}};
    }
    trainer::BaseConfig bc = load_config<trainer::BaseConfig>(cfg.base_config);
    bc.trace_data = data + "/train.jsonl";
    return train_base(bc, run + "/base", "trained");
  });
  std::string base_model = run + "/base/model";
  if (!cfg.base_continue_config.empty()) {
    const std::string first = base_model;
    base_model = run + "/base_continue/model";
    stage("base_continue", [&] {
      trainer::BaseConfig bc = load_config<trainer::BaseConfig>(cfg.base_continue_config);
      bc.init_model = first;
      bc.model_config.clear();
      return train_base(bc, run + "/base_continue", first);
    });
  }

  // 3. SFT with LoRA on the traces.
  trainer::SftConfig sft = trainer::load_sft_config(cfg.sft);
  sft.base_model = base_model;
  sft.init_config.clear();
  sft.tokenizer.clear();
  sft.train_data = data + "/train.jsonl";
  sft.val_data = data + "/val.jsonl";
  const std::string sft_dir = run + "/sft";
  stage("sft", [&] {
    trainer::TrainOptions to;
    to.out_dir = sft_dir;
    to.resume = has_checkpoint(sft_dir);
    to.force = !to.resume;
    const trainer::TrainResult r = trainer::train_sft(sft, to);
    return json{{"steps", r.steps}, {"last_loss", r.last_loss}, {"val_loss", r.val_loss}, {"tokens_per_s", r.tokens_per_s}};
  });

  // 4. PPO with a fresh LoRA on the SFT model merged into the base.
  const std::string ppo_dir = run + "/ppo";
  if (!cfg.ppo.empty()) {
    stage("ppo", [&] {
      trainer::PpoConfig pc = trainer::load_ppo_config(cfg.ppo);
      pc.policy_model = sft_dir + "/model";
      pc.train_data = data + "/train.jsonl";
      // Rollouts decode with the grammar the evaluation decodes with, so PPO trains what is evaluated.
      pc.context_enums = cfg.eval.context_enums;
      pc.sorted_keys = cfg.eval.sorted_keys;
      pc.one_step_values = cfg.eval.one_step_values;
      if (!pc.val_data.empty()) pc.val_data = data + "/val.jsonl";
      trainer::PpoOptions po;
      po.out_dir = ppo_dir;
      po.handbook_dir = opt.handbook_dir;
      po.resume = has_checkpoint(ppo_dir);
      po.force = !po.resume;
      const trainer::PpoResult r = trainer::train_ppo(pc, po);
      json scores = r.scores;
      return json{{"steps", r.steps}, {"scores", scores}, {"eval_score", r.eval_score},
                  {"rollout_tokens_per_s", r.rollout_tokens_per_s}, {"step_s", r.step_s}};
    });
  }

  // 5. Evaluation on the held-out split: base, SFT, SFT+PPO, and the expert as the ceiling.
  stage("eval_base", [&] { return eval_stage(hb, cfg.eval, base_model, sft.chat_template, "", run + "/eval/base"); });
  stage("eval_sft", [&] {
    return eval_stage(hb, cfg.eval, sft_dir + "/model", sft.chat_template, sft_dir + "/metrics.jsonl", run + "/eval/sft");
  });
  if (!cfg.ppo.empty())
    stage("eval_ppo", [&] {
      return eval_stage(hb, cfg.eval, ppo_dir + "/model", sft.chat_template, ppo_dir + "/metrics.jsonl", run + "/eval/ppo");
    });
  if (cfg.eval.expert)
    stage("eval_expert", [&] { return eval_stage(hb, cfg.eval, "", sft.chat_template, "", run + "/eval/expert"); });

  // 6. Report (always rewritten).
  const std::string report = write_pipeline_report(run);
  std::printf("\npipeline: report %s\n", report.c_str());
  return run;
}

std::string write_pipeline_report(const std::string& run) {
  std::ostringstream md;
  md << "# russ pipeline report\n\nRun directory: `" << run << "`\n\n";
  md << "## Held-out guidelines (the paper's Table 1 with our rows)\n\n";
  md << "| model | step-wise accuracy | overall success rate | output validity | steps / episodes |\n";
  md << "|---|---|---|---|---|\n";
  md << "| paper: Qwen3 base | 0.651 | 0.538 | — | — |\n";
  md << "| paper: after fine-tuning (SFT + PPO) | 0.897 | 0.923 | — | — |\n";
  // How each stage trained, from its resolved config in the run (the SFT default is a full fine-tune).
  auto tuning = [&](const std::string& stage) -> std::string {
    const std::string f = run + "/" + stage + "/config.json";
    if (!file_exists(f)) return "";
    const json c = json::parse(read_file(f), nullptr, false);
    if (c.is_discarded()) return "";
    if (!c.value("use_lora", true)) return " (full fine-tuning)";
    return c.contains("lora") ? " (LoRA r" + std::to_string(c["lora"].value("r", 0)) + ")" : "";
  };
  const std::vector<std::pair<std::string, std::string>> rows = {
      {"base", "russ: base (embedded default)"}, {"sft", "russ: SFT" + tuning("sft")},
      {"ppo", "russ: SFT + PPO" + tuning("ppo")}, {"expert", "russ: expert policy (ceiling)"}};
  for (const auto& [name, label] : rows) {
    const std::string f = run + "/eval/" + name + "/eval.json";
    if (!file_exists(f)) continue;
    const json j = json::parse(read_file(f), nullptr, false);
    if (j.is_discarded()) continue;
    auto cell = [&](const char* key) {
      const json& iv = j["intervals"][key];
      return fmt3(j.value(key, 0.0)) + " [" + fmt3(iv[0].get<double>()) + ", " + fmt3(iv[1].get<double>()) + "]";
    };
    md << "| " << label << " | " << cell("step_accuracy") << " | " << cell("success_rate") << " | " << cell("validity")
       << " | " << j.value("n_steps", 0) << " / " << j.value("n_episodes", 0) << " |\n";
  }
  md << "\nIntervals: Wilson 95 %. Step-wise accuracy is teacher-forced on expert histories; success is closed loop "
        "(the model drives the simulator, success = the target organ visualised, ground truth).\n";

  // Stage wall times.
  if (file_exists(run + "/state.json")) {
    const json st = json::parse(read_file(run + "/state.json"), nullptr, false);
    if (!st.is_discarded() && st.contains("stages")) {
      md << "\n## Stages\n\n| stage | wall time (s) | summary |\n|---|---|---|\n";
      double total = 0;
      for (const auto& [name, info] : st["stages"].items()) {
        json rest = info;
        rest.erase("wall_s");
        if (rest.contains("scores") && rest["scores"].size() > 8) rest["scores"] = "(" + std::to_string(rest["scores"].size()) + " values, see ppo/metrics.jsonl)";
        const double w = info.value("wall_s", 0.0);
        total += w;
        md << "| " << name << " | " << fmt3(w) << " | `" << rest.dump() << "` |\n";
      }
      md << "| total | " << fmt3(total) << " | |\n";
    }
  }

  // Training curves.
  md << "\n## Training curves\n\n";
  for (const auto& [dir, keys] : std::vector<std::pair<std::string, std::vector<std::string>>>{
           {"sft", {"loss", "val_loss"}}, {"ppo", {"objective/scores", "objective/kl"}}}) {
    const std::string m = run + "/" + dir + "/metrics.jsonl";
    if (!file_exists(m)) continue;
    for (const auto& p : plot_metrics_jsonl(m, run, keys, dir + "_"))
      md << "![" << fs::path(p).stem().string() << "](" << fs::relative(p, run).string() << ")\n";
  }
  for (const auto& [name, label] : rows)
    if (file_exists(run + "/eval/" + name + "/confusion.png"))
      md << "\n" << label << " — tool confusion matrix: ![confusion](eval/" << name << "/confusion.png)\n";
  const std::string path = run + "/report.md";
  write_file_atomic(path, md.str());
  return path;
}

}  // namespace russ

// russ train sft|base|ppo — thin front ends over trainer/sft.h, trainer/base.h and trainer/ppo.h: read the config,
// run (or resume) the loop, print a summary.
#include <cstdio>

#include "app/commands.h"
#include "common/config.h"
#include "trainer/base.h"
#include "trainer/ppo.h"
#include "trainer/run_files.h"
#include "trainer/sft.h"

namespace russ::app {

namespace {

void print_result(const std::string& out, const trainer::TrainResult& r) {
  std::printf("train %s: %d steps%s, %zu train / %zu val episodes (%zu cut at max_seq_len), last loss %.4f, val loss %.4f, "
              "%.1f s, %.0f tokens/s\n",
              out.c_str(), r.steps, r.stopped_early ? " (stopped early)" : "", r.train_episodes, r.val_episodes,
              r.truncated_episodes, r.last_loss, r.val_loss, r.wall_s, r.tokens_per_s);
  if (!r.model_dir.empty()) std::printf("model: %s\n", r.model_dir.c_str());
}

}  // namespace

void register_train(CLI::App& app) {
  auto* t = app.add_subcommand("train", "Train the policy (SFT with LoRA, or full training of a from-scratch model)");
  t->require_subcommand(1);
  auto* sft = t->add_subcommand("sft", "Supervised fine-tuning on packed trace episodes (configs/sft.json)");
  static std::string config = "configs/sft.json", out;
  static trainer::TrainOptions opt;
  static bool dump = false;
  sft->add_option("--config", config, "SFT config JSON")->check(CLI::ExistingFile);
  sft->add_option("--out", out, "Run directory (metrics.jsonl, checkpoints/, adapter/, model/)");
  sft->add_flag("--resume", opt.resume, "Continue from the newest checkpoint in --out");
  sft->add_flag("--force", opt.force, "Start over in an --out that holds a run (its checkpoints deleted), or --resume under a changed config");
  sft->add_option("--stop-after", opt.stop_after_step, "Stop after this optimiser step (as a killed run would)");
  sft->add_flag("--dump-config", dump, "Print the resolved config and exit");
  sft->callback([] {
    const trainer::SftConfig cfg = trainer::load_sft_config(config);
    if (dump) {
      std::printf("%s\n", trainer::to_json(cfg).dump(2).c_str());
      return;
    }
    if (out.empty()) throw CLI::RequiredError("--out");
    opt.out_dir = out;
    print_result(out, trainer::train_sft(cfg, opt));
  });

  auto* base = t->add_subcommand("base", "Prepare the embedded base: synthetic tool-use corpus, tokenizer, from-scratch training");
  static std::string base_config = "configs/base.json", base_out;
  static trainer::TrainOptions base_opt;
  base->add_option("--config", base_config, "Base config JSON")->check(CLI::ExistingFile);
  base->add_option("--out", base_out, "Run directory (corpus, tokenizer.model, metrics.jsonl, model/)")->required();
  base->add_flag("--resume", base_opt.resume, "Continue training from the newest checkpoint in --out (corpus kept)");
  base->add_flag("--force", base_opt.force, "Start over in an --out that holds a run (its corpus rebuilt, checkpoints deleted)");
  base->add_option("--stop-after", base_opt.stop_after_step, "Stop after this optimiser step");
  base->callback([] {
    const trainer::BaseConfig cfg = load_config<trainer::BaseConfig>(base_config);
    base_opt.out_dir = base_out;
    if (!base_opt.resume) {  // before prepare_base rewrites the corpus
      trainer::guard_run_dir(base_out, nlohmann::json::object(), false, base_opt.force, {});
      base_opt.force = true;
    }
    const trainer::SftConfig sft = base_opt.resume ? trainer::load_sft_config(base_out + "/sft.json")
                                                   : trainer::prepare_base(cfg, handbook_dir(), base_out);
    std::printf("base corpus: %d + %d synthetic episodes, tokenizer %s\n", cfg.train_episodes, cfg.val_episodes,
                sft.tokenizer.c_str());
    print_result(base_out, trainer::train_sft(sft, base_opt));
  });

  auto* ppo = t->add_subcommand("ppo", "PPO with a fresh LoRA r8 + value head on the SFT model over tool-call rollouts (configs/ppo.json)");
  static std::string ppo_config = "configs/ppo.json", ppo_out;
  static trainer::PpoOptions ppo_opt;
  static bool ppo_dump = false;
  ppo->add_option("--config", ppo_config, "PPO config JSON")->check(CLI::ExistingFile);
  ppo->add_option("--out", ppo_out, "Run directory (metrics.jsonl, checkpoints/, adapter/, model/, value_head.safetensors)");
  ppo->add_flag("--resume", ppo_opt.resume, "Continue from the newest checkpoint in --out");
  ppo->add_flag("--force", ppo_opt.force, "Start over in an --out that holds a run (its checkpoints deleted), or --resume under a changed config");
  ppo->add_option("--stop-after", ppo_opt.stop_after_step, "Stop after this PPO step (as a killed run would)");
  ppo->add_flag("--dump-config", ppo_dump, "Print the resolved config and exit");
  ppo->callback([] {
    const trainer::PpoConfig cfg = trainer::load_ppo_config(ppo_config);
    if (ppo_dump) {
      std::printf("%s\n", trainer::to_json(cfg).dump(2).c_str());
      return;
    }
    if (ppo_out.empty()) throw CLI::RequiredError("--out");
    ppo_opt.out_dir = ppo_out;
    ppo_opt.handbook_dir = handbook_dir();
    const trainer::PpoResult r = trainer::train_ppo(cfg, ppo_opt);
    const double first = r.scores.empty() ? 0 : r.scores.front(), last = r.scores.empty() ? 0 : r.scores.back();
    std::printf("train ppo %s: %d steps%s, %zu contexts (%zu over max_prompt_tokens), mean score first %.3f last %.3f, "
                "eval score %.3f, %.1f s (%.1f s/step), rollout %.1f tokens/s\n",
                ppo_out.c_str(), r.steps, r.stopped_early ? " (stopped early)" : "", r.contexts, r.skipped_contexts, first, last,
                r.eval_score, r.wall_s, r.step_s, r.rollout_tokens_per_s);
    if (!r.model_dir.empty()) std::printf("model: %s\n", r.model_dir.c_str());
  });
}

}  // namespace russ::app

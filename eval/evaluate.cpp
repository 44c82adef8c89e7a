// Teacher-forced step accuracy and closed-loop success of a policy (see evaluate.h).
#include "eval/evaluate.h"

#include <chrono>

#include "common/error.h"
#include "common/files.h"
#include "common/progress.h"
#include "eval/plots.h"
#include "runtime/scan.h"

namespace russ {

namespace {

// The history after the first k steps of an episode, as the policy would have seen it.
rt::History prefix_history(const rt::History& full, size_t k) {
  rt::History h;
  h.task = full.task;
  h.guideline = full.guideline;
  h.steps.assign(full.steps.begin(), full.steps.begin() + static_cast<long>(k));
  for (const auto& s : h.steps)
    if (s.result.is_object() && s.result.contains("observes"))
      for (const auto& [key, v] : s.result.at("observes").items()) h.vars[key] = v;
  return h;
}

}  // namespace

EvalRun evaluate_policy(const Handbook& hb, rt::Policy& policy, const EvalOptions& opt) {
  std::vector<const Guideline*> gs;
  if (opt.guidelines.empty()) gs = hb.split(opt.split);
  else
    for (const auto& id : opt.guidelines) gs.push_back(&hb.get(id));
  if (gs.empty()) fail("no guidelines in split '" + opt.split + "'");
  rt::EpisodeOptions eo;
  eo.max_steps = opt.max_episode_steps;
  EvalRun run;

  // Step-wise accuracy on expert histories.
  if (opt.step_seeds > 0) {
    ProgressBar bar("step-wise", static_cast<long>(gs.size()) * opt.step_seeds);
    long done = 0;
    for (const Guideline* g : gs) {
      int scored = 0;
      for (int s = 0; s < opt.step_seeds; ++s) {
        const uint64_t seed = opt.first_seed + static_cast<uint64_t>(s);
        const rt::ScanOutcome ref = rt::run_sim_scan(hb, *g, seed, nullptr, "", eo);
        const rt::History& full = ref.episode.history;
        for (size_t k = 0; k < full.steps.size(); ++k) {
          if (opt.max_steps_per_guideline > 0 && scored >= opt.max_steps_per_guideline) break;
          if (!full.steps[k].call) continue;  // the expert always calls; kept for safety
          const rt::History h = prefix_history(full, k);
          const auto t0 = std::chrono::steady_clock::now();
          const std::string response = policy.respond(h);
          const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          StepResult r = score_step(hb.catalog, *full.steps[k].call, response);
          r.guideline = g->id;
          r.episode = g->id + "/s" + std::to_string(seed);
          r.step = k;
          r.latency_s = secs;
          run.steps.push_back(std::move(r));
          ++scored;
        }
        bar.update(++done);
      }
    }
    bar.finish();
  }

  // Closed-loop success.
  if (opt.success_seeds > 0) {
    ProgressBar bar("closed-loop", static_cast<long>(gs.size()) * opt.success_seeds);
    long done = 0;
    for (const Guideline* g : gs) {
      for (int s = 0; s < opt.success_seeds; ++s) {
        const uint64_t seed = opt.first_seed + 1000 + static_cast<uint64_t>(s);
        EpisodeResult e;
        e.guideline = g->id;
        e.seed = seed;
        try {
          const rt::ScanOutcome out = rt::run_sim_scan(hb, *g, seed, &policy, "", eo);
          e.success = out.success.success;
          e.steps = out.episode.history.steps.size();
          e.failure = out.success.failure;
        } catch (const Error& err) {
          // run_sim_scan's branch bookkeeping replays the expert over the policy's history and throws on
          // histories the expert could never produce (e.g. 40 steps without a call); the episode failed.
          e.success = false;
          e.failure = std::string("scan error: ") + err.what();
        }
        run.episodes.push_back(e);
        bar.update(++done);
      }
    }
    bar.finish();
  }
  run.summary = summarize(opt.split, run.steps, run.episodes);
  return run;
}

void write_eval_outputs(const EvalRun& run, const std::string& out_dir, const std::string& metrics_jsonl,
                        const nlohmann::json& extra) {
  make_dirs(out_dir);
  nlohmann::json j = run.summary.to_json();
  for (const auto& [k, v] : extra.items()) j[k] = v;
  write_file_atomic(out_dir + "/eval.json", j.dump(2) + "\n");
  write_file_atomic(out_dir + "/eval.md", run.summary.markdown());
  write_file_atomic(out_dir + "/steps.csv", run.summary.steps_csv(run.steps));
  std::string eps;
  for (const auto& e : run.episodes)
    eps += nlohmann::json{{"guideline", e.guideline}, {"seed", e.seed}, {"success", e.success}, {"steps", e.steps},
                          {"failure", e.failure}}.dump() + "\n";
  write_file_atomic(out_dir + "/episodes.jsonl", eps);
  if (!run.summary.confusion.empty())
    write_confusion_png(out_dir + "/confusion.png", "tool confusion (" + run.summary.split + ")", run.summary.confusion);
  if (!metrics_jsonl.empty() && file_exists(metrics_jsonl))
    plot_metrics_jsonl(metrics_jsonl, out_dir, {"loss", "val_loss", "lr", "grad_norm"}, "train_");
}

}  // namespace russ

// bench_ppo: PPO throughput of the real loop (trainer::train_ppo) — N steps of a PPO config (default
// configs/ppo.json: LoRA r8 + value head on a model of the default size, step mode over the trace contexts), no
// evaluation, no checkpoints, then one JSON line: per-step phase times (rollout = batched sampling, score = old /
// reference log-probabilities and values, update = the PPO epochs), rollout tokens/s, peak RSS and the 1-minute load
// average at the start. The policy model defaults to the config's; any HF directory of the default size works.
//   bench_ppo [--config C] [--model DIR] [--data JSONL] [--steps N] [--batch B] [--threads T] [--out DIR] [--handbook DIR]
//             [--probe-contexts N] [--probe-samples K] [--save]
// --save keeps the run's adapter/, model/ and value_head.safetensors in --out (a measured run that is also usable).
// --steps 0 with --probe-contexts N only runs the training-reward probe of the model (PpoConfig::probe_contexts) and
// leaves its probe-step-000000.json in --out; copied into a run directory of the same starting model and probe
// settings, train_ppo reuses it as its step-0 probe.
#include <sys/resource.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "common/files.h"
#include "common/text.h"
#include "model/runtime.h"
#include "trainer/ppo.h"

using namespace russ;

int main(int argc, char** argv) {
  std::string config = "configs/ppo.json", model_dir, data, out, hb = RUSS_DEFAULT_HANDBOOK;
  int steps = 2, threads = 1, batch = 0, probe_contexts = -1, probe_samples = 0;
  bool save = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool v = i + 1 < argc;
    if (a == "--config" && v) config = argv[++i];
    else if (a == "--model" && v) model_dir = argv[++i];
    else if (a == "--data" && v) data = argv[++i];
    else if (a == "--steps" && v) steps = std::atoi(argv[++i]);
    else if (a == "--batch" && v) batch = std::atoi(argv[++i]);
    else if (a == "--threads" && v) threads = std::atoi(argv[++i]);
    else if (a == "--out" && v) out = argv[++i];
    else if (a == "--handbook" && v) hb = argv[++i];
    else if (a == "--probe-contexts" && v) probe_contexts = std::atoi(argv[++i]);
    else if (a == "--probe-samples" && v) probe_samples = std::atoi(argv[++i]);
    else if (a == "--save") save = true;
    else {
      std::fprintf(stderr, "usage: bench_ppo [--config C] [--model DIR] [--data JSONL] [--steps N] [--batch B] [--threads T] [--out DIR] [--probe-contexts N] [--probe-samples K] [--save]\n");
      return 2;
    }
  }
  double load1 = 0;
  if (std::ifstream la("/proc/loadavg"); la) la >> load1;
  model::RuntimeOptions ro;
  ro.threads = threads;
  const std::string runtime = model::configure_runtime(ro);
  try {
    trainer::PpoConfig cfg = trainer::load_ppo_config(config);
    if (!model_dir.empty()) cfg.policy_model = std::filesystem::absolute(model_dir).string();
    if (!data.empty()) cfg.train_data = std::filesystem::absolute(data).string();
    if (batch > 0) cfg.batch_size = cfg.generation_batch = batch;
    cfg.max_steps = std::max(0, steps);
    if (probe_contexts >= 0) cfg.probe_contexts = probe_contexts;
    if (probe_samples > 0) cfg.probe_samples = probe_samples;
    cfg.val_data.clear();
    cfg.checkpoint_every = 0;
    if (out.empty()) out = (std::filesystem::temp_directory_path() / ("bench_ppo_" + std::to_string(::getpid()))).string();
    trainer::PpoOptions po;
    po.out_dir = out;
    po.handbook_dir = hb;
    po.save_final = save;
    po.progress = false;
    const trainer::PpoResult r = trainer::train_ppo(cfg, po);
    nlohmann::json steps_j = nlohmann::json::array();
    double rollout = 0, score = 0, update = 0, step = 0, tokens = 0, prompt_len = 0;
    for (const auto& line : text::split(read_file(out + "/metrics.jsonl"), '\n')) {
      if (text::trim(line).empty()) continue;
      const auto j = nlohmann::json::parse(line);
      if (!j.contains("time/step")) continue;
      rollout += j["time/rollout"].get<double>();
      score += j["time/score"].get<double>();
      update += j["time/update"].get<double>();
      step += j["time/step"].get<double>();
      tokens += j["response_length/mean"].get<double>() * cfg.batch_size;
      steps_j.push_back({{"step", j["step"]}, {"rollout_s", j["time/rollout"]}, {"score_s", j["time/score"]},
                         {"update_s", j["time/update"]}, {"step_s", j["time/step"]}, {"response_len", j["response_length/mean"]},
                         {"rollout_tokens_per_s", j["rollout/tokens_per_s"]}});
    }
    (void)prompt_len;
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    const double n = std::max(1.0, static_cast<double>(r.steps));
    const nlohmann::json res = {{"bench", "ppo"},
                                {"model", cfg.policy_model},
                                {"batch_size", cfg.batch_size},
                                {"num_ppo_epochs", cfg.num_ppo_epochs},
                                {"max_new_tokens", cfg.max_new_tokens},
                                {"steps", r.steps},
                                {"contexts", r.contexts},
                                {"rollout_tokens_per_s", tokens / std::max(1e-9, rollout)},
                                {"rollout_s_per_step", rollout / n},
                                {"score_s_per_step", score / n},
                                {"update_s_per_step", update / n},
                                {"step_s", step / n},
                                {"per_step", steps_j},
                                {"probe_before", r.probe_before},
                                {"probe_after", r.probe_after},
                                {"peak_rss_mib", u.ru_maxrss / 1024.0},
                                {"runtime", runtime},
                                {"load1_at_start", load1}};
    std::printf("%s\n", res.dump().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_ppo: %s\n", e.what());
    return 1;
  }
  return 0;
}

// bench_sft: SFT throughput of the real loop (trainer::train_sft) — N optimiser steps of an SFT config (default
// configs/sft.json: LoRA r16 on the base model, packed episodes of the trace dataset, 8 episodes per step), no
// validation and no checkpoints, then one JSON line from rank 0: sequence tokens/s over all ranks, tokens per
// CPU second of the loop, peak RSS of every rank (getrusage) and the 1-minute load average at the start.
//   bench_sft [--config C] [--base-model DIR] [--steps N] [--threads T] [--out DIR]
// One process: `OPENBLAS_NUM_THREADS=1 build/bench/bench_sft --threads 1`. Data parallel: the same under
// torchrun (`torchrun --no_python --nproc_per_node 2 --redirects 1 --tee 1 build/bench/bench_sft ...`) or with
// RANK/WORLD_SIZE/MASTER_ADDR/MASTER_PORT set by hand (trainer/distributed.h). bench/trainer/sft_matrix.sh runs
// the matrix of docs/performance.md ("SFT").
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "model/runtime.h"
#include "trainer/distributed.h"
#include "trainer/sft.h"

using namespace russ;

namespace {

double peak_rss_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string config = "configs/sft.json", base_model, out;
  int steps = 2, threads = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--config" && has_value) config = argv[++i];
    else if (a == "--base-model" && has_value) base_model = argv[++i];
    else if (a == "--steps" && has_value) steps = std::atoi(argv[++i]);
    else if (a == "--threads" && has_value) threads = std::atoi(argv[++i]);
    else if (a == "--out" && has_value) out = argv[++i];
    else {
      std::fprintf(stderr, "usage: bench_sft [--config C] [--base-model DIR] [--steps N] [--threads T] [--out DIR]\n");
      return 2;
    }
  }
  try {
    double load = 0;
    getloadavg(&load, 1);
    model::RuntimeOptions ro;
    ro.threads = threads;
    const std::string runtime = model::configure_runtime(ro);
    trainer::SftConfig cfg = trainer::load_sft_config(config);
    if (!base_model.empty()) cfg.base_model = std::filesystem::absolute(base_model).string();
    cfg.val_data = "";
    cfg.eval_every = 0;
    cfg.checkpoint_every = 0;
    cfg.max_steps = std::max(cfg.max_steps, steps + 1);  // stop_after_step ends the run before the final save
    const trainer::DistEnv env = trainer::dist_env_from_environment();
    if (out.empty()) out = (std::filesystem::temp_directory_path() / ("russ_bench_sft_" + std::to_string(getppid()))).string();
    trainer::TrainOptions opt;
    opt.out_dir = out;
    opt.stop_after_step = steps;
    opt.save_final = false;
    const trainer::TrainResult r = trainer::train_sft(cfg, opt);

    // Every rank's peak RSS and CPU time (slot per rank, summed over the ranks).
    trainer::ProcessGroup group(env);
    std::vector<double> slots(2 * env.world_size, 0.0);
    slots[env.rank] = peak_rss_mib();
    slots[env.world_size + env.rank] = r.cpu_s;
    slots = group.all_reduce_sum(slots);
    if (!group.is_main()) return 0;
    nlohmann::json rss = nlohmann::json::array();
    double rss_total = 0, cpu_total = 0;
    for (int k = 0; k < env.world_size; ++k) {
      rss.push_back(std::round(slots[k]));
      rss_total += slots[k];
      cpu_total += slots[env.world_size + k];
    }
    const double tokens = r.tokens_per_s * r.wall_s;
    const char* ob = std::getenv("OPENBLAS_NUM_THREADS");
    const nlohmann::json line = {
        {"bench", "sft"},
        {"processes", env.world_size},
        {"threads", threads},
        {"openblas_threads", ob ? ob : "default"},
        {"runtime", runtime},
        {"steps", r.steps},
        {"episodes_per_step", cfg.grad_accum * cfg.batch_episodes},
        {"tokens", tokens},
        {"wall_s", std::round(r.wall_s * 10) / 10},
        {"tokens_per_s", std::round(r.tokens_per_s)},
        {"tokens_per_cpu_s", std::round(tokens / std::max(1e-9, cpu_total))},
        {"peak_rss_mib", rss},
        {"peak_rss_mib_total", std::round(rss_total)},
        {"load_1min_start", load},
    };
    std::printf("%s\n", line.dump().c_str());
    std::filesystem::remove_all(out);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_sft: %s\n", e.what());
    return 1;
  }
}

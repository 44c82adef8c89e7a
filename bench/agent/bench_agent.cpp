// bench_agent — time per random-walk confidence map on a simulated 128 × 256 frame (4- and 8-neighbour; grid
// Cholesky and, for comparison, the reference SimplicialLDLT),
// and per expert episode (all guidelines, a few seeds, no logs or images). Usage: bench_agent [seeds].
// Prints JSON.
#include <chrono>
#include <cstdio>
#include <cstdlib>

#include "bench/bench_clock.h"
#include "guidelines/handbook.h"
#include "agent/confidence_map.h"
#include "agent/scan.h"
#include "sim/ultrasound.h"

using namespace russ;

namespace {
double ms_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}
}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 2;
  sim::World w(1, sim::Position::Supine, sim::Organ::Liver);
  const sim::Torso& T = w.patient().torso();
  const sim::Rigid B = w.body_pose();
  sim::Rigid p;
  const double y = 0.2, phi = 3.14159;
  const sim::Vec3 n = B.rotate(T.normal(y, phi));
  p.R.col(2) = -n;
  p.R.col(0) = (-n).cross(B.rotate(sim::Vec3::UnitY())).normalized();
  p.R.col(1) = p.R.col(2).cross(p.R.col(0));
  p.t = B.apply(T.surface(y, phi));
  const sim::SimFrame f = sim::render_frame(w, p, 8.0);
  // v: 4 / 8 neighbours with the grid Cholesky, then 4 / 8 with the reference SimplicialLDLT (same system).
  double cm_ms[4] = {0, 0, 0, 0}, cm_cpu_ms[4] = {0, 0, 0, 0};
  for (int v = 0; v < 4; ++v) {
    rt::ConfidenceParams prm;
    prm.neighbours = v % 2 == 0 ? 4 : 8;
    prm.reference_solver = v >= 2;
    rt::confidence_map(f.bmode, 128, 256, prm);  // analysis once per grid size
    const int reps = 10;
    auto t0 = std::chrono::steady_clock::now();
    const double c0 = russ::bench::thread_cpu_ms();
    for (int r = 0; r < reps; ++r) rt::confidence_map(f.bmode, 128, 256, prm);
    cm_ms[v] = ms_since(t0) / reps;
    cm_cpu_ms[v] = (russ::bench::thread_cpu_ms() - c0) / reps;
  }
  const Handbook hb = Handbook::load(RUSS_DEFAULT_HANDBOOK);
  int episodes = 0, steps = 0;
  auto t0 = std::chrono::steady_clock::now();
  const double c0 = russ::bench::thread_cpu_ms();
  for (const Guideline& g : hb.guidelines)
    for (int s = 0; s < seeds; ++s) {
      const rt::ScanOutcome o = rt::run_sim_scan(hb, g, uint64_t(s));
      ++episodes;
      steps += int(o.episode.history.steps.size());
    }
  const double ep_ms = ms_since(t0) / episodes, ep_cpu_ms = (russ::bench::thread_cpu_ms() - c0) / episodes;
  std::printf("{\"bench\": \"runtime\", \"ms_per_confidence_map_128x256_4nb\": %.2f, \"cpu_ms_per_confidence_map_128x256_4nb\": %.2f, "
              "\"ms_per_confidence_map_128x256_8nb\": %.2f, \"cpu_ms_per_confidence_map_128x256_8nb\": %.2f, "
              "\"reference_ldlt_cpu_ms_4nb\": %.2f, \"reference_ldlt_cpu_ms_8nb\": %.2f, "
              "\"episodes\": %d, \"mean_steps\": %.1f, \"ms_per_expert_episode\": %.1f, \"cpu_ms_per_expert_episode\": %.1f, "
              "\"load_average\": \"%s\"}\n",
              cm_ms[0], cm_cpu_ms[0], cm_ms[1], cm_cpu_ms[1], cm_cpu_ms[2], cm_cpu_ms[3], episodes, double(steps) / episodes, ep_ms, ep_cpu_ms,
              russ::bench::load_average().c_str());
  return 0;
}

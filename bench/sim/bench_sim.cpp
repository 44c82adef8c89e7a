// bench_sim — time per simulated B-mode frame (128 × 256 pre-scan, convex 70°, 16 cm) over several
// patients and probe positions, and per RGB-D depth view. Usage: bench_sim [frames]. Prints JSON.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "bench/bench_clock.h"
#include "sim/rgbd.h"
#include "sim/ultrasound.h"
#include "sim/world.h"

using namespace russ::sim;


int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::atoi(argv[1]) : 400;
  std::vector<World> worlds;
  for (uint64_t s = 0; s < 4; ++s) worlds.emplace_back(s, Position::Supine, Organ::Liver);
  double sink = 0;
  auto t0 = std::chrono::steady_clock::now();
  double c0 = russ::bench::thread_cpu_ms();
  for (int i = 0; i < frames; ++i) {
    World& w = worlds[i % 4];
    const Torso& T = w.patient().torso();
    const double y = 0.12 + 0.2 * (i % 17) / 17.0, phi = 3.14159 + 0.8 * ((i % 7) / 7.0 - 0.5);
    const Rigid B = w.body_pose();
    Rigid p;
    const Vec3 n = B.rotate(T.normal(y, phi));
    p.R.col(2) = -n;
    p.R.col(0) = (-n).cross(B.rotate(Vec3::UnitY())).normalized();
    p.R.col(1) = p.R.col(2).cross(p.R.col(0));
    p.t = B.apply(T.surface(y, phi));
    w.advance(0.1);
    sink += render_frame(w, p, 8.0).bmode[1000];
  }
  const double frame_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() / frames;
  const double frame_cpu_ms = (russ::bench::thread_cpu_ms() - c0) / frames;
  Rigid cam;
  cam.R << 0, -1, 0, -1, 0, 0, 0, 0, -1;
  cam.t = Vec3(0.08, 0, 0.75);
  t0 = std::chrono::steady_clock::now();
  const int views = 50;
  for (int i = 0; i < views; ++i) sink += capture_depth(worlds[i % 4], cam, {}, i).points.size();
  const double view_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() / views;
  std::printf("{\"bench\": \"sim\", \"frames\": %d, \"ms_per_us_frame\": %.3f, \"cpu_ms_per_us_frame\": %.3f, "
              "\"ms_per_rgbd_view\": %.3f, \"checksum\": %.3f, \"load_average\": \"%s\"}\n",
              frames, frame_ms, frame_cpu_ms, view_ms, sink, russ::bench::load_average().c_str());
  return 0;
}

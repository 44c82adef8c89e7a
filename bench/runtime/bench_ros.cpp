// bench_ros — round-trip latency of the robot calls through the ROS backend on loopback (docs/performance.md):
// a free-space move (pose + wrench + speed → DestinationReached), one ultrasound frame (trigger → Image), one
// RGB-D cloud (trigger → PointCloud2) and one patient exchange, each N times against a running robot node.
// Usage: bench_ros [N=200]   (ROS_MASTER_URI set, `russ sim robot-node` running; bench/ros_latency.sh does both)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <string>
#include <vector>

#include "runtime/ros_backend.h"

using namespace russ::rt;
using Clock = std::chrono::steady_clock;

namespace {

void report(const char* what, std::vector<double> ms) {
  std::sort(ms.begin(), ms.end());
  auto q = [&](double p) { return ms[std::min(ms.size() - 1, size_t(p * double(ms.size())))]; };
  std::printf("| %-40s | %5zu | %8.3f | %8.3f | %8.3f |\n", what, ms.size(), q(0.5), q(0.95), ms.back());
}

std::vector<double> time_calls(int n, const std::function<void(int)>& call) {
  std::vector<double> ms;
  for (int i = 0; i < n; ++i) {
    const auto t0 = Clock::now();
    call(i);
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  return ms;
}

}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 200;
  try {
    RosOptions o;
    o.connect_timeout_s = 30;
    RosBackend robot(o);
    robot.arm();
    const Pose home = robot.pose();
    std::printf("| call (ROS 1 loopback, russ sim robot-node) | n | p50 ms | p95 ms | max ms |\n|---|---|---|---|---|\n");
    report("move_to (PoseStamped+Wrench+Twist → reached)", time_calls(n, [&](int i) {
      Pose p = home;
      p.p.z() += (i % 2 ? 0.002 : -0.002);
      const MotionResult r = robot.move_to(p, 50);
      if (!r.ok) throw russ::Error("move refused: " + r.message);
    }));
    report("acquire (trigger → 32FC1 Image)", time_calls(n, [&](int) { robot.acquire(); }));
    report("capture (trigger → PointCloud2)", time_calls(std::max(1, n / 10), [&](int) { robot.capture(); }));
    report("patient status (Header → String)", time_calls(n, [&](int) { robot.status(); }));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_ros: %s\n", e.what());
    return 1;
  }
  return 0;
}

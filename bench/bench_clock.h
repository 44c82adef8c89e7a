// Timing helpers shared by the benches: thread CPU time and the machine's load average (the development
// machine is shared, so wall-clock numbers are reported next to both).
#pragma once

#include <ctime>
#include <fstream>
#include <string>

namespace russ::bench {

// CPU time of the calling thread (ms) — under load, wall time mostly measures the other processes.
inline double thread_cpu_ms() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec / 1e6;
}

// The 1/5/15-minute load average ("unknown" where /proc/loadavg cannot be read).
inline std::string load_average() {
  std::ifstream f("/proc/loadavg");
  std::string a, b, c;
  if (!(f >> a >> b >> c)) return "unknown";
  return a + " " + b + " " + c;
}

}  // namespace russ::bench

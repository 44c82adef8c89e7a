// Deterministic randomness for the simulator: a SplitMix64 stream (same numbers on every platform, unlike
// std:: distributions) and stateless integer hashes for spatially fixed speckle and texture.
#pragma once

#include <cmath>
#include <cstdint>

namespace russ::sim {

class Rng {
 public:
  explicit Rng(uint64_t seed) : s_(seed * 0x9E3779B97F4A7C15ULL + 0x632BE59BD9B4E019ULL) {}
  uint64_t next() {
    uint64_t z = (s_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  double uniform() { return (next() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  bool bernoulli(double p) { return uniform() < p; }
  double normal() {
    const double u1 = uniform() + 1e-300, u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  double normal(double mean, double sd) { return mean + sd * normal(); }
  double clamped_normal(double mean, double sd, double lo, double hi) {
    const double v = normal(mean, sd);
    return v < lo ? lo : (v > hi ? hi : v);
  }

 private:
  uint64_t s_;
};

inline uint64_t hash3(int64_t x, int64_t y, int64_t z, uint64_t seed) {
  uint64_t h = seed ^ 0x9E3779B97F4A7C15ULL;
  h ^= static_cast<uint64_t>(x) * 0xBF58476D1CE4E5B9ULL;
  h = (h ^ (h >> 29)) * 0x94D049BB133111EBULL;
  h ^= static_cast<uint64_t>(y) * 0xD6E8FEB86659FD93ULL;
  h = (h ^ (h >> 32)) * 0xBF58476D1CE4E5B9ULL;
  h ^= static_cast<uint64_t>(z) * 0x9E3779B97F4A7C15ULL;
  h = (h ^ (h >> 31)) * 0x94D049BB133111EBULL;
  return h ^ (h >> 33);
}
inline double hash_unit(uint64_t h) { return ((h >> 11) + 0.5) * (1.0 / 9007199254740992.0); }

}  // namespace russ::sim

// Process-wide threads and allocator settings for libtorch on small CPU machines.
#include "model/runtime.h"

#include <malloc.h>

#include <cstdlib>
#include <string>

#include <ATen/Parallel.h>
#include <ATen/autocast_mode.h>

// OpenBLAS's pool control, weak so that another BLAS links too (then both are null).
extern "C" void openblas_set_num_threads(int) __attribute__((weak));
extern "C" int openblas_get_num_threads() __attribute__((weak));

namespace russ::model {

ScopedBlasThreads::ScopedBlasThreads(int n) {
  if (!openblas_set_num_threads || !openblas_get_num_threads) return;
  if (const char* env = std::getenv("OPENBLAS_NUM_THREADS"); env && *env) return;
  previous_ = openblas_get_num_threads();
  if (previous_ != n) openblas_set_num_threads(n);
  else previous_ = 0;
}

ScopedBlasThreads::~ScopedBlasThreads() {
  if (previous_ > 0) openblas_set_num_threads(previous_);
}

std::string configure_runtime(const RuntimeOptions& opt) {
  int threads = opt.threads;
  if (const char* env = std::getenv("RUSS_THREADS"); env && *env) threads = std::max(1, std::atoi(env));
  bool tune = opt.tune_malloc;
  if (const char* env = std::getenv("RUSS_MALLOC_TUNING"); env && *env) tune = std::string(env) != "0";
  if (tune) {
    // Keep freed activation buffers in the heap: mmap only above 32 MiB (glibc's maximum), never trim, and grow
    // the heap in 64 MiB steps. Without this, glibc mmaps/munmaps every large tensor and page-faults it anew.
    mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);
    mallopt(M_TRIM_THRESHOLD, 1 << 30);
    mallopt(M_TOP_PAD, 64 * 1024 * 1024);
  }
  at::set_num_threads(threads);
  return "threads=" + std::to_string(threads) + " malloc=" + (tune ? "tuned" : "default");
}

bool cpu_has_fast_bf16() {
  static const bool fast = [] {
    if (const char* env = std::getenv("RUSS_BF16"); env && *env) return std::string(env) != "0";
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl") &&
           __builtin_cpu_supports("avx512dq");
  }();
  return fast;
}

std::string bf16_autocast_description(bool requested) {
  if (!requested) return "off";
  return cpu_has_fast_bf16() ? "on" : "off (fp32: this CPU has no AVX-512 for oneDNN's bf16 GEMM)";
}

CpuAutocastBf16::CpuAutocastBf16(bool enabled, bool only_if_fast)
    : was_enabled_(at::autocast::is_cpu_enabled()),
      previous_dtype_(static_cast<int>(at::autocast::get_autocast_cpu_dtype())) {
  enabled = enabled && (!only_if_fast || cpu_has_fast_bf16());
  at::autocast::set_cpu_enabled(enabled);
  if (enabled) at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
}

CpuAutocastBf16::~CpuAutocastBf16() {
  at::autocast::set_cpu_enabled(was_enabled_);
  at::autocast::set_autocast_cpu_dtype(static_cast<at::ScalarType>(previous_dtype_));
  at::autocast::clear_cache();
}

}  // namespace russ::model

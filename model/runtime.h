// configure_runtime(): the process-wide CPU settings that won the measurements in docs/performance.md
// ("Model core"): one intra-op thread (OpenBLAS keeps its own pool) and glibc malloc tuned so large activation
// buffers are reused instead of being mmapped and page-faulted on every step. The russ binary calls it at start.
#pragma once

#include <string>

namespace russ::model {

struct RuntimeOptions {
  int threads = 1;           // at::set_num_threads; env RUSS_THREADS overrides
  bool tune_malloc = true;   // mallopt(M_MMAP_THRESHOLD/M_TRIM_THRESHOLD/M_TOP_PAD); env RUSS_MALLOC_TUNING=0 disables
};

// Applies the options (idempotent) and returns a one-line description, e.g. "threads=1 malloc=tuned".
std::string configure_runtime(const RuntimeOptions& opt = {});

// While alive: OpenBLAS's own thread pool at n threads (restored on destruction); does nothing when the
// environment sets OPENBLAS_NUM_THREADS or the BLAS is not OpenBLAS. The evaluation uses 1: a `perf record` of a
// lockstep eval with the default pool of 2 (quick pipeline, load 6) had 15 % of its samples in sched_yield (the
// pool's spin-wait) and 15 % in the kernel (docs/performance.md "Evaluation"); training keeps the pool of 2.
class ScopedBlasThreads {
 public:
  explicit ScopedBlasThreads(int n);
  ~ScopedBlasThreads();
  ScopedBlasThreads(const ScopedBlasThreads&) = delete;
  ScopedBlasThreads& operator=(const ScopedBlasThreads&) = delete;

 private:
  int previous_ = 0;  // 0 = nothing changed
};

// While alive on this thread: CPU autocast to bf16 (linear and matmul run on oneDNN's avx512_bf16 GEMM, norms,
// softmax and the loss stay fp32). The fastest LoRA training setting measured here (docs/performance.md); weights,
// LoRA parameters and gradients stay fp32. Restores the previous autocast state on destruction.
// On a CPU without the AVX-512 subsets oneDNN's bf16 GEMM needs (avx512bw/vl/dq, what libtorch 1.13 checks
// before it routes a bf16 matmul to oneDNN), libtorch falls back to a scalar bf16 loop about 40x slower than
// fp32 (measured on an AVX2-only EPYC: 1 GFLOP/s vs 34, docs/performance.md "bf16 without AVX-512"); there the
// guard leaves autocast off, so `bf16_autocast: true` configs train in fp32 instead of crawling.
class CpuAutocastBf16 {
 public:
  // only_if_fast = false turns autocast on even where it is slow (tests of the bf16 numerics on tiny shapes).
  explicit CpuAutocastBf16(bool enabled = true, bool only_if_fast = true);
  ~CpuAutocastBf16();
  CpuAutocastBf16(const CpuAutocastBf16&) = delete;
  CpuAutocastBf16& operator=(const CpuAutocastBf16&) = delete;

 private:
  bool was_enabled_;
  int previous_dtype_;
};

// Whether this CPU runs bf16 GEMMs on oneDNN (see CpuAutocastBf16); RUSS_BF16=0 / 1 overrides the check.
bool cpu_has_fast_bf16();
// "on" when bf16 autocast is asked for and fast here, "off (fp32: no AVX-512 for oneDNN bf16)" when asked for
// but not fast, "off" when not asked for: the line trainers log and save with their metrics.
std::string bf16_autocast_description(bool requested);

}  // namespace russ::model

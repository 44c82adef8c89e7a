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

}  // namespace russ::model

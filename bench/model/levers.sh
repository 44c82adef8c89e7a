#!/usr/bin/env bash
# The model-core lever matrix of docs/performance.md: threads, allocator, OpenBLAS threads and precision for LoRA
# training, and dtype for decoding. Usage: bench/model/levers.sh BUILD_DIR (prints one JSON line per run, with
# the load average before it: the machine is shared, so compare runs taken close together).
set -euo pipefail
B="${1:-build}/bench/bench_model"
TC=/usr/lib/x86_64-linux-gnu/libtcmalloc.so.4
run() { echo "# load $(cut -d' ' -f1 /proc/loadavg): $*"; env "$@"; }
for rep in 1 2; do
  run OPENBLAS_NUM_THREADS=2 "$B" train --steps 5 --threads 1 --malloc tuned
  run OPENBLAS_NUM_THREADS=2 "$B" train --steps 5 --threads 2 --malloc tuned
  run OPENBLAS_NUM_THREADS=2 "$B" train --steps 5 --threads 1 --malloc default
  run OPENBLAS_NUM_THREADS=2 LD_PRELOAD=$TC "$B" train --steps 5 --threads 1 --malloc default
  run OPENBLAS_NUM_THREADS=1 "$B" train --steps 5 --threads 1 --malloc tuned
  run OPENBLAS_NUM_THREADS=2 "$B" train --steps 5 --threads 1 --malloc tuned --autocast bf16
  run OPENBLAS_NUM_THREADS=1 "$B" train --steps 5 --threads 1 --malloc tuned --autocast bf16
  for d in float32 bfloat16; do
    run OPENBLAS_NUM_THREADS=1 "$B" decode --batch 1 --new 256 --dtype $d
    run OPENBLAS_NUM_THREADS=1 "$B" decode --batch 32 --new 128 --dtype $d
    run OPENBLAS_NUM_THREADS=1 "$B" kvcache --new 256 --dtype $d
  done
  run OPENBLAS_NUM_THREADS=2 "$B" decode --batch 1 --new 256 --dtype float32
  run OPENBLAS_NUM_THREADS=1 "$B" decode --batch 1 --new 256 --dtype float32 --malloc default
done

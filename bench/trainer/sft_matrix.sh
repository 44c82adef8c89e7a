#!/usr/bin/env bash
# The SFT matrix of docs/performance.md ("SFT"): 1 process x 2 threads, 1 process x 1 thread, 2 processes x 1
# thread (data parallel, Gloo, started by torchrun), each N steps of the real loop at the default size, twice.
# Usage: bench/trainer/sft_matrix.sh BUILD_DIR [BASE_MODEL_DIR] [STEPS] — prints `uptime` and one JSON line per run.
set -euo pipefail
B="${1:-build}/bench/bench_sft"
BASE="${2:-runs/base/model}"
STEPS="${3:-2}"
OUT="${TMPDIR:-/tmp}/russ_sft_matrix_$$"
run() { echo "# $(uptime): $*"; "$@" 2>/dev/null | grep '"bench"' | sed 's/^\[[a-z]*[0-9]*\]://'; }
for rep in 1 2; do
  run env OPENBLAS_NUM_THREADS=2 "$B" --base-model "$BASE" --steps "$STEPS" --threads 2 --out "$OUT"
  run env OPENBLAS_NUM_THREADS=1 "$B" --base-model "$BASE" --steps "$STEPS" --threads 1 --out "$OUT"
  run env OPENBLAS_NUM_THREADS=1 torchrun --no_python --nproc_per_node 2 --master_port $((29500 + RANDOM % 1000)) \
    --redirects 1 --tee 1 "$B" --base-model "$BASE" --steps "$STEPS" --threads 1 --out "$OUT"
done
rm -rf "$OUT"

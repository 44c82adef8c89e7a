#!/usr/bin/env bash
# The SFT matrix of docs/performance.md ("SFT"): 1 process x 2 threads, 1 process x 1 thread, 2 processes x 1
# thread (data parallel, Gloo, started by torchrun), each N steps of the real loop at the default size, twice.
# Usage: bench/trainer/sft_matrix.sh BUILD_DIR [BASE_MODEL_DIR] [STEPS] [CONFIG] [REPS] — prints `uptime` and one JSON
# line per run (CONFIG default configs/sft.json: 8 episodes per step).
set -euo pipefail
B="${1:-build}/bench/bench_sft"
BASE="${2:-runs/base/model}"
STEPS="${3:-2}"
CONFIG="${4:-configs/sft.json}"
REPS="${5:-2}"
OUT="${TMPDIR:-/tmp}/russ_sft_matrix_$$"
run() { echo "# $(uptime): $*"; "$@" 2>/dev/null | grep '"bench"' | sed 's/^\[[a-z]*[0-9]*\]://'; }
for rep in $(seq "$REPS"); do
  run env OPENBLAS_NUM_THREADS=1 "$B" --config "$CONFIG" --base-model "$BASE" --steps "$STEPS" --threads 1 --out "$OUT"
  run env OPENBLAS_NUM_THREADS=1 torchrun --no_python --nproc_per_node 2 --master_port $((29500 + RANDOM % 1000)) \
    --redirects 1 --tee 1 "$B" --config "$CONFIG" --base-model "$BASE" --steps "$STEPS" --threads 1 --out "$OUT"
  run env OPENBLAS_NUM_THREADS=2 "$B" --config "$CONFIG" --base-model "$BASE" --steps "$STEPS" --threads 2 --out "$OUT"
done
rm -rf "$OUT"

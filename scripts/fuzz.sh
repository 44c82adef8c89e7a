#!/usr/bin/env bash
# russ fuzzing: builds the libFuzzer harnesses of fuzz/ (clang, ASan + UBSan, torch-free) in build-fuzz/ and runs
# each for SECONDS on a working copy of its seed corpus (fuzz/corpus/<name>/). Crashes land in
# build-fuzz/artifacts/<name>/; every one found becomes a regression test in tests/<module>/ (issue 22).
# Usage: scripts/fuzz.sh [SECONDS=60] [protocol reward document http safetensors gguf tokenizer_json ...]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
seconds="${1:-60}"
shift || true
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(protocol reward document http safetensors gguf tokenizer_json)
build="$here/build-fuzz"

if [ ! -f "$build/build.ninja" ]; then
  cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ \
    -DRUSS_WITH_TORCH=OFF -DRUSS_WITH_ROS=OFF -DRUSS_FUZZ=ON -DRUSS_BUILD_TESTS=OFF -DRUSS_BUILD_BENCH=OFF
fi
ninja -C "$build" "${names[@]/#/fuzz_}"

status=0
for name in "${names[@]}"; do
  work="$build/corpus/$name"
  artifacts="$build/artifacts/$name"
  mkdir -p "$work" "$artifacts"
  echo "== fuzz_$name for ${seconds}s (corpus $work, seeds fuzz/corpus/$name)"
  # -rss_limit_mb: the ~20x-the-input memory rule with room for ASan's baseline; -malloc_limit_mb: one allocation over
  # 512 MB from an input of at most 256 KB is a finding; -timeout: a hang is a finding too
  if ! ASAN_OPTIONS=detect_leaks=0 "$build/fuzz/fuzz_$name" "$work" "$here/fuzz/corpus/$name" \
      -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=512 -max_len=262144 \
      -artifact_prefix="$artifacts/" -print_final_stats=1; then
    echo "== fuzz_$name FOUND A CRASH: see $artifacts" >&2
    status=1
  fi
done
exit $status

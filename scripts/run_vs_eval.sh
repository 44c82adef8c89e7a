#!/usr/bin/env bash
# Does `russ run --bundle B` reproduce `russ eval`? Runs `russ eval --bundle B` (closed loop only) on a split, then
# `russ run --bundle B` on the simulator for every (guideline, seed) episode of it, and compares per episode:
# success, steps, failure and the sequence of tools called. Writes OUT/compare.md; exit 1 on any difference.
# Usage: scripts/run_vs_eval.sh BUNDLE [--russ BIN] [--out DIR] [--seeds N] [--split S] [--first-seed F]
#          [--eval-dir DIR] [--query]
#   --eval-dir DIR  compare with an existing eval (its episodes.jsonl, e.g. RUN/eval/ppo) instead of running one;
#                   pass the limits that eval used to russ run through RUSS_RUN_ARGS if they differ from the bundle's
#   --query         drive russ run by the guideline's first example query (BM25 retrieval over the whole
#                   handbook, as a lab would) instead of --guideline; eval's task is that same query
# Needs jq. Heavy: one closed-loop episode per line, twice; run it under `nice -n 10` on a shared machine.
set -euo pipefail
BUNDLE="${1:?usage: scripts/run_vs_eval.sh BUNDLE [--russ BIN] [--out DIR] [--seeds N] [--split S] [--first-seed F] [--eval-dir DIR] [--query]}"
shift
RUSS=build/russ OUT="${TMPDIR:-/tmp}/russ_run_vs_eval_$$" SEEDS=1 SPLIT=heldout FIRST="" EVAL_DIR="" QUERY=0
while [ $# -gt 0 ]; do
  case "$1" in
    --russ) RUSS="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --seeds) SEEDS="$2"; shift 2 ;;
    --split) SPLIT="$2"; shift 2 ;;
    --first-seed) FIRST="$2"; shift 2 ;;
    --eval-dir) EVAL_DIR="$2"; shift 2 ;;
    --query) QUERY=1; shift ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
command -v jq >/dev/null || { echo "run_vs_eval.sh needs jq (apt-get install jq)" >&2; exit 2; }
[ -f "$BUNDLE/manifest.json" ] || { echo "$BUNDLE: no manifest.json (not a bundle)" >&2; exit 2; }
[ -n "$FIRST" ] || FIRST=$(jq -r '.eval_settings.first_seed // 90000' "$BUNDLE/manifest.json")
mkdir -p "$OUT/run"
echo "# $(date -u +%FT%TZ) $(uptime)"
if [ -z "$EVAL_DIR" ]; then
  EVAL_DIR="$OUT/eval"
  echo "# $RUSS eval --bundle $BUNDLE --split $SPLIT --success-seeds $SEEDS --step-seeds 0 --first-seed $FIRST --out $EVAL_DIR"
  "$RUSS" eval --bundle "$BUNDLE" --split "$SPLIT" --success-seeds "$SEEDS" --step-seeds 0 --first-seed "$FIRST" \
    --out "$EVAL_DIR" > "$OUT/eval.log" 2>&1 || { tail -20 "$OUT/eval.log" >&2; exit 2; }
fi
[ -f "$EVAL_DIR/episodes.jsonl" ] || { echo "$EVAL_DIR: no episodes.jsonl" >&2; exit 2; }

first_query() {  # the first entry under "queries:" of the guideline's YAML in the bundle's handbook
  awk '/^queries:/ {f = 1; next} f && /^  - / {sub(/^  - /, ""); gsub(/^["'\'']|["'\'']$/, ""); print; exit}' \
    "$(find "$BUNDLE/handbook" -name "$1.yaml" | head -1)"
}

{
  echo "| guideline | seed | eval success | run success | eval steps | run steps | same tools | retrieved | agree |"
  echo "|---|---|---|---|---|---|---|---|---|"
} > "$OUT/compare.md"
n=0 same=0 eval_ok=0 run_ok=0
while IFS= read -r line; do
  g=$(jq -r .guideline <<< "$line") seed=$(jq -r .seed <<< "$line")
  dir="$OUT/run/$g-$seed"
  if [ "$QUERY" = 1 ]; then how=(--query "$(first_query "$g")"); else how=(--guideline "$g"); fi
  # shellcheck disable=SC2086
  "$RUSS" run --bundle "$BUNDLE" "${how[@]}" --seed "$seed" --voice off --out "$dir" ${RUSS_RUN_ARGS:-} < /dev/null \
    > "$dir.log" 2>&1 || true
  [ -f "$dir/summary.json" ] || { echo "russ run failed for $g seed $seed (see $dir.log)" >&2; exit 2; }
  s="$dir/summary.json"
  es=$(jq -r .success <<< "$line") rs=$(jq -r .success "$s")
  en=$(jq -r .steps <<< "$line") rn=$(jq -r .steps "$s")
  ef=$(jq -r '.failure // ""' <<< "$line") rf=$(jq -r '.failure // ""' "$s")
  rg=$(jq -r .guideline "$s")
  if jq -e 'has("tools")' <<< "$line" > /dev/null; then
    [ "$(jq -c .tools <<< "$line")" = "$(jq -c .tools "$s")" ] && tools=yes || tools=no
  else tools="n/a (eval without tools)"; fi
  agree=no
  [ "$es" = "$rs" ] && [ "$en" = "$rn" ] && [ "$ef" = "$rf" ] && [ "$rg" = "$g" ] && [ "$tools" != no ] && agree=yes
  n=$((n + 1)); [ "$agree" = yes ] && same=$((same + 1))
  [ "$es" = true ] && eval_ok=$((eval_ok + 1)); [ "$rs" = true ] && run_ok=$((run_ok + 1))
  echo "| $g | $seed | $es | $rs | $en | $rn | $tools | $rg | $agree |" >> "$OUT/compare.md"
done < "$EVAL_DIR/episodes.jsonl"
{
  echo
  echo "$same/$n episodes agree; success: eval $eval_ok/$n, run $run_ok/$n (eval: $EVAL_DIR; runs: $OUT/run)"
} >> "$OUT/compare.md"
cat "$OUT/compare.md"
[ "$same" = "$n" ]

#!/usr/bin/env bash
# Writes the outputs that must not change when code is reorganised (not when
# results are meant to change): every algorithm's solve on himmelblau and
# cec2013:6 for seeds 0-4, a Gibbs and a VI fit of a fixed data set, one
# bench niching run, and an ask/tell sequence. Timing fields are removed.
#
#   benchmarks/golden/golden.sh BIN OUT_DIR     # BIN: an infimix binary
#   diff -r OUT_A OUT_B                          # two binaries, same outputs?
set -euo pipefail
bin=$(realpath "$1")
out=$(mkdir -p "$2" && realpath "$2")
here=$(cd "$(dirname "$0")" && pwd)
strip="$here/strip_timing.py"
algos=${GOLDEN_ALGOS:-"dp-reps dp-reps-thesis reps hireps ladips"}
seeds=${GOLDEN_SEEDS:-"0 1 2 3 4"}

for p in himmelblau cec2013:6; do
  for a in $algos; do
    for s in $seeds; do
      f="$out/solve-${p/:/-}-$a-$s.json"
      "$bin" --quiet solve --problem "$p" --algo "$a" --seed "$s" --json "$f" >/dev/null
    done
  done
done

# A fixed data set: three Gaussian clusters in 2-D, drawn by bench cluster.
"$bin" --quiet bench cluster --n 600 --d 2 --k 3 --sweeps 1 --seed 7 \
  --save-data "$out/data-labelled.csv" >/dev/null
cut -d, -f1-2 "$out/data-labelled.csv" >"$out/data.csv"
awk -F, '{ printf "%.17g\n", 0.5 + (NR % 3) }' "$out/data.csv" >"$out/weights.csv"
for m in gibbs vi; do
  "$bin" --quiet cluster --input "$out/data.csv" --method "$m" --seed 3 \
    --labels "$out/cluster-$m-labels.csv" --model "$out/cluster-$m-model.json" >/dev/null
  "$bin" --quiet cluster --input "$out/data.csv" --weights "$out/weights.csv" --method "$m" \
    --seed 3 --labels "$out/cluster-$m-weighted-labels.csv" \
    --model "$out/cluster-$m-weighted-model.json" >/dev/null
done

# One bench niching run: problems 1-7 and 10, 2 runs each.
"$bin" --quiet bench niching --problems 1-7,10 --runs 2 --seed 0 --out "$out/niching" >/dev/null
# The Markdown table and the report carry wall times; the checkpoint lists runs in finishing order.
rm -f "$out/niching/checkpoint.json" "$out/niching/report.html" "$out/niching/niching.md" "$out"/niching/*.png

# An ask/tell sequence driven by awk (Himmelblau), the state file kept after every step.
state="$out/asktell/run.json"
mkdir -p "$out/asktell"
"$bin" --quiet init --state "$state" --dim 2 --lower -6,-6 --upper 6,6 --seed 2 --budget 4000
i=0
while :; do
  "$bin" --quiet ask --state "$state" --output "$out/asktell/x-$i.csv"
  [ -s "$out/asktell/x-$i.csv" ] || break
  awk -F, '{ a = $1*$1 + $2 - 11; b = $1 + $2*$2 - 7; printf "%.17g\n", -(a*a + b*b) }' \
    "$out/asktell/x-$i.csv" >"$out/asktell/r-$i.csv"
  "$bin" --quiet tell --state "$state" --rewards "$out/asktell/r-$i.csv"
  i=$((i + 1))
done
"$bin" --quiet status --state "$state" --json >"$out/asktell/status.json"
# The state file's format may change (it is a schema of its own); what it holds
# may not: its status is compared, and the file is kept for a cross-version check
# (`infimix status` of one binary on the other's file).
mv "$state" "$out/asktell/final-state.json.raw"

python3 "$strip" "$out"
rm -f "$out"/*/checkpoint.cbor

# The experiments, at small sizes (their JSON and CSV outputs).
if [ -z "${GOLDEN_NO_EXPERIMENTS:-}" ]; then
  e="$out/experiments"
  "$bin" --quiet experiment clustering-2d --repeats 3 --sweeps 30 --out "$e/clustering-2d" >/dev/null
  "$bin" --quiet experiment clustering-4d --repeats 2 --sweeps 30 --out "$e/clustering-4d" >/dev/null
  "$bin" --quiet experiment himmelblau-thesis --seeds 2 --iterations 10 --samples 200 --sweeps 20 \
    --budget 20000 --out "$e/himmelblau-thesis" >/dev/null
  "$bin" --quiet experiment himmelblau --seeds 3 --budget 20000 --out "$e/himmelblau" >/dev/null
  "$bin" --quiet experiment comparison --seeds 2 --budget 10000 --problems 1,4,6 --runs 2 \
    --out "$e/comparison" >/dev/null
  "$bin" --quiet experiment robot-skills --seeds 2 --tasks arm-reach,via-obstacle \
    --out "$e/robot-skills" >/dev/null
  find "$e" \( -name checkpoint.json -o -name '*.html' -o -name '*.png' -o -name '*.md' \) -delete
  find "$e" -name checkpoint.cbor -delete
  python3 "$strip" "$e" "$out"
fi

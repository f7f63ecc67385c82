#!/bin/bash
# Speed-quality table of docs/labelling.md: kitchen forests of the recipe
# (depth features, thresholds from two-pixel subsets) with min support
# SUPPORTS x max depth DEPTHS, trained on frames 0-249; 2D and 3D mean
# accuracy on 250-499 (`semmap eval3d`, default variant), node counts, and
# the label time at strides 1 and 2 on 1 and 2 threads (bench_labeller's
# label rows, medians of REPS repetitions).
#
#   nice -n 10 scripts/experiments/speed_quality.sh      # OUT=/tmp/semmap-experiments
#
# Writes OUT/sq-sS-dD.{model,log,eval.txt,bench.json} and OUT/speed_quality.md.
source "$(dirname "$0")/common.sh"
SUPPORTS="${SUPPORTS:-100 200 400 1000}"
DEPTHS="${DEPTHS:-16 20}"
REPS="${REPS:-3}"
BENCH="${BENCH:-$ROOT/build/bench/bench_labeller}"
K="$DATA/7scenes-redkitchen"
TABLE="$OUT/speed_quality.md"

for s in $SUPPORTS; do
  for d in $DEPTHS; do
    name="sq-s$s-d$d"
    if [ ! -s "$OUT/$name.model" ]; then
      echo "== $name: train (load $(cut -d' ' -f1-3 /proc/loadavg))" | tee "$OUT/$name.log"
      /usr/bin/time -f 'train: wall %e s, cpu %U+%S s' -a -o "$OUT/$name.log" \
        "$SEMMAP" train --data "$K" --labels "$K-labels" --frames 0:249 --families depth \
        --min-support "$s" --max-depth "$d" --threshold-pixels 2 --threads "$THREADS" --quiet \
        --out "$OUT/$name.model" >>"$OUT/$name.log" 2>&1
    fi
    if [ ! -s "$OUT/$name.eval.txt" ]; then
      echo "== $name: eval3d (load $(cut -d' ' -f1-3 /proc/loadavg))" | tee -a "$OUT/$name.log"
      /usr/bin/time -f 'eval3d: wall %e s, cpu %U+%S s' -a -o "$OUT/$name.log" \
        "$SEMMAP" eval3d --model "$OUT/$name.model" --data "$K" --labels "$K-labels" \
        --frames 250:499 --threads "$THREADS" >"$OUT/$name.eval.txt" 2>>"$OUT/$name.log"
    fi
  done
done
# Timing after all training, so a rebuilt bench_labeller can be rerun alone
# (delete OUT/*.bench.json).
for s in $SUPPORTS; do
  for d in $DEPTHS; do
    name="sq-s$s-d$d"
    if [ ! -s "$OUT/$name.bench.json" ]; then
      echo "== $name: bench (load $(cut -d' ' -f1-3 /proc/loadavg))" | tee -a "$OUT/$name.log"
      SEMMAP_BENCH_MODELS="$name=$OUT/$name.model" "$BENCH" \
        --benchmark_filter='^label/.*/stride:[12]/threads:[12]$' \
        --benchmark_repetitions="$REPS" --benchmark_report_aggregates_only=true \
        --benchmark_out="$OUT/$name.bench.json" --benchmark_out_format=json \
        >>"$OUT/$name.log" 2>&1
    fi
  done
done

# The table: one row per forest.
{
  echo "| min support | max depth | nodes | 2D w/o bg | 3D w/o bg | 2D with bg | 3D with bg | s1 1 thr | s1 2 thr | s2 1 thr | s2 2 thr |"
  echo "|---|---|---|---|---|---|---|---|---|---|---|"
  for s in $SUPPORTS; do
    for d in $DEPTHS; do
      name="sq-s$s-d$d"
      nodes=$(sed -n 's/.*: [0-9]* trees, \([0-9]*\) nodes.*/\1/p' "$OUT/$name.log" | head -1)
      # "  proper:average ... 2D a b  3D c d  gain ..."
      read -r a2 b2 a3 b3 < <(awk '/^summary/ {getline; print $3, $4, $6, $7}' "$OUT/$name.eval.txt")
      ms=()
      for row in stride:1/threads:1 stride:1/threads:2 stride:2/threads:1 stride:2/threads:2; do
        ms+=("$(python3 - "$OUT/$name.bench.json" "$row" <<'EOF'
import json, sys
data = json.load(open(sys.argv[1]))
for b in data["benchmarks"]:
    if b.get("aggregate_name") == "median" and b["run_name"].endswith(sys.argv[2]):
        print("%.1f" % b["real_time"])
        break
EOF
)")
      done
      echo "| $s | $d | $nodes | $a2 | $a3 | $b2 | $b3 | ${ms[0]} | ${ms[1]} | ${ms[2]} | ${ms[3]} |"
    done
  done
} >"$TABLE"
cat "$TABLE"

#!/bin/bash
# Speed-quality tables of docs/labelling.md, on the documented held-out
# split of the kitchen (train on frames 0-249, evaluate on 250-499).
#
# TABLES=strides: the recipe forest (depth features, min support 100, max
#   depth 20, thresholds from two-pixel subsets) at strides STRIDES: 2D mean
#   accuracy without and with background (`semmap eval --stride K`) beside
#   bench_labeller's label and frame rows at that stride (ms and frames/s on
#   1 and 2 threads, medians of REPS repetitions).
# TABLES=grid: forests of min support SUPPORTS x max depth DEPTHS; 2D and 3D
#   mean accuracy (`semmap eval3d`, default variant), node counts, label ms
#   at strides 1 and 2 on 1 and 2 threads.
# TABLES=callgrind (after grid): instructions of FastLabeller::label per
#   frame for each grid forest (`semmap label`, 4 frames of 250-499, one
#   thread, valgrind --tool=callgrind), at strides CG_STRIDES (default 1):
#   the figure that compares forests on a loaded machine. ~3 min a run.
#
#   nice -n 10 scripts/experiments/speed_quality.sh      # OUT=/tmp/semmap-experiments
#   TABLES=strides scripts/experiments/speed_quality.sh
#
# Writes OUT/sq-sS-dD.{model,log,eval.txt,bench.json}, OUT/sq-strides-K.txt,
# OUT/sq-strides.bench.json, OUT/speed_quality.md and
# OUT/speed_quality_strides.md. Delete a file to redo its step.
source "$(dirname "$0")/common.sh"
SUPPORTS="${SUPPORTS:-100 200 400 1000}"
DEPTHS="${DEPTHS:-16 20}"
REPS="${REPS:-3}"
STRIDES="${STRIDES:-1 2 3 4}"
TABLES="${TABLES:-strides grid}"
CG_STRIDES="${CG_STRIDES:-1}"
BENCH="${BENCH:-$ROOT/build/bench/bench_labeller}"
K="$DATA/7scenes-redkitchen"
TABLE="$OUT/speed_quality.md"

# train NAME SUPPORT DEPTH: OUT/NAME.model from frames 0-249 (kept if present).
train() {
  local name="$1" s="$2" d="$3"
  if [ ! -s "$OUT/$name.model" ]; then
    echo "== $name: train (load $(cut -d' ' -f1-3 /proc/loadavg))" | tee "$OUT/$name.log"
    /usr/bin/time -f 'train: wall %e s, cpu %U+%S s' -a -o "$OUT/$name.log" \
      "$SEMMAP" train --data "$K" --labels "$K-labels" --frames 0:249 --families depth \
      --min-support "$s" --max-depth "$d" --threshold-pixels 2 --threads "$THREADS" --quiet \
      --out "$OUT/$name.model" >>"$OUT/$name.log" 2>&1
  fi
}

# bench STEP NAME FILTER JSON: bench_labeller's rows matching FILTER on the
# forest OUT/NAME.model, medians of REPS repetitions, into JSON (kept if
# present); "== STEP: bench" and the run's output go to OUT/NAME.log.
bench() {
  local step="$1" name="$2" filter="$3" json="$4"
  if [ ! -s "$json" ]; then
    echo "== $step: bench (load $(cut -d' ' -f1-3 /proc/loadavg))" | tee -a "$OUT/$name.log"
    SEMMAP_BENCH_MODELS="$name=$OUT/$name.model" "$BENCH" \
      --benchmark_filter="$filter" \
      --benchmark_repetitions="$REPS" --benchmark_report_aggregates_only=true \
      --benchmark_out="$json" --benchmark_out_format=json \
      >>"$OUT/$name.log" 2>&1
  fi
}

# median_ms FILE ROW [FIELD]: the median ms (FIELD real_time, the default,
# or cpu_time: the calling thread) of the bench row whose name ends in ROW
# (without Google Benchmark's /real_time suffix).
median_ms() {
  python3 - "$1" "$2" "${3:-real_time}" <<'EOF'
import json, sys
data = json.load(open(sys.argv[1]))
for b in data["benchmarks"]:
    name = b["run_name"].removesuffix("/real_time")
    if b.get("aggregate_name") == "median" and name.endswith(sys.argv[2]):
        print("%.1f" % b[sys.argv[3]])
        break
EOF
}

if [[ " $TABLES " == *" strides "* ]]; then
  name="sq-s100-d20"
  train "$name" 100 20
  for k in $STRIDES; do
    if [ ! -s "$OUT/sq-strides-$k.txt" ]; then
      echo "== stride $k: eval (load $(cut -d' ' -f1-3 /proc/loadavg))" | tee -a "$OUT/$name.log"
      /usr/bin/time -f "eval stride $k: wall %e s, cpu %U+%S s" -a -o "$OUT/$name.log" \
        "$SEMMAP" eval --model "$OUT/$name.model" --data "$K" --labels "$K-labels" \
        --frames 250:499 --stride "$k" --threads "$THREADS" >"$OUT/sq-strides-$k.txt" \
        2>>"$OUT/$name.log"
    fi
  done
  bench strides "$name" '^(label|frame)/.*/stride:[0-9]+/threads:[12]/real_time$' \
    "$OUT/sq-strides.bench.json"
  {
    echo "Wall ms, frames/s by wall, (calling-thread CPU ms); load $(cut -d' ' -f1-3 /proc/loadavg)"
    echo
    echo "| stride | 2D w/o bg | 2D with bg | label 1 thr | label 2 thr | frame 1 thr | frame 2 thr |"
    echo "|---|---|---|---|---|---|---|"
    for k in $STRIDES; do
      # "mean w/o background  precision recall accuracy": the last column.
      a=$(awk '/^mean w\/o background/ {print $NF}' "$OUT/sq-strides-$k.txt")
      b=$(awk '/^mean with background/ {print $NF}' "$OUT/sq-strides-$k.txt")
      cells=()
      for row in label/$name/stride:$k/threads:1 label/$name/stride:$k/threads:2 \
        frame/$name/stride:$k/threads:1 frame/$name/stride:$k/threads:2; do
        ms=$(median_ms "$OUT/sq-strides.bench.json" "$row")
        cpu=$(median_ms "$OUT/sq-strides.bench.json" "$row" cpu_time)
        cells+=("$ms ms, $(python3 -c "print('%.1f' % (1000.0 / $ms))")/s ($cpu)")
      done
      echo "| $k | $a | $b | ${cells[0]} | ${cells[1]} | ${cells[2]} | ${cells[3]} |"
    done
  } >"$OUT/speed_quality_strides.md"
  cat "$OUT/speed_quality_strides.md"
fi
if [[ " $TABLES " == *" grid "* ]]; then

for s in $SUPPORTS; do
  for d in $DEPTHS; do
    name="sq-s$s-d$d"
    train "$name" "$s" "$d"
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
    bench "$name" "$name" '^label/.*/stride:[12]/threads:[12]/real_time$' \
      "$OUT/$name.bench.json"
  done
done

# The table: one row per forest.
{
  echo "Label wall ms (calling-thread CPU ms), medians of $REPS; load $(cut -d' ' -f1-3 /proc/loadavg)"
  echo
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
        # Calling-thread CPU beside wall: on a loaded machine the CPU figure
        # is the one that compares forests (on two threads it is the wall
        # time two idle cores give).
        ms+=("$(median_ms "$OUT/$name.bench.json" "$row") ($(median_ms "$OUT/$name.bench.json" "$row" cpu_time))")
      done
      echo "| $s | $d | $nodes | $a2 | $a3 | $b2 | $b3 | ${ms[0]} | ${ms[1]} | ${ms[2]} | ${ms[3]} |"
    done
  done
} >"$TABLE"
cat "$TABLE"
fi

[[ " $TABLES " == *" callgrind "* ]] || exit 0
{
  echo "| min support | max depth | $(for k in $CG_STRIDES; do printf 'label M instr/frame, stride %s | ' "$k"; done)"
  echo "|---|---|$(for k in $CG_STRIDES; do printf -- '---|'; done)"
} >"$OUT/speed_quality_callgrind.md"
for s in $SUPPORTS; do
  for d in $DEPTHS; do
    name="sq-s$s-d$d"
    row="| $s | $d |"
    for k in $CG_STRIDES; do
      cg="$OUT/$name.s$k.callgrind"
      if [ ! -s "$cg" ]; then
        echo "== $name: callgrind stride $k (load $(cut -d' ' -f1-3 /proc/loadavg))"
        valgrind --tool=callgrind --callgrind-out-file="$cg" '--toggle-collect=semmap::FastLabeller::label*' \
          "$SEMMAP" label --model "$OUT/$name.model" --data "$K" --frames 250,300,350,400 --stride "$k" \
          --threads 1 --out "$OUT/$name.s$k.labels" >"$OUT/$name.s$k.callgrind.log" 2>&1
      fi
      total=$(callgrind_annotate "$cg" 2>/dev/null | awk '/PROGRAM TOTALS/ {gsub(",", "", $1); print $1; exit}')
      row="$row $((total / 4000000)) |"
    done
    echo "$row" >>"$OUT/speed_quality_callgrind.md"
  done
done
cat "$OUT/speed_quality_callgrind.md"

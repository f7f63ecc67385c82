#!/bin/bash
# The calibrated object confidence figures of docs/views.md (issue 22).
#
# TABLES=kitchen: the kitchen recipe forest (depth features, min support
#   100, max depth 20, threshold pixels 2) trained on frames 0-199,
#   calibrated on 200-249 (`semmap calibrate`, also in 5-frame windows),
#   tested on 250-499 (`semmap eval3d --where mug --object-eval`), map range
#   2 m; objects split at belief valleys of 2 (logit) and cut above 0.3 m
#   (QUERY), the same in calibration and test.
# TABLES=synth: a forest trained on synthetic seeds 1-4 (SPEC defaults),
#   calibrated on seeds 11-20, tested on seeds 31-35 (every class; 160x120,
#   40 frames); objects split at belief valleys of 2.
#
#   nice -n 10 scripts/experiments/object_confidence.sh     # OUT=/tmp/semmap-experiments
#
# Writes OUT/objconf-*.{forest,forest.calib,txt,log}. Delete a file to redo
# its step. Each log ends with the wall and CPU seconds and the load
# average before the step.
source "$(dirname "$0")/common.sh"
TABLES="${TABLES:-kitchen synth}"
K="$DATA/7scenes-redkitchen"
QUERY=(--split-valley 2 --split-extent 0.3)

# step NAME OUTFILE CMD...: runs CMD unless OUTFILE exists; log in OUT/NAME.log.
step() {
  local name="$1" done_file="$2"
  shift 2
  [ -s "$done_file" ] && return 0
  echo "== $name (load $(cut -d' ' -f1-3 /proc/loadavg))" | tee "$OUT/$name.log"
  /usr/bin/time -f "$name: wall %e s, cpu %U+%S s" -a -o "$OUT/$name.log" "$@" \
    >"$OUT/$name.txt.part" 2>>"$OUT/$name.log"
  mv "$OUT/$name.txt.part" "$OUT/$name.txt"
  tail -1 "$OUT/$name.log"
}

if [[ " $TABLES " == *" kitchen "* ]]; then
  F="$OUT/objconf-kitchen.forest"
  step objconf-kitchen-train "$F" "$SEMMAP" train --data "$K" --labels "$K-labels" --frames 0:199 \
    --families depth --min-support 100 --max-depth 20 --threshold-pixels 2 --threads "$THREADS" \
    --out "$F" --quiet
  step objconf-kitchen-calibrate "$F.calib" "$SEMMAP" calibrate --model "$F" --data "$K" \
    --labels "$K-labels" --frames 200:249 --window-frames 5 --max-range 2.0 "${QUERY[@]}" \
    --threads "$THREADS" --quiet
  step objconf-kitchen-test "$OUT/objconf-kitchen-test.txt" "$SEMMAP" eval3d --model "$F" \
    --data "$K" --labels "$K-labels" --frames 250:499 --max-range 2.0 --variants proper:average \
    --where mug --where-show 6 --object-eval "${QUERY[@]}" --out-dir "$OUT/objconf-kitchen-out" \
    --threads "$THREADS" --quiet
  grep -E "^  #|goal|confidence >=|^all|^mug|expected" "$OUT/objconf-kitchen-test.txt"
fi

if [[ " $TABLES " == *" synth "* ]]; then
  F="$OUT/objconf-synth.forest"
  SYN=(--synth-frames 40 --synth-size 160x120)
  step objconf-synth-train "$F" "$SEMMAP" eval3d --train-synth-seeds 1,2,3,4 --synth-seed 5 \
    "${SYN[@]}" --variants proper:average --save-model "$F" --threads "$THREADS" --quiet
  step objconf-synth-calibrate "$F.calib" "$SEMMAP" calibrate --model "$F" \
    --synth-seeds 11,12,13,14,15,16,17,18,19,20 --window-frames 10 "${SYN[@]}" --split-valley 2 \
    --threads "$THREADS" --quiet
  step objconf-synth-test "$OUT/objconf-synth-test.txt" "$SEMMAP" eval3d --model "$F" \
    --synth-seed 31,32,33,34,35 "${SYN[@]}" --variants proper:average --object-eval --split-valley 2 \
    --threads "$THREADS" --quiet
  sed -n '/object-level evaluation/,$p' "$OUT/objconf-synth-test.txt"
fi

#!/bin/bash
# Issue 23: each geometric feature family added to the documented best
# recipe of every set (docs/forest.md, "Geometric feature families" under
# Results). SETS picks the sets, FAMILIES the rows (each is added to the
# set's base families; "-" = the base recipe alone). Tuning stays on the
# documented training splits: every row trains on the training split and
# is scored once on the test split.
#   osd      OSD learn*/test*, schemes shape and object; camera-frame
#            families only (OSD has no poses)
#   synth    generated tabletop scenes as synth_table.sh (2D, seeds 1-10 /
#            101-105, 640x480) with its tuned best, depth + min support
#            100 + 2-pixel threshold subsets
#   synth3d  `semmap eval3d` as docs/views.md "Synthetic": colour+depth SPEC
#            defaults trained on scenes 101-104, fused and scored on scene 1;
#            the generator's floor is given (world z up, floor at z = 0)
#   kitchen  7-Scenes kitchen, trained on 0-249, fused and scored on
#            250-499 with `semmap eval3d` (2D and 3D on the same pixels,
#            map range 2 m, proper:average), the depth recipe of docs/views.md;
#            the floor is fitted once on the training split's floor pixels
#            (`semmap floor`) and given to train and eval3d, and the height
#            row is run a second time with the floor estimated per frame
#   bench    bench_labeller's frame/ rows at strides 1 and 2 for the kitchen
#            forests this script trained (preprocessing included)
# Outputs in $OUT as the other scripts (NAME.txt, NAME.log with times and
# load averages).
source "$(dirname "$0")/common.sh"
SETS="${SETS:-osd synth synth3d kitchen bench}"
FAMILIES="${FAMILIES:-- normal world-normal height curvature}"
CAMERA_FAMILIES="${CAMERA_FAMILIES:-- normal curvature normal,curvature}"
BENCH="${BENCH:-$ROOT/build/bench/bench_labeller}"
K="$DATA/7scenes-redkitchen"

with() {  # with BASE FAMILY: the --families value of a row
  if [ "$2" = "-" ]; then echo "$1"; else echo "$1,$2"; fi
}
tag() { if [ "$1" = "-" ]; then echo "base"; else echo "${1//,/+}"; fi; }

# eval3d_row NAME "TRAIN ARGS" "EVAL3D ARGS": semmap train, then eval3d,
# logging wall/CPU time and load like run_row.
eval3d_row() {
  local name="$1" train_args="$2" eval_args="$3"
  echo "== $name" | tee "$OUT/$name.log"
  local load0 load1 load2
  load0=$(cut -d' ' -f1-3 /proc/loadavg)
  if [ -n "$train_args" ]; then
    # shellcheck disable=SC2086
    /usr/bin/time -f 'train: wall %e s, cpu %U+%S s' -a -o "$OUT/$name.time" \
      "$SEMMAP" train $train_args --threads "$THREADS" --out "$OUT/$name.model" --quiet >>"$OUT/$name.log" 2>&1
  fi
  load1=$(cut -d' ' -f1-3 /proc/loadavg)
  # shellcheck disable=SC2086
  /usr/bin/time -f 'eval3d: wall %e s, cpu %U+%S s' -a -o "$OUT/$name.time" \
    "$SEMMAP" eval3d $eval_args --threads "$THREADS" --quiet >"$OUT/$name.txt" 2>>"$OUT/$name.log"
  load2=$(cut -d' ' -f1-3 /proc/loadavg)
  cat "$OUT/$name.time" >>"$OUT/$name.log"
  rm -f "$OUT/$name.time"
  echo "load average: before train $load0, after train $load1, after eval3d $load2" >>"$OUT/$name.log"
  tail -3 "$OUT/$name.log"
  cat "$OUT/$name.txt"
}

for set in $SETS; do
  case "$set" in
    osd)
      B="--prior uniform --min-support 100 --max-offset 120 --max-region 40 --threshold-pixels 2"
      for scheme in shape object; do
        for fam in $CAMERA_FAMILIES; do
          run_row "geom-osd-$scheme-$(tag "$fam")" \
            "--data $DATA/osd --frames learn* --scheme $scheme --families $(with depth "$fam") $B" \
            "--data $DATA/osd --frames test* --scheme $scheme"
        done
      done
      ;;
    synth)
      for fam in $FAMILIES; do
        ROWS=norm-depth TAG="-geom-$(tag "$fam")" \
          TRAIN_EXTRA="--min-support 100 --threshold-pixels 2 --families $(with depth "$fam")" \
          "$HERE/synth_table.sh"
      done
      ;;
    synth3d)
      for fam in $FAMILIES; do
        eval3d_row "geom-synth3d-$(tag "$fam")" "" \
          "--train-synth-seeds 101,102,103,104 --synth-seed 1 --synth-frames 60 --synth-size 320x240 --families $(with both "$fam") --up 0,0,1 --floor-height 0 --variants proper:average"
      done
      ;;
    kitchen)
      floor=$("$SEMMAP" floor --data "$K" --labels "$K-labels" --frames 0:249 | tee "$OUT/geom-kitchen-floor.txt" | tail -1)
      echo "kitchen floor (training split): $floor"
      for fam in $FAMILIES; do
        name="geom-kitchen-$(tag "$fam")"
        eval3d_row "$name" \
          "--data $K --labels $K-labels --frames 0:249 --families $(with depth "$fam") --min-support 100 --threshold-pixels 2 $floor" \
          "--model $OUT/$name.model --data $K --labels $K-labels --frames 250:499 --max-range 2.0 --variants proper:average $floor"
      done
      case " $FAMILIES " in
        *" height "*)
          name="geom-kitchen-height-estimated"
          eval3d_row "$name" \
            "--data $K --labels $K-labels --frames 0:249 --families depth,height --min-support 100 --threshold-pixels 2" \
            "--model $OUT/$name.model --data $K --labels $K-labels --frames 250:499 --max-range 2.0 --variants proper:average"
          ;;
      esac
      ;;
    bench)
      models=""
      for fam in $FAMILIES; do
        name="geom-kitchen-$(tag "$fam")"
        [ -f "$OUT/$name.model" ] && models="$models${models:+,}$name=$OUT/$name.model"
      done
      echo "== bench: $models; load $(cut -d' ' -f1-3 /proc/loadavg)" | tee "$OUT/geom-bench.log"
      SEMMAP_BENCH_MODELS="$models" "$BENCH" --benchmark_filter='^frame/.*/stride:[12]/threads:2$' \
        --benchmark_repetitions=3 --benchmark_report_aggregates_only=true 2>&1 | tee -a "$OUT/geom-bench.log"
      echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$OUT/geom-bench.log"
      ;;
    *) echo "unknown set $set" >&2; exit 2 ;;
  esac
done

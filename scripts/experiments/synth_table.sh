#!/bin/bash
# Thesis Table 5.1 rows on generated tabletop sequences: train on seeds
# TRAIN_SEEDS, test on other seeds TEST_SEEDS (classes background, mug,
# bowl, box, can). The sequences are written once into $OUT/synth by
# `semmap synth` (orbit, noise on) and reused. Sizes: WIDTH x HEIGHT,
# TRAIN_FRAMES per training seed, TEST_FRAMES per test seed. The defaults
# (640x480, 10 seeds x 20 frames = 200 training frames, 5 seeds x 10 test
# frames) keep every row within a few minutes on 2 cores; see docs/forest.md.
source "$(dirname "$0")/common.sh"
ROWS="${ROWS:-unnorm-color norm-color norm-depth norm-both}"
TRAIN_SEEDS="${TRAIN_SEEDS:-1 2 3 4 5 6 7 8 9 10}"
TEST_SEEDS="${TEST_SEEDS:-101 102 103 104 105}"
TRAIN_FRAMES="${TRAIN_FRAMES:-20}"
TEST_FRAMES="${TEST_FRAMES:-10}"
WIDTH="${WIDTH:-640}"
HEIGHT="${HEIGHT:-480}"
TRAIN_EXTRA="${TRAIN_EXTRA:-}"
TAG="${TAG:-}"
SYNTH="$OUT/synth-${WIDTH}x${HEIGHT}"
mkdir -p "$SYNTH"
make_seq() {  # make_seq NAME SEED FRAMES
  local dir="$SYNTH/$1"
  [ -f "$dir/groundtruth.txt" ] && return 0
  "$SEMMAP" synth --out "$dir" --overwrite --seed "$2" --frames "$3" --width "$WIDTH" --height "$HEIGHT" \
    --threads "$THREADS" >"$dir.log" 2>&1
}
train_data=""
for s in $TRAIN_SEEDS; do make_seq "train-$s-f$TRAIN_FRAMES" "$s" "$TRAIN_FRAMES"; train_data="$train_data --data $SYNTH/train-$s-f$TRAIN_FRAMES"; done
test_data=""
for s in $TEST_SEEDS; do make_seq "test-$s-f$TEST_FRAMES" "$s" "$TEST_FRAMES"; test_data="$test_data --data $SYNTH/test-$s-f$TEST_FRAMES"; done
for row in $ROWS; do
  opts=$(row_features "$row") || exit 2
  run_row "synth-$row$TAG" "$train_data $opts $TRAIN_EXTRA" "$test_data"
done

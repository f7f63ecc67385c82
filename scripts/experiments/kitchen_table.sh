#!/bin/bash
# Table 5.1 rows on the labelled 7-Scenes kitchen: train on frames 0-249,
# test on 250-499 (classes background, table, chair, mug, floor). STEP_TRAIN
# and STEP_TEST subsample the frames (1 = all) to fit the machine's time.
source "$(dirname "$0")/common.sh"
ROWS="${ROWS:-norm-both norm-depth norm-color unnorm-color}"
STEP_TRAIN="${STEP_TRAIN:-1}"
STEP_TEST="${STEP_TEST:-1}"
TRAIN_EXTRA="${TRAIN_EXTRA:-}"
TAG="${TAG:-}"
train_frames=$(seq -s, 0 "$STEP_TRAIN" 249)
test_frames=$(seq -s, 250 "$STEP_TEST" 499)
K="$DATA/7scenes-redkitchen --labels $DATA/7scenes-redkitchen-labels"
for row in $ROWS; do
  opts=$(row_features "$row") || exit 2
  run_row "kitchen-$row$TAG" "--data $K --frames $train_frames $opts $TRAIN_EXTRA" "--data $K --frames $test_frames"
done

#!/bin/bash
# Thesis Table 5.1 rows on OSD: train on learn*, test on test*, for the
# schemes shape ({table, box, cylinder}, frames without occluded objects)
# and object ({table, object}, all frames). Extra training options (e.g.
# the tuned best) come from $TRAIN_EXTRA and $ROWS selects rows.
source "$(dirname "$0")/common.sh"
ROWS="${ROWS:-unnorm-color norm-color norm-depth norm-both}"
SCHEMES="${SCHEMES:-shape object}"
TRAIN_EXTRA="${TRAIN_EXTRA:-}"
TAG="${TAG:-}"
for scheme in $SCHEMES; do
  for row in $ROWS; do
    opts=$(row_features "$row") || exit 2
    run_row "osd-$scheme-$row$TAG" "--data $DATA/osd --frames learn* --scheme $scheme $opts $TRAIN_EXTRA" \
      "--data $DATA/osd --frames test* --scheme $scheme"
  done
done

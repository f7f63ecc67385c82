#!/bin/bash
# Thesis Tables 5.7-5.10 on OSD (scheme shape): min support, max depth, max
# offset, even/uneven sampling. Each run changes one parameter from the
# base configuration (colour+depth, uniform prior, SPEC defaults otherwise;
# depth, offset and sampling sweeps use min support $BASE_SUPPORT).
source "$(dirname "$0")/common.sh"
BASE_SUPPORT="${BASE_SUPPORT:-100}"
BASE="--data $DATA/osd --frames learn* --scheme shape --prior uniform"
EVAL="--data $DATA/osd --frames test* --scheme shape"
SWEEPS="${SWEEPS:-support depth offset sampling}"
for sweep in $SWEEPS; do
  case "$sweep" in
    support) for s in 20 100 1000; do run_row "sweep-support-$s" "$BASE --min-support $s" "$EVAL"; done ;;
    depth) for d in 10; do run_row "sweep-depth-$d" "$BASE --min-support $BASE_SUPPORT --max-depth $d" "$EVAL"; done ;;
    offset) for o in 30 120; do run_row "sweep-offset-$o" "$BASE --min-support $BASE_SUPPORT --max-offset $o" "$EVAL"; done ;;
    sampling) run_row "sweep-uneven" "$BASE --min-support $BASE_SUPPORT --sampling uneven" "$EVAL" ;;
  esac
done

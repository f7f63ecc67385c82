#!/bin/bash
# Thesis Tables 5.7-5.10 on OSD (scheme shape): min support, max depth, max
# offset, even/uneven sampling. Each row changes one parameter of the base
# configuration: families $FAMILIES (default both), uniform prior, min
# support $BASE_SUPPORT (default 100), SPEC defaults otherwise (max depth
# 20, max offset 70, even sampling). The base row is run once, as
# sweep-base. $TRAIN_EXTRA is added to every row.
source "$(dirname "$0")/common.sh"
BASE_SUPPORT="${BASE_SUPPORT:-100}"
FAMILIES="${FAMILIES:-both}"
TRAIN_EXTRA="${TRAIN_EXTRA:-}"
TAG="${TAG:-}"
BASE="--data $DATA/osd --frames learn* --scheme shape --prior uniform --families $FAMILIES $TRAIN_EXTRA"
EVAL="--data $DATA/osd --frames test* --scheme shape"
SWEEPS="${SWEEPS:-base support depth offset sampling}"
for sweep in $SWEEPS; do
  case "$sweep" in
    base) run_row "sweep$TAG-base" "$BASE --min-support $BASE_SUPPORT" "$EVAL" ;;
    support) for s in 20 1000; do run_row "sweep$TAG-support-$s" "$BASE --min-support $s" "$EVAL"; done ;;
    depth) for d in 10 15; do run_row "sweep$TAG-depth-$d" "$BASE --min-support $BASE_SUPPORT --max-depth $d" "$EVAL"; done ;;
    offset) for o in 30 120; do run_row "sweep$TAG-offset-$o" "$BASE --min-support $BASE_SUPPORT --max-offset $o" "$EVAL"; done ;;
    sampling) run_row "sweep$TAG-uneven" "$BASE --min-support $BASE_SUPPORT --sampling uneven" "$EVAL" ;;
    *) echo "unknown sweep $sweep" >&2; exit 2 ;;
  esac
done

# Shared settings for the forest experiments (sourced).
# SEMMAP: the semmap binary; DATA: ../shared/data; OUT: where models,
# tables and logs go (never inside the repository); THREADS: worker
# threads for train and eval (default 2, the machine's cores).
set -euo pipefail
set -f  # option strings hold patterns like learn* that must reach semmap unexpanded
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
SEMMAP="${SEMMAP:-$ROOT/build/client/semmap}"
DATA="${DATA:-$ROOT/../shared/data}"
OUT="${OUT:-/tmp/semmap-experiments}"
THREADS="${THREADS:-2}"
mkdir -p "$OUT"

# run_row NAME "TRAIN ARGS" "EVAL ARGS": trains OUT/NAME.model and writes
# OUT/NAME.txt (table), NAME.json, NAME-confusion.{csv,png}, NAME.log. The
# log ends with wall and CPU seconds of each step and the load average
# (/proc/loadavg: 1, 5, 15 min) before and after it.
run_row() {
  local name="$1" train_args="$2" eval_args="$3"
  echo "== $name: semmap train $train_args --threads $THREADS" | tee "$OUT/$name.log"
  local load0 load1 load2
  load0=$(cut -d' ' -f1-3 /proc/loadavg)
  # shellcheck disable=SC2086
  /usr/bin/time -f 'train: wall %e s, cpu %U+%S s' -a -o "$OUT/$name.time" \
    "$SEMMAP" train $train_args --threads "$THREADS" --out "$OUT/$name.model" --quiet >>"$OUT/$name.log" 2>&1
  load1=$(cut -d' ' -f1-3 /proc/loadavg)
  # shellcheck disable=SC2086
  /usr/bin/time -f 'eval: wall %e s, cpu %U+%S s' -a -o "$OUT/$name.time" \
    "$SEMMAP" eval --model "$OUT/$name.model" $eval_args --threads "$THREADS" --title "$name" --json "$OUT/$name.json" \
    --confusion-csv "$OUT/$name-confusion.csv" --confusion-png "$OUT/$name-confusion.png" >"$OUT/$name.txt" 2>>"$OUT/$name.log"
  load2=$(cut -d' ' -f1-3 /proc/loadavg)
  cat "$OUT/$name.time" >>"$OUT/$name.log"
  rm -f "$OUT/$name.time"
  echo "load average: before train $load0, after train $load1, after eval $load2" >>"$OUT/$name.log"
  tail -3 "$OUT/$name.log"
  cat "$OUT/$name.txt"
}

# The training options of a thesis Table 5.1 row (ROWS names them).
row_features() {
  case "$1" in
    unnorm-color) echo "--families color --unnormalized" ;;
    norm-color) echo "--families color" ;;
    norm-depth) echo "--families depth" ;;
    norm-both) echo "--families both" ;;
    *) echo "unknown row $1" >&2; return 2 ;;
  esac
}

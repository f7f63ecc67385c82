# Shared settings for the forest experiments (sourced).
# SEMMAP: the semmap binary; DATA: ../shared/data; OUT: where models,
# tables and logs go (never inside the repository).
set -euo pipefail
set -f  # option strings hold patterns like learn* that must reach semmap unexpanded
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
SEMMAP="${SEMMAP:-$ROOT/build/client/semmap}"
DATA="${DATA:-$ROOT/../shared/data}"
OUT="${OUT:-/tmp/semmap-experiments}"
mkdir -p "$OUT"

# run_row NAME "TRAIN ARGS" "EVAL ARGS": trains OUT/NAME.model and writes
# OUT/NAME.txt (table), NAME.json, NAME-confusion.{csv,png}, NAME.log.
run_row() {
  local name="$1" train_args="$2" eval_args="$3"
  echo "== $name: semmap train $train_args" | tee "$OUT/$name.log"
  local t0=$(date +%s.%N)
  # shellcheck disable=SC2086
  "$SEMMAP" train $train_args --out "$OUT/$name.model" --quiet >>"$OUT/$name.log" 2>&1
  local t1=$(date +%s.%N)
  # shellcheck disable=SC2086
  "$SEMMAP" eval --model "$OUT/$name.model" $eval_args --title "$name" --json "$OUT/$name.json" \
    --confusion-csv "$OUT/$name-confusion.csv" --confusion-png "$OUT/$name-confusion.png" >"$OUT/$name.txt" 2>>"$OUT/$name.log"
  local t2=$(date +%s.%N)
  printf 'train %.1f s, eval %.1f s\n' "$(echo "$t1 - $t0" | bc)" "$(echo "$t2 - $t1" | bc)" >>"$OUT/$name.log"
  cat "$OUT/$name.txt"
}

#!/usr/bin/env bash
# Figures of docs/operations.md "Durability": the cost of each --fsync policy
# on stream throughput (semmap loadtest, 1 and 4 sessions, kitchen frames,
# policies alternating within every repeat) and the restore time of a
# session from its journal and from its snapshot.
#
#   scripts/experiments/durability.sh            # REPEATS=3 DURATION=10 FRAMES=40
#
# MODEL: the forest the sessions label with (default: the test suite's tiny
# forest, build/test-models/service-tiny-v4-1.forest, which `ctest` trains).
# Prints one line per run with the load average and the server's CPU time.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
B="${SEMMAP_BUILD_DIR:-$ROOT/build}"
KITCHEN="${DATA:-$ROOT/../shared/data}/7scenes-redkitchen"
MODEL="${MODEL:-$B/test-models/service-tiny-v4-1.forest}"
OUT="${OUT:-/tmp/semmap-durability}"
REPEATS="${REPEATS:-3}"
DURATION="${DURATION:-10}"
FRAMES="${FRAMES:-40}"
[ -d "$KITCHEN" ] || { echo "durability.sh: $KITCHEN not found (set DATA)" >&2; exit 1; }
[ -f "$MODEL" ] || { echo "durability.sh: $MODEL not found (run ctest once, or set MODEL)" >&2; exit 1; }
rm -rf "$OUT"
mkdir -p "$OUT/models" "$OUT/data"
cp "$MODEL" "$OUT/models/kitchen.forest"

pid=""
addr=""
start_server() {
  "$B/server/semmap-server" --listen 127.0.0.1:0 --metrics-listen off --model-dir "$OUT/models" \
    --threads 2 "$@" > "$OUT/server.log" 2>&1 &
  pid=$!
  addr=""
  for _ in $(seq 1 600); do
    addr=$(sed -n 's/.*serving on \([0-9.]*:[0-9]*\).*/\1/p' "$OUT/server.log" | sed -n 1p)
    [ -n "$addr" ] && return 0
    kill -0 "$pid" 2>/dev/null || { cat "$OUT/server.log" >&2; exit 1; }
    sleep 0.1
  done
  echo "durability.sh: no server" >&2
  exit 1
}
cpu_s() {  # utime + stime of the server so far
  awk -v hz="$(getconf CLK_TCK)" '{ printf "%.1f", ($14 + $15) / hz }' "/proc/$pid/stat"
}
stop_server() {
  kill -"${1:-TERM}" "$pid"
  wait "$pid" 2>/dev/null || true
}

echo "== stream throughput by --fsync policy (frames/s over ${DURATION} s, rate 0, loadtest)"
for r in $(seq 1 "$REPEATS"); do
  for sessions in 1 4; do
    for policy in off always everysec no; do
      rm -rf "$OUT/data" && mkdir -p "$OUT/data"
      if [ "$policy" = off ]; then start_server; else start_server --data-dir "$OUT/data" --fsync "$policy"; fi
      load=$(cut -d' ' -f1 /proc/loadavg)
      "$B/client/semmap" loadtest --server "$addr" --sessions "$sessions" --rate 0 --duration "$DURATION" \
        --warmup 2 --data "$KITCHEN" --preload 10 --json "$OUT/load.json" > "$OUT/loadtest.log" 2>&1 || true
      fps=$(python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); print(next(c["frames_per_s"] for c in d["calls"] if c["kind"]=="frame"))' "$OUT/load.json")
      printf 'repeat %s sessions %s fsync %-8s frames/s %6.2f  server cpu %s s  load %s\n' \
        "$r" "$sessions" "$policy" "$fps" "$(cpu_s)" "$load"
      stop_server
    done
  done
done

echo "== restore time of one session (${FRAMES} kitchen frames)"
rm -rf "$OUT/data" && mkdir -p "$OUT/data"
start_server --data-dir "$OUT/data" --snapshot-every-frames 0 --snapshot-journal-mb 100000
"$B/client/semmap" stream --server "$addr" --data "$KITCHEN" --frames "0:$((FRAMES - 1))" --model kitchen \
  --session r1 --rate 0 --quiet > "$OUT/stream.log"
"$B/client/semmap" sessions --server "$addr" --info r1 --json
stop_server KILL
du -b "$OUT/data/sessions/r1"/*
start_server --data-dir "$OUT/data"
echo "after kill -9 (snapshot of the empty map + ${FRAMES} journal records):"
grep -E "restored|restore:" "$OUT/server.log"
"$B/client/semmap" sessions --server "$addr" --info r1 --json
stop_server TERM
du -b "$OUT/data/sessions/r1"/*
start_server --data-dir "$OUT/data"
echo "after a clean shutdown (snapshot only):"
grep -E "restored|restore:" "$OUT/server.log"
stop_server TERM

#!/usr/bin/env bash
# Paired runs of the label/fuse overlap: the same server binary, the same
# frames and model, --overlap-label-fuse off and on alternating, PAIRS times
# per stride. Each run starts a fresh server on a free loopback port, drives
# it with `semmap loadtest`, and prints one line: mode, stride, frames/s,
# client p50/p99, the server's label/fuse p50 and the server's CPU seconds
# (utime+stime from /proc over the measured run) beside the wall seconds.
#
#   MODEL=path/to/kitchen.forest scripts/experiments/overlap.sh
#
# MODEL: a forest of the documented recipe (README "Train"); DATA: the
# kitchen frames (default ../shared/data/7scenes-redkitchen); PAIRS (3),
# STRIDES ("1 2"), SESSIONS (1), RATE (30), DURATION (12 s).
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
SEMMAP="${SEMMAP:-$ROOT/build/client/semmap}"
SERVER="${SERVER:-$ROOT/build/server/semmap-server}"
DATA="${DATA:-$ROOT/../shared/data/7scenes-redkitchen}"
MODEL="${MODEL:?set MODEL to a .forest file of the documented recipe}"
PAIRS="${PAIRS:-3}"
STRIDES="${STRIDES:-1 2}"
SESSIONS="${SESSIONS:-1}"
RATE="${RATE:-30}"
DURATION="${DURATION:-12}"
OUT="${OUT:-/tmp/semmap-overlap}"
mkdir -p "$OUT/models"
cp "$MODEL" "$OUT/models/kitchen.forest"

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
cpu_s() { awk '{printf "%.2f", ($14 + $15) / 100}' "/proc/$1/stat"; }

run() {
  local mode="$1" stride="$2" port log pid cpu0 cpu1 t0 t1
  port=$(free_port)
  log="$OUT/server-$mode-$stride.log"
  "$SERVER" --listen "127.0.0.1:$port" --model-dir "$OUT/models" --metrics-listen off \
    --overlap-label-fuse "$mode" >"$log" 2>&1 &
  pid=$!
  for _ in $(seq 100); do grep -q 'serving on' "$log" && break; sleep 0.1; done
  cpu0=$(cpu_s "$pid")
  t0=$(date +%s.%N)
  "$SEMMAP" loadtest --server "127.0.0.1:$port" --sessions "$SESSIONS" --rate "$RATE" \
    --duration "$DURATION" --data "$DATA" --stride "$stride" --json "$OUT/run.json" \
    >"$OUT/loadtest-$mode-$stride.txt" 2>&1
  cpu1=$(cpu_s "$pid")
  t1=$(date +%s.%N)
  kill "$pid"; wait "$pid" 2>/dev/null || true
  python3 - "$OUT/run.json" "$mode" "$stride" "$cpu0" "$cpu1" "$t0" "$t1" <<'EOF'
import json, sys
r = json.load(open(sys.argv[1]))
mode, stride = sys.argv[2], sys.argv[3]
cpu = float(sys.argv[5]) - float(sys.argv[4])
wall = float(sys.argv[7]) - float(sys.argv[6])
calls = {c["kind"]: c for c in r.get("calls", [])}
frames = calls.get("frame", {})
stages = r.get("server_stages", {})
def q(d, k):
    v = d.get(k)
    return f"{v:.1f}" if isinstance(v, (int, float)) else "-"
print(f"overlap={mode:3} stride={stride} frames/s={frames.get('frames_per_s', 0):.1f} "
      f"p50={q(frames, 'p50_ms')} p99={q(frames, 'p99_ms')} "
      f"label_p50={q(stages.get('label', {}), 'p50_ms')} fuse_p50={q(stages.get('fuse', {}), 'p50_ms')} "
      f"server_cpu_s={cpu:.1f} wall_s={wall:.1f} load={open('/proc/loadavg').read().split()[0]}")
EOF
}

for stride in $STRIDES; do
  for _ in $(seq "$PAIRS"); do
    run off "$stride"
    run on "$stride"
  done
done

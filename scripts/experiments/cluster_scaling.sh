#!/usr/bin/env bash
# Throughput and latency of a cluster through HAProxy with 1, 2 and 3
# replicas, and the proxy's own cost per frame against a direct connection
# (docs/operations.md, "Replicas behind a proxy", figures).
#
#   MODEL=build/test-models/service-tiny-v4-2.forest scripts/experiments/cluster_scaling.sh
#
# MODEL: the forest the replicas serve (default the test suite's tiny
# forest, which the tests train and cache in build/test-models); SIZE:
# synthetic frame size (default 320x240); SESSIONS (6); DURATION (10 s);
# REPEATS (3). Each repeat runs 1 replica direct, then 1, 2 and 3 replicas
# through the proxy, so the configurations alternate over the machine's
# drift. Every run starts a fresh cluster (scripts/cluster.sh) and prints the
# load average before it; results go to $OUT (default
# /tmp/semmap-cluster-scaling), one loadtest JSON per run, and the last lines
# are a table of each configuration's runs and medians (frames/s, p50, p99,
# and the client's latency beyond the server's own total per frame: wire,
# gRPC and, through the proxy, HAProxy's hop).
set -euo pipefail
cd "$(dirname "$0")/../.."
MODEL=${MODEL:-build/test-models/service-tiny-v4-2.forest}
SIZE=${SIZE:-320x240}
SESSIONS=${SESSIONS:-6}
DURATION=${DURATION:-10}
REPEATS=${REPEATS:-3}
OUT=${OUT:-/tmp/semmap-cluster-scaling}
SEMMAP=${SEMMAP:-build/client/semmap}
mkdir -p "$OUT/models"
cp "$MODEL" "$OUT/models/tiny.forest"
export SEMMAP_MODEL_DIR="$OUT/models" SEMMAP_CLUSTER_DIR="$OUT/cluster"

loadtest() {  # ADDRESS NAME
  echo "-- $2 (load $(cut -d' ' -f1-3 /proc/loadavg))"
  "$SEMMAP" loadtest --server "$1" --sessions "$SESSIONS" --rate 0 --inflight 2 \
    --duration "$DURATION" --warmup 2 --synth-size "$SIZE" --json "$OUT/$2.json" |
    grep -E "frames/s|StreamFrames|errors" || true
}

for r in $(seq 1 "$REPEATS"); do
  for n in 1 2 3; do
    rm -rf "$OUT/cluster"
    proxy=$(scripts/cluster.sh up "$n" | tail -1)
    if [ "$n" = 1 ]; then
      # The same replica without the proxy in between, just before.
      direct=$(awk '{print $2}' "$OUT/cluster/replicas")
      loadtest "$direct" "direct-1-replica-run$r"
    fi
    loadtest "$proxy" "proxy-$n-replicas-run$r"
    scripts/cluster.sh status
    scripts/cluster.sh down >/dev/null
  done
done

python3 - "$OUT" "$REPEATS" <<'PY'
import json, statistics, sys
out, repeats = sys.argv[1], int(sys.argv[2])
def runs(name):
    rows = []
    for r in range(1, repeats + 1):
        with open(f"{out}/{name}-run{r}.json") as f:
            j = json.load(f)
        frame = j["calls"][0]
        total = j["server_stages"].get("total", {}).get("p50_ms", float("nan"))
        rows.append((frame["frames_per_s"], frame["p50_ms"], frame["p99_ms"],
                     frame["p50_ms"] - total, sum(j["errors"].values())))
    return rows
print("| configuration | frames/s (runs) | median | per replica | p50 ms | p99 ms | beyond server p50 ms | errors |")
print("|---|---|---|---|---|---|---|---|")
for name, n in (("direct-1-replica", 1), ("proxy-1-replicas", 1), ("proxy-2-replicas", 2),
                ("proxy-3-replicas", 3)):
    rows = runs(name)
    med = [statistics.median(c) for c in zip(*rows)]
    print(f"| {name} | {', '.join('%.1f' % r[0] for r in rows)} | {med[0]:.1f} | {med[0] / n:.1f} "
          f"| {med[1]:.0f} | {med[2]:.0f} | {', '.join('%.1f' % r[3] for r in rows)} "
          f"(median {med[3]:.1f}) | {sum(r[4] for r in rows)} |")
PY

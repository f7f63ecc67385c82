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
# REPEATS (2). Every run starts a fresh cluster (scripts/cluster.sh) and
# prints the load average before it; results go to $OUT (default
# /tmp/semmap-cluster-scaling), one loadtest JSON per run.
set -euo pipefail
cd "$(dirname "$0")/../.."
MODEL=${MODEL:-build/test-models/service-tiny-v4-2.forest}
SIZE=${SIZE:-320x240}
SESSIONS=${SESSIONS:-6}
DURATION=${DURATION:-10}
REPEATS=${REPEATS:-2}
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
    loadtest "$proxy" "proxy-$n-replicas-run$r"
    scripts/cluster.sh status
    if [ "$n" = 1 ]; then
      # The same replica without the proxy in between.
      direct=$(awk '{print $2}' "$OUT/cluster/replicas")
      loadtest "$direct" "direct-1-replica-run$r"
    fi
    scripts/cluster.sh down >/dev/null
  done
done

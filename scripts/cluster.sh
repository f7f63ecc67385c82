#!/usr/bin/env bash
# A semmap cluster on this machine: etcd, N semmap-server replicas sharing
# one data folder, and HAProxy in front, on free loopback ports
# (docs/operations.md, "Replicas behind a proxy").
#
#   scripts/cluster.sh up N [-- SERVER_FLAGS...]   start; the last line printed
#                                 is the proxy's address HOST:PORT. Replicas
#                                 run with --max-sessions 64 (a survivor takes
#                                 a dead peer's sessions on top of its own);
#                                 SERVER_FLAGS come last and override it
#   scripts/cluster.sh status     one line per replica: name, address, "pid P",
#                                 ready or not, "sessions N" (its open sessions)
#   scripts/cluster.sh down       stop everything it started (SIGTERM, then
#                                 SIGKILL after 20 s); no process is left
#
# Environment: SEMMAP_CLUSTER_DIR (state, logs, data; default out/cluster),
# SEMMAP_BUILD_DIR (default build), SEMMAP_MODEL_DIR (default models; the
# replicas serve every forest in it).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
build=${SEMMAP_BUILD_DIR:-build}
dir=${SEMMAP_CLUSTER_DIR:-out/cluster}
models=${SEMMAP_MODEL_DIR:-models}
server="$build/server/semmap-server"

die() {
  echo "cluster.sh: $*" >&2
  exit 1
}

# A port nobody listens on now (the kernel's choice for port 0).
free_port() {
  python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1]); s.close()'
}

# Waits for "serving on HOST:PORT" in a replica's log; prints HOST:PORT.
wait_serving() {
  local log=$1 pid=$2
  for _ in $(seq 1 600); do
    if grep -q "serving on" "$log" 2>/dev/null; then
      sed -n 's/.*serving on \([0-9.]*:[0-9]*\).*/\1/p' "$log" | tail -1
      return 0
    fi
    kill -0 "$pid" 2>/dev/null || { cat "$log" >&2; die "replica exited (log: $log)"; }
    sleep 0.1
  done
  die "no 'serving on' in $log within 60 s"
}

metrics_line() {
  # "metrics on port N" in the start line.
  sed -n 's/.*metrics on port \([0-9]*\).*/\1/p' "$1" | tail -1
}

stop_pid() {
  local pid=$1
  kill -0 "$pid" 2>/dev/null || return 0
  kill -TERM "$pid" 2>/dev/null || true
  for _ in $(seq 1 200); do
    kill -0 "$pid" 2>/dev/null || return 0
    sleep 0.1
  done
  kill -KILL "$pid" 2>/dev/null || true
}

cmd=${1:-}
case "$cmd" in
  up)
    n=${2:-}
    [[ "$n" =~ ^[1-9][0-9]*$ ]] || die "usage: cluster.sh up N [-- SERVER_FLAGS...]"
    shift 2
    [ "${1:-}" = "--" ] && shift
    [ -x "$server" ] || die "$server missing (build first: scripts/build.sh)"
    command -v haproxy >/dev/null || die "haproxy missing (scripts/install-deps.sh installs it)"
    command -v etcd >/dev/null || die "etcd missing (scripts/install-deps.sh installs etcd-server)"
    [ -d "$models" ] || die "model folder $models missing (SEMMAP_MODEL_DIR)"
    [ -f "$dir/pids" ] && die "a cluster is already up in $dir (cluster.sh down first)"
    mkdir -p "$dir"
    : >"$dir/pids"
    : >"$dir/replicas"
    mkdir -p "$dir/data"
    # etcd first: it is stopped last (down reads the pids backwards).
    etcd_port=$(free_port)
    peer_port=$(free_port)
    etcd --name semmap --data-dir "$dir/etcd-data" \
      --listen-client-urls "http://127.0.0.1:$etcd_port" \
      --advertise-client-urls "http://127.0.0.1:$etcd_port" \
      --listen-peer-urls "http://127.0.0.1:$peer_port" \
      --initial-advertise-peer-urls "http://127.0.0.1:$peer_port" \
      --initial-cluster "semmap=http://127.0.0.1:$peer_port" --log-level warn \
      >"$dir/etcd.log" 2>&1 &
    echo "$!" >"$dir/etcd.pid"
    echo "$!" >>"$dir/pids"
    for _ in $(seq 1 100); do
      python3 -c 'import sys, urllib.request; urllib.request.urlopen(urllib.request.Request(sys.argv[1], data=b"{\"key\":\"Lw==\"}"), timeout=1)' \
        "http://127.0.0.1:$etcd_port/v3/kv/range" 2>/dev/null && break
      sleep 0.2
    done
    echo "http://127.0.0.1:$etcd_port" >"$dir/etcd"
    : >"$dir/replica-pids"
    specs=()
    for i in $(seq 1 "$n"); do
      name=r$i
      "$server" --listen 127.0.0.1:0 --metrics-listen 127.0.0.1:0 --model-dir "$models" \
        --data-dir "$dir/data" --etcd "http://127.0.0.1:$etcd_port" --threads 1 \
        --drain-delay-s 1 --max-sessions 64 "$@" >"$dir/$name.log" 2>&1 &
      echo "$!" >>"$dir/pids"
      echo "$!" >>"$dir/replica-pids"
    done
    i=0
    while read -r pid; do
      i=$((i + 1))
      name=r$i
      addr=$(wait_serving "$dir/$name.log" "$pid")
      metrics=$(metrics_line "$dir/$name.log")
      [ -n "$metrics" ] || die "$name has no metrics port (log: $dir/$name.log)"
      echo "$name $addr $metrics $pid" >>"$dir/replicas"
      specs+=("$name=$addr,$metrics")
    done <"$dir/replica-pids"
    proxy_port=$(free_port)
    scripts/cluster/haproxy-cfg.sh "127.0.0.1:$proxy_port" "${specs[@]}" >"$dir/haproxy.cfg"
    haproxy -f "$dir/haproxy.cfg" -db >"$dir/haproxy.log" 2>&1 &
    echo "$!" >>"$dir/pids"
    echo "127.0.0.1:$proxy_port" >"$dir/proxy"
    sleep 1
    kill -0 "$(tail -1 "$dir/pids")" 2>/dev/null || { cat "$dir/haproxy.log" >&2; die "haproxy exited"; }
    while read -r name addr metrics pid; do
      echo "replica $name $addr (metrics 127.0.0.1:$metrics, pid $pid)"
    done <"$dir/replicas"
    echo "proxy (haproxy, logs in $dir):"
    echo "127.0.0.1:$proxy_port"
    ;;
  status)
    [ -f "$dir/replicas" ] || die "no cluster in $dir"
    echo "proxy $(cat "$dir/proxy") etcd $(cat "$dir/etcd")"
    while read -r name addr metrics pid; do
      if ! kill -0 "$pid" 2>/dev/null; then
        echo "$name $addr pid $pid down sessions 0"
        continue
      fi
      ready=$(python3 - "$metrics" <<'PY'
import sys, urllib.request, urllib.error
try:
    with urllib.request.urlopen("http://127.0.0.1:%s/readyz" % sys.argv[1], timeout=2) as r:
        print(r.read().decode().strip())
except urllib.error.HTTPError as e:
    print(e.read().decode().strip() or "not-ready")
except Exception:
    print("unreachable")
PY
)
      sessions=$(python3 - "$metrics" <<'PY'
import sys, urllib.request
try:
    text = urllib.request.urlopen("http://127.0.0.1:%s/metrics" % sys.argv[1], timeout=2).read().decode()
    print(next((l.split()[1] for l in text.splitlines() if l.startswith("semmap_sessions ")), "0"))
except Exception:
    print("?")
PY
)
      echo "$name $addr pid $pid $ready sessions $sessions"
    done <"$dir/replicas"
    ;;
  down)
    [ -f "$dir/pids" ] || { echo "no cluster in $dir"; exit 0; }
    # The proxy first (last in the file) so nothing new arrives, then the
    # replicas together (SIGTERM: they drain, snapshot and release their
    # leases), etcd last.
    stop_pid "$(tail -1 "$dir/pids")"
    replica_pids=$(cat "$dir/replica-pids" 2>/dev/null || true)
    for pid in $replica_pids; do kill -TERM "$pid" 2>/dev/null || true; done
    for pid in $replica_pids; do stop_pid "$pid"; done
    [ -f "$dir/etcd.pid" ] && stop_pid "$(cat "$dir/etcd.pid")"
    left=0
    while read -r pid; do
      if kill -0 "$pid" 2>/dev/null; then left=1; echo "pid $pid still runs" >&2; fi
    done <"$dir/pids"
    rm -f "$dir/pids" "$dir/replicas" "$dir/replica-pids" "$dir/proxy" "$dir/etcd" "$dir/etcd.pid"
    [ "$left" = 0 ] || die "processes left behind"
    echo "cluster down"
    ;;
  *)
    sed -n '2,15p' "$0"
    exit 2
    ;;
esac

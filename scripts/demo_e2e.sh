#!/usr/bin/env bash
# The main job end to end, through the service, on data it makes itself:
#   1. generate synthetic tabletop sequences (training and test scenes),
#   2. train a small forest on the training scenes,
#   3. start semmap-server on loopback (a free port),
#   4. stream the test sequence into a session and print the 2D-vs-3D table,
#   5. ask "where is the mug" and print the answers beside the ground truth,
#   6. write the top-down map picture,
#   7. shut the server down (SIGINT, exit 0).
#
#   scripts/demo_e2e.sh            full version (640x480, a few minutes)
#   scripts/demo_e2e.sh --quick    short version for CI (320x240, ~1-2 min)
#   scripts/demo_e2e.sh --kitchen [DATA]   the same on the labelled 7-Scenes
#                                  kitchen in DATA (default ../shared/data):
#                                  train on frames 0-249, stream 250-499
#   --model FILE    use this forest instead of training one
#
# Expects a build in ./build (scripts/build.sh) or $SEMMAP_BUILD_DIR.
# Output goes to $SEMMAP_DEMO_DIR (default out/demo-e2e).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)

quick=0
kitchen=""
model_file=""
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) quick=1 ;;
    --kitchen)
      kitchen="$root/../shared/data"
      if [ $# -gt 1 ] && [ "${2#--}" = "$2" ]; then kitchen=$2; shift; fi ;;
    --model) model_file=$2; shift ;;
    -h|--help) sed -n '2,21p' "$0"; exit 0 ;;
    *) echo "demo_e2e: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
  shift
done

build=${SEMMAP_BUILD_DIR:-build}
semmap=$build/client/semmap
server=$build/server/semmap-server
out=${SEMMAP_DEMO_DIR:-out/demo-e2e}
for b in "$semmap" "$server"; do
  [ -x "$b" ] || { echo "demo_e2e: $b not found; run scripts/build.sh first" >&2; exit 1; }
done
rm -rf "$out"
mkdir -p "$out/models" "$out/maps"
step() { printf '\n== %s\n' "$*"; }
t_start=$(date +%s)

server_pid=""
cleanup() {
  if [ -n "$server_pid" ] && kill -0 "$server_pid" 2>/dev/null; then
    kill -INT "$server_pid" 2>/dev/null || true
    wait "$server_pid" 2>/dev/null || true
  fi
}
trap cleanup EXIT

if [ -z "$kitchen" ]; then
  # Closer than the default orbit so the objects cover enough pixels; the
  # feature offsets scale with the image (px*m).
  # Depth features only (colour carries no class information in these
  # scenes by construction, docs/synth.md) and leaves of a few hundred
  # pixels: smaller, overconfident leaves are what fusion amplifies into
  # false objects (docs/forest.md, docs/views.md).
  if [ $quick = 1 ]; then
    size=(--width 320 --height 240 --radius 0.8); seeds=(1 2 4); train_frames=10; test_frames=30
    train_opts=(--trees 3 --max-depth 14 --candidates 100 --pixels 1000 --min-support 100 --max-offset 20
                --max-region 8 --families depth --threshold-pixels 2)
  else
    size=(--width 640 --height 480 --radius 0.8); seeds=(1 2 4 5); train_frames=15; test_frames=90
    train_opts=(--trees 3 --max-depth 16 --candidates 200 --pixels 2000 --min-support 400 --max-offset 40
                --max-region 16 --families depth --threshold-pixels 2)
  fi
  voxel=0.02
  # The tabletop is within ~1.3 m of the camera; the room's walls and floor
  # beyond are left out of the map (they are background and far from the
  # objects the demo asks about).
  max_range=1.4
  step "1. generating synthetic tabletop scenes: ${#seeds[@]} for training (seeds ${seeds[*]}), an unseen one for testing (seed 3)"
  train_data=()
  for seed in "${seeds[@]}"; do
    "$semmap" synth --out "$out/train-$seed" --seed "$seed" --frames "$train_frames" "${size[@]}" | sed -n 1p
    train_data+=(--data "$out/train-$seed")
  done
  "$semmap" synth --out "$out/test" --seed 3 --frames "$test_frames" "${size[@]}" | grep -v "^valid\|^time"
  data=(--data "$out/test")
  truth=(--truth "$out/test/objects.csv")
  if [ -z "$model_file" ]; then
    step "2. training a small forest on the training scenes (${train_opts[*]})"
    "$semmap" train "${train_data[@]}" --out "$out/models/demo.forest" \
      "${train_opts[@]}" --quiet | tail -n 3
  fi
else
  [ -d "$kitchen/7scenes-redkitchen" ] || { echo "demo_e2e: $kitchen/7scenes-redkitchen not found" >&2; exit 1; }
  voxel=0.02
  # The map's default range (4 m): with the evidence cap the far counter and
  # walls no longer turn into false mugs (docs/views.md, "Correlated
  # evidence").
  max_range=4.0
  if [ $quick = 1 ]; then test_sel=250:329; else test_sel=250:499; fi
  data=(--data "$kitchen/7scenes-redkitchen" --labels "$kitchen/7scenes-redkitchen-labels" --frames "$test_sel")
  # No object list: the true mugs are the largest clusters of mug-labelled
  # pixels of the streamed frames, back-projected in 3D.
  truth=(--truth-data "$kitchen/7scenes-redkitchen" --truth-labels "$kitchen/7scenes-redkitchen-labels"
         --truth-frames "$test_sel" --truth-count 2)
  step "1. real data: the labelled 7-Scenes kitchen in $kitchen (stream frames $test_sel)"
  if [ -z "$model_file" ]; then
    # The kitchen's tuned forest (docs/forest.md): depth features (7-Scenes
    # colour is not registered to depth), leaves of at least 100 pixels,
    # thresholds from two-pixel subsets; SPEC defaults otherwise. About a
    # minute on two quiet cores.
    step "2. training a forest on kitchen frames 0-249 (depth features, min support 100)"
    "$semmap" train --data "$kitchen/7scenes-redkitchen" --labels "$kitchen/7scenes-redkitchen-labels" \
      --frames "0:249" --out "$out/models/demo.forest" --families depth --min-support 100 \
      --threshold-pixels 2 --quiet | tail -n 3
  fi
fi
if [ -n "$model_file" ]; then
  step "2. using the forest $model_file"
  cp "$model_file" "$out/models/demo.forest"
fi

step "3. starting semmap-server on loopback (a free port), models from $out/models"
# --data-dir: the demo's session is journaled and would survive a crash or a
# restart of the server (docs/operations.md "Durability").
mkdir -p "$out/maps" "$out/data"
"$server" --listen 127.0.0.1:0 --metrics-listen off --model-dir "$out/models" --map-dir "$out/maps" \
  --data-dir "$out/data" \
  > "$out/server.log" 2>&1 &
server_pid=$!
addr=""
for _ in $(seq 1 100); do
  addr=$(sed -n 's/.*serving on \([0-9.]*:[0-9]*\).*/\1/p' "$out/server.log" | sed -n 1p)
  [ -n "$addr" ] && break
  kill -0 "$server_pid" 2>/dev/null || { cat "$out/server.log" >&2; echo "demo_e2e: the server did not start" >&2; exit 1; }
  sleep 0.2
done
[ -n "$addr" ] || { cat "$out/server.log" >&2; echo "demo_e2e: the server did not report its port" >&2; exit 1; }
echo "semmap-server (pid $server_pid) serving on $addr"
"$semmap" models --server "$addr"

step "4. streaming the test sequence into session 'demo' (as fast as the server takes it), then the 2D forest vs the 3D map"
"$semmap" stream --server "$addr" "${data[@]}" --model demo --session demo --voxel-size "$voxel" \
  --max-range "$max_range" --rate 0 \
  --eval --eval-json "$out/eval-2d-vs-3d.json" --quiet

step "5. where is the mug?"
"$semmap" query --server "$addr" --session demo --class mug "${truth[@]}"

step "6. the top-down map picture"
"$semmap" export --server "$addr" --session demo --format png --out "$out/map-topdown.png"
"$semmap" export --server "$addr" --session demo --format smap --out "$out/demo.smap"

"$semmap" stats --server "$addr" | sed -n 1,4p

step "7. shutting the server down (SIGINT)"
kill -INT "$server_pid"
rc=0
wait "$server_pid" || rc=$?
server_pid=""
if [ $rc -ne 0 ]; then
  echo "demo_e2e: semmap-server exited with $rc" >&2
  tail -n 20 "$out/server.log" >&2
  exit 1
fi
echo "semmap-server exited cleanly"
echo
echo "done in $(( $(date +%s) - t_start )) s; outputs in $out: map-topdown.png, demo.smap, eval-2d-vs-3d.json, server.log"

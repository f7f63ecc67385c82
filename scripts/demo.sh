#!/usr/bin/env bash
# The main job, end to end, on data it makes itself. `--quick` runs a short
# version (CI's smoke test). Expects a build in ./build (scripts/build.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0
[ "${1:-}" = "--quick" ] && quick=1
bin=build/client/semmap
out=${SEMMAP_DEMO_DIR:-out/demo}
mkdir -p "$out"
echo "== semmap demo (output in $out)"
"$bin" --version

#!/usr/bin/env bash
# Runs one libFuzzer target for a while: scripts/fuzz.sh TARGET [SECONDS]
# (default 60). TARGET is one of fuzz_image_header, fuzz_forest_io,
# fuzz_map_io, fuzz_journal, fuzz_frame, fuzz_datasets (tests/fuzz/).
# Builds it in a clang 14 ASan+UBSan+libFuzzer tree (build-fuzz, configured
# on first use; SEMMAP_FUZZ_TREE overrides; SEMMAP_FUZZ_NO_BUILD=1 skips the
# build, so several runs can share a tree), makes the seed corpus from real
# files, then
# fuzzes with the seeds and the checked-in regressions. New interesting
# inputs go to <tree>/fuzz-corpus/TARGET, crashes to
# <tree>/fuzz-artifacts/TARGET/: add a crash to
# tests/fuzz/regressions/TARGET/ with a regression test when it is fixed.
# Exit status: 0 when no finding, libFuzzer's otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."
target=${1:?usage: scripts/fuzz.sh TARGET [SECONDS]}
seconds=${2:-60}
tree=${SEMMAP_FUZZ_TREE:-build-fuzz}
if [ ! -f "$tree/CMakeCache.txt" ]; then
  launcher=()
  if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
  cmake -S . -B "$tree" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 \
    -DSEMMAP_SANITIZE=ON -DSEMMAP_FUZZ=ON -DSEMMAP_WERROR=OFF -DSEMMAP_BUILD_BENCH=OFF \
    "${launcher[@]}" >/dev/null
fi
if [ "${SEMMAP_FUZZ_NO_BUILD:-0}" != 1 ]; then
  cmake --build "$tree" -j"$(nproc 2>/dev/null || echo 2)" --target "$target" make_fuzz_seeds
fi
seeds="$tree/tests/fuzz/seeds"
[ -d "$seeds/$target" ] || "$tree/tests/fuzz/make_fuzz_seeds" "$seeds" >/dev/null
corpus="$tree/fuzz-corpus/$target"
artifacts="$tree/fuzz-artifacts/$target"
mkdir -p "$corpus" "$artifacts"
dirs=("$corpus" "$seeds/$target")
[ -d "tests/fuzz/regressions/$target" ] && dirs+=("tests/fuzz/regressions/$target")
# Leak checking is off for the reason given in .ci/run (OpenCV's one-time
# tables); -rss_limit_mb turns any input that makes a reader allocate more
# than 2 GB into a finding, which is what a decode bomb is.
ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  "$tree/tests/fuzz/$target" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=10 \
  -print_final_stats=1 -artifact_prefix="$artifacts/" "${dirs[@]}"

#!/usr/bin/env bash
# Configures and builds semmap into ./build (Release). Extra arguments go to
# CMake's configure step, e.g. -DSEMMAP_WERROR=ON.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc 2>/dev/null || echo 2)
gen=()
if command -v ninja >/dev/null 2>&1 && [ ! -f build/Makefile ]; then gen=(-G Ninja); fi
cmake -S . -B build "${gen[@]}" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build build -j"$jobs"

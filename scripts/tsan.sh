#!/usr/bin/env bash
# Runs the tests whose threads are ours under ThreadSanitizer:
#   scripts/tsan.sh [engine|all]   (default all)
# in a clang 14 tree (build-tsan; SEMMAP_TSAN_TREE overrides), -O1 with line
# tables, halt_on_error=1. Debian's gRPC and protobuf are not instrumented (a
# TSan run of the integration tests reports thousands of races inside them),
# so only binaries that open neither a channel nor a server run here
# (docs/security.md, "ThreadSanitizer"):
#   engine  the engine's parallel loops at two or more threads (training,
#           both labellers, fusion, rendering), the mapper's overlap of
#           labelling and fusion, the journal's background syncer and the
#           session store, the worker pool and the session manager. No
#           protobuf: it builds without the generated code and the server
#           core, in about two thirds of the time of `all`.
#   all     engine, plus the services called directly on protobuf messages
#           (service_core_test: the session, frame and query services on a
#           two-thread pool), which needs the generated code and the server
#           core built in the tree.
# CI (.ci/run) does not run this: a second clang tree would take it past its
# 30 minutes (docs/security.md). Run it after changing threaded code.
# tests/tsan.supp may list third-party frames only.
set -euo pipefail
cd "$(dirname "$0")/.."
scope=${1:-all}
tree=${SEMMAP_TSAN_TREE:-build-tsan}

targets=(mapper_test persist_test server_state_test fast_labeller_test forest_training_test
  semantic_map_test map_render_test)
tests='Mapper|FsyncPolicy|Journal|SessionStore|RestorePolicy|Snapshot|WorkerPool|SessionManager'
tests+='|MetricsRegistry|LatencyHistogram'
tests+='|FastLabeller\.OutputDoesNotDependOnThreadsOrBands|TrainerTest\.DeterministicForASeedWhateverTheThreadCount'
tests+='|LabellerTest\.DistributionsAreNormalisedAndThreadIndependent|SemanticMapIntegrate\.IsDeterministic'
tests+='|RenderTest\.ThreadsDoNotChangeTheImageAndBadOptionsAreRejected'
case "$scope" in
  engine) ;;
  all)
    targets+=(service_core_test)
    tests+='|ServiceCoreTest'
    ;;
  *) echo "usage: scripts/tsan.sh [engine|all]" >&2; exit 2 ;;
esac

launcher=()
if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
# Only the targets named are built: `engine` compiles no generated code (the
# server's state, server_state_test, is free of protobuf).
cmake -S . -B "$tree" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "${launcher[@]}" \
  -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only" \
  -DSEMMAP_SANITIZE_THREAD=ON -DSEMMAP_WERROR=ON -DSEMMAP_BUILD_BENCH=OFF >/dev/null
cmake --build "$tree" -j"$(nproc 2>/dev/null || echo 2)" --target "${targets[@]}"
TSAN_OPTIONS="suppressions=$PWD/tests/tsan.supp:halt_on_error=1:second_deadlock_stack=1" \
  ctest --test-dir "$tree" -R "^($tests)(\\.|\$)" --output-on-failure -j2 --timeout 900 \
  | tee "$tree/ctest.log"
grep -qE '100% tests passed' "$tree/ctest.log" || { echo "tsan: no test ran"; exit 1; }
# A renamed test must not drop out of the run unnoticed.
expected=(Mapper Journal SessionStore WorkerPool SessionManager FastLabeller TrainerTest
  SemanticMapIntegrate RenderTest)
[ "$scope" = all ] && expected+=(ServiceCoreTest)
for name in "${expected[@]}"; do
  grep -qE "Test +#[0-9]+: ${name}\." "$tree/ctest.log" || { echo "tsan: no ${name} test ran"; exit 1; }
done

#!/usr/bin/env bash
# The whole CTest suite under AddressSanitizer + UndefinedBehaviorSanitizer (issue 18 item 6,
# docs/testing.md). Not part of .ci/run: on 2 cores the build takes ~55 min and the suite ~22.
#   tests/sanitizers/run.sh [build-dir] [ctest args...]      (default build dir: build-asan)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BUILD="${1:-$ROOT/build-asan}"
shift || true
cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRETEX_SANITIZE=address,undefined \
      -DRETEX_BUILD_BENCH=OFF >/dev/null
cmake --build "$BUILD" -j "$(nproc)"
# Leak checking on, the first error fatal. allocator_may_return_null: the memory tests ask
# for more than exists on purpose and expect a clean error, not ASan's allocation abort.
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:allocator_may_return_null=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
ctest --test-dir "$BUILD" --output-on-failure -j "$(nproc)" --timeout 1500 "$@"

#!/usr/bin/env bash
# The whole CTest suite under AddressSanitizer + UndefinedBehaviorSanitizer (issue 18 item 6).
# Not part of .ci/run (it takes well over an hour on 2 cores). Usage:
#   tests/sanitizers/run.sh [build-dir]        (default: build-asan)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BUILD="${1:-$ROOT/build-asan}"
cmake -S "$ROOT" -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRETEX_SANITIZE=address,undefined \
      -DRETEX_BUILD_BENCH=OFF >/dev/null
cmake --build "$BUILD" -j "$(nproc)"
# PoCL's kernels run in JIT-compiled code that ASan cannot see into; its CPU device needs
# the address space ASan reserves, so no RLIMIT_AS tests change meaning (they run in a
# child under `ulimit -v`, which ASan's shadow memory cannot live under: see docs/testing.md).
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:halt_on_error=1:detect_odr_violation=0:allocator_may_return_null=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export LSAN_OPTIONS="suppressions=$ROOT/tests/sanitizers/lsan.supp:print_suppressions=0"
ctest --test-dir "$BUILD" --output-on-failure -j "$(nproc)" "$@"

#!/usr/bin/env bash
# The sanitizer build: clang, AddressSanitizer + UndefinedBehaviorSanitizer (+ libFuzzer's
# coverage instrumentation, so the fuzz harnesses of tests/fuzz/ build from the same folder),
# -O1 with assertions on. One build serves both the sanitized test suite and scripts/fuzz.sh.
#   scripts/sanitize.sh configure   # configure only (fuzz.sh calls this)
#   scripts/sanitize.sh test        # configure, build everything, run every suite under CTest
# Env: SAN_BUILD (default build-san), SAN_JOBS (default nproc). The long accuracy cases
# (doctest names starting with "slow:") are skipped: they would take hours under ASan. So is
# the filter's Monte Carlo consistency case (12 runs of code the vio suite already runs under
# the sanitizers; 430 s of the sanitized suites' CPU time).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${SAN_BUILD:-$root/build-san}"
jobs="${SAN_JOBS:-$(nproc)}"
mode="${1:-test}"

command -v clang++ >/dev/null || { echo "sanitize.sh: clang++ not found (run scripts/install_deps.sh)" >&2; exit 2; }
flags="-O1 -gline-tables-only -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined"
configure() {
  mkdir -p "$build"
  CC=clang CXX=clang++ cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Sanitize \
    -DVIFAULT_WERROR=OFF -DVIFAULT_BUILD_BENCH=OFF \
    -DCMAKE_C_FLAGS="$flags" -DCMAKE_CXX_FLAGS="$flags" \
    '-DVIFAULT_TEST_EXCLUDE=slow:*;filter from truth: not overconfident*' >"$build/configure.log" 2>&1 ||
    { cat "$build/configure.log" >&2; echo "sanitize.sh: configure failed" >&2; exit 1; }
}

case "$mode" in
  configure) configure ;;
  test)
    t0=$(date +%s)
    configure
    echo "sanitize.sh: building in $build (clang, ASan+UBSan, -O1; log $build/build.log)"
    cmake --build "$build" -j"$jobs" >"$build/build.log" 2>&1 ||
      { tail -50 "$build/build.log" >&2; echo "sanitize.sh: build failed" >&2; exit 1; }
    t1=$(date +%s)
    echo "sanitize.sh: built in $((t1 - t0)) s; running the suites"
    # Leaks are findings (suppressed only in the third-party GL stack, tests/lsan.supp); any
    # UBSan report aborts the test.
    ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1 \
    LSAN_OPTIONS=suppressions="$root/tests/lsan.supp" \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
      ctest --test-dir "$build" --output-on-failure -j"$jobs"
    echo "sanitize.sh: suites passed under ASan+UBSan in $(( $(date +%s) - t1 )) s"
    ;;
  *) echo "usage: sanitize.sh [configure|test]" >&2; exit 2 ;;
esac

#!/usr/bin/env bash
# Builds the libFuzzer harnesses of tests/fuzz/ in the sanitizer build (scripts/sanitize.sh:
# clang, libraries instrumented with -fsanitize=fuzzer-no-link,address,undefined) and runs each for
# FUZZ_SECONDS (default 60) on a copy of its seed corpus. Fails on any crash, leak, timeout or
# sanitizer report; prints the executions of every harness.
#   FUZZ_SECONDS=60 scripts/fuzz.sh            # all harnesses
#   scripts/fuzz.sh fault_plan tum             # some
# Env: FUZZ_SECONDS, FUZZ_BUILD (default build-san, shared with sanitize.sh), FUZZ_JOBS (build jobs, default 2),
#      FUZZ_PARALLEL (harnesses run at once, default nproc), FUZZ_MAX_LEN (default 4096),
#      FUZZ_KEEP=1 keeps the work folder (crash inputs are copied
#      to $FUZZ_BUILD/findings/ in any case).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${FUZZ_BUILD:-$root/build-san}"
seconds="${FUZZ_SECONDS:-60}"
jobs="${FUZZ_JOBS:-2}"
max_len="${FUZZ_MAX_LEN:-4096}"
all=(imu_csv groundtruth_csv tum camera_yaml imu_yaml simulate_config fault_plan campaign
     eval_options fault_log png estimator detections vio_config scene camera_csv vifault_json
     estimator_output frame_store kalibr_rig)
if [ $# -gt 0 ]; then harnesses=("$@"); else harnesses=("${all[@]}"); fi

command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ not found" >&2; exit 2; }
t0=$(date +%s)
SAN_BUILD="$build" "$root/scripts/sanitize.sh" configure
targets=()
for h in "${harnesses[@]}"; do targets+=("fuzz_$h"); done
cmake --build "$build" -j"$jobs" --target "${targets[@]}" >"$build/fuzz_build.log" 2>&1 ||
  { tail -50 "$build/fuzz_build.log" >&2; echo "fuzz.sh: build failed" >&2; exit 1; }
t1=$(date +%s)
echo "fuzz.sh: built ${#harnesses[@]} harnesses in $((t1 - t0)) s; ${seconds} s each"

work="$(mktemp -d "${TMPDIR:-/tmp}/vifault_fuzz.XXXXXX")"
[ "${FUZZ_KEEP:-0}" = 1 ] || trap 'rm -rf "$work"' EXIT
mkdir -p "$build/findings"
# One harness: runs it and writes its table row (and any finding) to $work/$h.row.
fuzz_one() {
  local h="$1" exe="$build/tests/fuzz/fuzz_$1" corpus="$work/$1" log="$work/$1.log" rc=0
  mkdir -p "$corpus" "$work/$h.art"
  cp "$root/tests/fuzz/corpus/$h/"* "$corpus/"
  # -timeout: an input taking over 10 s counts as a hang; -rss_limit_mb guards against
  # runaway allocation; ASan's detect_leaks stays on (leaks are findings).
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    "$exe" "$corpus" -seed="${FUZZ_SEED:-1}" -max_total_time="$seconds" -max_len="$max_len" -timeout=10 \
    -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$work/$h.art/" >"$log" 2>&1 || rc=$?
  local execs rate ncorp result=ok
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo 0)
  rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo 0)
  ncorp=$(ls "$corpus" | wc -l)
  if [ "$rc" -ne 0 ] || grep -qE 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error:|SUMMARY: UndefinedBehaviorSanitizer' "$log"; then
    result="FAILED (rc $rc)"
    cp "$log" "$build/findings/$h.log"
    cp "$work/$h.art/"* "$build/findings/" 2>/dev/null || true
  fi
  {
    printf '%-18s %12s %10s %8s  %s\n' "$h" "$execs" "$rate" "$ncorp" "$result"
    if [ "$result" != ok ]; then
      grep -E 'ERROR:|runtime error:|SUMMARY:|terminate called|what\(\)' "$log" | head -5 | sed 's/^/    /'
      echo "    log and crash inputs: $build/findings/"
    fi
  } >"$work/$h.row"
}
# FUZZ_PARALLEL harnesses at a time (default: one per core); each is a single libFuzzer
# process with its own seed, so running them side by side changes no input they are given.
parallel="${FUZZ_PARALLEL:-$(nproc)}"
running=0
for h in "${harnesses[@]}"; do
  fuzz_one "$h" &
  running=$((running + 1))
  if [ "$running" -ge "$parallel" ]; then
    wait -n || true
    running=$((running - 1))
  fi
done
wait || true
status=0
printf '%-18s %12s %10s %8s  %s\n' harness executions exec/s corpus result
for h in "${harnesses[@]}"; do
  if [ -f "$work/$h.row" ]; then cat "$work/$h.row"; else echo "$h: no result"; status=1; fi
  grep -q 'FAILED' "$work/$h.row" 2>/dev/null && status=1
done
echo "fuzz.sh: total $(( $(date +%s) - t0 )) s"
exit $status

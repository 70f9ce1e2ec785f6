#!/usr/bin/env bash
# Regenerates docs/results.md: runs the benchmarks, the two acceptance protocols and the paper's
# campaign on simulated tracks (and, with RESULTS_IMAGES=1, on rendered images), keeps their
# JSON in OUT, then writes the page from it (scripts/results.py). Nothing on the page is typed
# by hand.
#   scripts/results.sh [BUILD_DIR] [OUT]      # make results
# Defaults: build, out/results. Takes about 30 minutes on a 2-core machine (RESULTS_IMAGES=1:
# about 8 more). Env: RESULTS_SEEDS (rendered acceptance seeds, default 1,2,3,4,5),
# RESULTS_INIT=0 leaves out the initialization study (about 30 minutes), RESULTS_RIGS=0 the
# shipped rigs (about 2 minutes).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build=${1:-build}
out=${2:-out/results}
py=/usr/bin/python3
[ -x "$py" ] || py=python3
vf="$build/app/vifault"
for f in "$vf" "$build/bench/bench_pipeline" "$build/tests/vio/test_vio"; do
  [ -x "$f" ] || { echo "results.sh: $f not found (build first: make build)" >&2; exit 2; }
done
mkdir -p "$out"
out=$(cd "$out" && pwd)
durations="$out/durations.txt"
: >"$durations"
timed() {  # name command...: runs it, appends "name seconds" to durations.txt
  local name=$1
  shift
  local t0
  t0=$(date +%s)
  "$@"
  echo "$name $(( $(date +%s) - t0 ))" >>"$durations"
}

echo "results.sh: benchmarks (bench_pipeline)"
timed bench "$build/bench/bench_pipeline" --out "$out/bench.json" >"$out/bench.log"
echo "results.sh: acceptance on simulated tracks (20 runs of 60 s, with controls)"
VIFAULT_RESULTS_DIR="$out" timed acceptance_tracks \
  "$build/tests/vio/test_vio" -tc="slow: acceptance on simulated*" >"$out/acceptance_tracks.log"
echo "results.sh: acceptance on rendered images (seeds ${RESULTS_SEEDS:-1,2,3,4,5})"
VIFAULT_RESULTS_DIR="$out" VIFAULT_RENDERED_SEEDS="${RESULTS_SEEDS:-1,2,3,4,5}" \
  timed acceptance_rendered \
  "$build/tests/vio/test_vio" -tc="slow: acceptance on rendered*" >"$out/acceptance_rendered.log"
echo "results.sh: the paper's Table 1 on simulated tracks"
cache=$(mktemp -d)
trap 'rm -rf "$cache"' EXIT
rm -rf "$out/paper_tracks"
timed campaign_tracks "$vf" campaign "$root/campaigns/paper_table1_tracks.json" \
  --out "$out/paper_tracks" --cache "$cache" >"$out/paper_tracks.log" 2>&1
timed report_tracks "$vf" report "$out/paper_tracks" >>"$out/paper_tracks.log" 2>&1
echo "results.sh: Table 1 on simulated tracks with the fault mitigation off and on"
rm -rf "$out/paper_tracks_resilience"
timed campaign_tracks_resilience "$vf" campaign \
  "$root/campaigns/paper_table1_tracks_resilience.json" --out "$out/paper_tracks_resilience" \
  --cache "$cache" >"$out/paper_tracks_resilience.log" 2>&1
if [ "${RESULTS_INIT:-1}" = 1 ]; then
  echo "results.sh: the initialization study (rendered sequences at rest and in motion)"
  timed init_study "$root/scripts/init_study.sh" "$build" "$out/init_study" >"$out/init_study.log"
fi
if [ "${RESULTS_RIGS:-1}" = 1 ]; then
  echo "results.sh: the shipped rigs (rendered 20 s walks)"
  timed rig_study "$root/scripts/rig_study.sh" "$build" "$out/rig_study" >"$out/rig_study.log"
fi
echo "results.sh: a random fault study on simulated tracks (40 plans, mitigation off and on)"
rm -rf "$out/random_tracks"
timed campaign_random_tracks "$vf" campaign "$root/campaigns/random_tracks.json" \
  --out "$out/random_tracks" --cache "$cache" >"$out/random_tracks.log" 2>&1
"$py" "$root/scripts/random_study.py" "$out/random_tracks" \
  --json "$out/random_tracks/random_study.json" >>"$out/random_tracks.log"
if [ "${RESULTS_IMAGES:-0}" = 1 ]; then
  echo "results.sh: the paper's Table 1 on rendered images (rendering included, fresh cache)"
  rm -rf "$out/paper_images"
  timed campaign_images "$vf" campaign "$root/campaigns/paper_table1.json" \
    --out "$out/paper_images" --cache "$cache" >"$out/paper_images.log" 2>&1
  "$vf" report "$out/paper_images" >>"$out/paper_images.log" 2>&1
fi
"$py" "$root/scripts/results.py" "$out" >"$root/docs/results.md"
echo "results.sh: wrote docs/results.md from $out"

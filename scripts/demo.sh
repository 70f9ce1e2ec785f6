#!/usr/bin/env bash
# The main job on the built-in default: the paper's fault study (campaigns/paper_table1.json)
# on the default simulated sequence, its report, and a teaching video.
# Usage: scripts/demo.sh BUILD_DIR OUT_DIR [CAMPAIGN]
set -euo pipefail
build=${1:-build}
out=${2:-out/demo}
campaign=${3:-campaigns/paper_table1.json}
vf="$build/app/vifault"
mkdir -p "$out"
export VIFAULT_CACHE=${VIFAULT_CACHE:-$out/cache}
start=$(date +%s)
"$vf" campaign "$campaign" --out "$out/paper" --jobs "$(nproc)"
"$vf" report "$out/paper"
"$vf" demo --campaign "$out/paper" --out "$out/demo.mp4" --force || echo "demo: video skipped"
echo "demo: finished in $(( $(date +%s) - start )) s"
echo "demo: report at $out/paper/report/index.html, video at $out/demo.mp4"

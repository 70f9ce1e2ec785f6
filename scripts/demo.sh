#!/usr/bin/env bash
# The main job on the built-in default:
#  1. the paper's fault study, every row of Table 1 (campaigns/paper_table1_tracks.json: the
#     default 60 s sequence, feature tracks simulated from the exact ground truth), and its report;
#  2. a short rendered sequence with a camera blackout through the image frontend, and the
#     teaching video of it.
# The same study through rendered images and the image frontend is
#   scripts/demo.sh BUILD OUT campaigns/paper_table1.json
# (about 8 minutes for the campaign on a 2-core machine, rendering included).
# Usage: scripts/demo.sh BUILD_DIR OUT_DIR [CAMPAIGN]
set -euo pipefail
build=${1:-build}
out=${2:-out/demo}
campaign=${3:-campaigns/paper_table1_tracks.json}
vf="$build/app/vifault"
mkdir -p "$out"
export VIFAULT_CACHE=${VIFAULT_CACHE:-$out/cache}
start=$(date +%s)
"$vf" campaign "$campaign" --out "$out/paper" --jobs "$(nproc)"
"$vf" report "$out/paper"
"$vf" campaign campaigns/demo_video.json --out "$out/video" --jobs "$(nproc)"
"$vf" demo --campaign "$out/video" --run "camera_drop/50 frames at 8 s" --start 3 --duration 12 \
  --out "$out/demo.mp4" --force
echo "demo: finished in $(( $(date +%s) - start )) s"
echo "demo: report at $out/paper/report/index.html, video at $out/demo.mp4"

#!/usr/bin/env bash
# The main job on the built-in default: simulate the default sequence (later: the paper's
# fault campaign and its report). Usage: scripts/demo.sh BUILD_DIR OUT_DIR
set -euo pipefail
build=${1:-build}
out=${2:-out/demo}
vf="$build/app/vifault"
mkdir -p "$out"
"$vf" simulate --out "$out/sequence" --force
echo "demo: sequence written to $out/sequence"

#!/usr/bin/env bash
# Accuracy on rendered images: the default 60 s xr_walk in the industrial
# room, rendered for each seed (sensor noise and pixel noise differ; the walk is the same), run
# through the image frontend and the MSCKF, scored against the exact ground truth.
#   scripts/acceptance_images.sh [BUILD_DIR] [WORK_DIR] [SEEDS...]
# Defaults: build, out/acceptance_images, seeds 1 2 3 4 5. Sequences are kept in WORK_DIR/seq_N
# and reused. Env: INIT (static | truth, default static), DURATION (default 60), TRAJECTORY
# (a ground-truth file to replay instead of xr_walk). Prints one line per seed (ATE se3, RPE 1 s,
# VIO ms per frame median / p99, divergence) and a summary; exit 1 when a run fails.
set -euo pipefail
build=${1:-build}
work=${2:-out/acceptance_images}
shift $(( $# > 2 ? 2 : $# )) || true
seeds=("$@")
[ ${#seeds[@]} -gt 0 ] || seeds=(1 2 3 4 5)
vf="$build/app/vifault"
init=${INIT:-static}
dur=${DURATION:-60}
traj=()
[ -z "${TRAJECTORY:-}" ] || traj=(--trajectory "$TRAJECTORY")
py=/usr/bin/python3
[ -x "$py" ] || py=python3
mkdir -p "$work"
for s in "${seeds[@]}"; do
  seq="$work/seq_$s"
  if [ ! -f "$seq/vifault.json" ]; then
    t0=$(date +%s)
    "$vf" simulate --duration "$dur" --seed "$s" "${traj[@]}" --out "$seq" --force >"$work/simulate_$s.log" 2>&1
    echo "seed $s: simulated in $(( $(date +%s) - t0 )) s"
  fi
  "$vf" run --in "$seq" --frontend images --init "$init" --seed "$s" --eval --force \
    --out "$work/run_${init}_$s" >"$work/run_${init}_$s.log" 2>&1
done
"$py" - "$work" "$init" "${seeds[@]}" <<'PY'
import json, sys
work, init, seeds = sys.argv[1], sys.argv[2], sys.argv[3:]
print(f"{'seed':>4} {'ATE se3 [mm]':>13} {'RPE 1s [mm]':>12} {'VIO med [ms]':>13} {'p99 [ms]':>9} {'coverage':>9}  diverged")
ates = []
for s in seeds:
    d = f"{work}/run_{init}_{s}"
    m = json.load(open(f"{d}/metrics.json"))
    t = json.load(open(f"{d}/timing.json"))
    ate = m["ate"]["se3"]["translation_m"]["rmse"] * 1e3
    rpe = m["rpe"]["1s"]["translation_m"]["rmse"] * 1e3
    tot = t["total"]  # wall clock per stereo frame, frontend + backend
    div = m.get("divergence", {}).get("diverged")
    cov = m.get("association", {}).get("coverage", float("nan"))
    ates.append(ate)
    print(f"{s:>4} {ate:13.2f} {rpe:12.2f} {tot['median_ms']:13.2f} {tot['p99_ms']:9.2f} {cov:9.3f}  {div}")
print(f"ATE se3 over {len(ates)} seeds: min {min(ates):.2f} mean {sum(ates)/len(ates):.2f} max {max(ates):.2f} mm (init {init})")
PY

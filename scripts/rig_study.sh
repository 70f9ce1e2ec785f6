#!/usr/bin/env bash
# The shipped rigs: for each folder of rigs/ (and the headset at 30 Hz, between the samples of
# its 1 kHz IMU), the rendered 20 s xr_walk (`vifault simulate --rig`), then `vifault run
# --eval` with its defaults; writes OUT/rig_study.json (per rig: cameras, rates, render time per
# stereo frame, ATE, first pose, fault-free detections) for docs/results.md.
#   scripts/rig_study.sh [BUILD_DIR] [OUT]     # about 2 minutes on a 2-core machine
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build=${1:-build}
out=${2:-out/rig_study}
py=/usr/bin/python3
[ -x "$py" ] || py=python3
vf="$build/app/vifault"
[ -x "$vf" ] || { echo "rig_study.sh: $vf not found (build first: make build)" >&2; exit 2; }
mkdir -p "$out"
out=$(cd "$out" && pwd)
dur=${RIG_STUDY_DURATION:-20}
# name | rig folder | camera rate [Hz]
cases=()
for r in "$root"/rigs/*/; do
  r=${r%/}
  cases+=("$(basename "$r")|$r|20")
done
cases+=("xr_headset at 30 Hz|$root/rigs/xr_headset|30")
list="$out/cases.txt"
: >"$list"
i=0
for c in "${cases[@]}"; do
  IFS='|' read -r name rig rate <<<"$c"
  d="$out/case$i"
  mkdir -p "$d"
  echo "{\"duration_s\": $dur, \"camera\": {\"rate_hz\": $rate}}" >"$d/simulate.json"
  echo "rig_study.sh: [$((i + 1))/${#cases[@]}] $name"
  t0=$(date +%s.%N)
  "$vf" simulate --config "$d/simulate.json" --rig "$rig" --force --out "$d/seq" >"$d/simulate.log" 2>&1
  t1=$(date +%s.%N)
  "$vf" run --in "$d/seq" --eval --force --out "$d/run" >"$d/run.log" 2>&1 || true
  rm -rf "$d/seq/mav0/cam0/data" "$d/seq/mav0/cam1/data"  # the images are not needed any more
  printf '%s\t%s\t%s\n' "$d" "$name" "$(awk "BEGIN { print $t1 - $t0 }")" >>"$list"
  i=$((i + 1))
done
"$py" - "$list" "$out/rig_study.json" "$dur" <<'PY'
import json, sys
rows = []
for line in open(sys.argv[1]):
    d, name, wall = line.rstrip("\n").split("\t")
    seq = json.load(open(f"{d}/seq/vifault.json"))
    cfg = json.load(open(f"{d}/seq/simulate_config.json"))
    row = {"rig": name, "imu_rate_hz": cfg["imu"]["rate_hz"],
           "camera_rate_hz": cfg["camera"]["rate_hz"], "simulate_wall_s": float(wall)}
    cams = []
    for c in ("cam0", "cam1"):
        y = open(f"{d}/seq/mav0/{c}/sensor.yaml").read()
        res = [l for l in y.splitlines() if l.startswith("resolution:")][0].split(":", 1)[1].strip()
        model = [l for l in y.splitlines() if l.startswith("distortion_model:")][0].split(":", 1)[1].strip()
        cams.append({"resolution": res, "distortion_model": model})
    row["cameras"] = cams
    frames = sum(1 for _ in open(f"{d}/seq/mav0/cam0/data.csv")) - 1
    row["frames"] = frames
    row["simulate_ms_per_stereo_frame"] = 1e3 * float(wall) / frames
    try:
        m = json.load(open(f"{d}/run/metrics.json"))
        row["ate_rmse_m"] = m["ate"]["se3"]["translation_m"]["rmse"]
        row["initialization"] = m["initialization"]
    except (OSError, KeyError):
        row["ate_rmse_m"] = None
        row["initialization"] = None
    det = {}
    try:
        for l in list(open(f"{d}/run/detections.csv"))[1:]:
            f = l.strip().split(",")
            if len(f) >= 4 and f[2] == "onset":
                det[f[3]] = det.get(f[3], 0) + 1
    except OSError:
        pass
    row["fault_free_detections"] = det
    rows.append(row)
json.dump({"duration_s": float(sys.argv[3]), "cases": rows}, open(sys.argv[2], "w"), indent=2)
PY
echo "rig_study.sh: wrote $out/rig_study.json"

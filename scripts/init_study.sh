#!/usr/bin/env bash
# The initialization study: rendered 20 s sequences that start at rest and in motion (xr_walk
# mid-walk and mid-turn over walk seeds, the recorded EuRoC trajectories replayed from their
# start and from mid-flight, V2_02 at 20 Hz and at its native 200 Hz over noise seeds, an IMU on
# a vibrating support at rest and walking), each run with `--init auto` and with `--init truth`; writes
# OUT/init_study.json and prints the table (time to the first pose, ATE of both, their ratio).
#   scripts/init_study.sh [BUILD_DIR] [OUT]     # about 20 minutes on a 2-core machine
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build=${1:-build}
out=${2:-out/init_study}
py=/usr/bin/python3
[ -x "$py" ] || py=python3
vf="$build/app/vifault"
[ -x "$vf" ] || { echo "init_study.sh: $vf not found (build first: make build)" >&2; exit 2; }
mkdir -p "$out"
out=$(cd "$out" && pwd)
dur=${INIT_STUDY_DURATION:-20}
v2_20="$root/data/trajectories/euroc_V2_02_medium_gt.csv"
v2_200="$root/data/trajectories/euroc_V2_02_medium_gt_200hz_60s.csv"
# A support vibrating at 25 Hz with 0.15 m/s^2 and 0.015 rad/s RMS per axis (5-6x the white noise).
vib='"vibration": {"accel_rms_m_s2": 0.15, "gyro_rms_rad_s": 0.015}'
# name | trajectory JSON (the simulate config's "trajectory" object) [| seed [| imu JSON]]
cases=(
  "xr_walk rest|{}"
  "xr_walk from 6 s|{\"start_s\": 6}"
  "xr_walk from 8.5 s|{\"start_s\": 8.5}"
  "xr_walk from 11 s|{\"start_s\": 11}"
  "xr_walk seed 21 from 6 s|{\"seed\": 21, \"start_s\": 6}"
  "xr_walk seed 22 from 8.5 s|{\"seed\": 22, \"start_s\": 8.5}"
  "xr_walk seed 23 from 6 s|{\"seed\": 23, \"start_s\": 6}"
  "xr_walk seed 23 from 8.5 s|{\"seed\": 23, \"start_s\": 8.5}"
  "V1_01 rest|{\"type\": \"file\", \"file\": \"$root/data/trajectories/euroc_V1_01_easy_gt.csv\"}"
  "V1_01 from 40 s|{\"type\": \"file\", \"file\": \"$root/data/trajectories/euroc_V1_01_easy_gt.csv\", \"start_s\": 40}"
  "V2_01 from 30 s|{\"type\": \"file\", \"file\": \"$root/data/trajectories/euroc_V2_01_easy_gt.csv\", \"start_s\": 30}"
  "V2_02 from 30 s|{\"type\": \"file\", \"file\": \"$root/data/trajectories/euroc_V2_02_medium_gt.csv\", \"start_s\": 30}"
  "V2_03 from 30 s|{\"type\": \"file\", \"file\": \"$root/data/trajectories/euroc_V2_03_difficult_gt.csv\", \"start_s\": 30}"
  "V2_02 rest, seed 1|{\"type\": \"file\", \"file\": \"$v2_20\"}|1"
  "V2_02 rest, seed 2|{\"type\": \"file\", \"file\": \"$v2_20\"}|2"
  "V2_02 rest, seed 3|{\"type\": \"file\", \"file\": \"$v2_20\"}|3"
  "V2_02 200 Hz rest, seed 1|{\"type\": \"file\", \"file\": \"$v2_200\"}|1"
  "V2_02 200 Hz rest, seed 2|{\"type\": \"file\", \"file\": \"$v2_200\"}|2"
  "V2_02 200 Hz rest, seed 3|{\"type\": \"file\", \"file\": \"$v2_200\"}|3"
  "V2_02 200 Hz from 30 s|{\"type\": \"file\", \"file\": \"$v2_200\", \"start_s\": 30}"
  "xr_walk rest, vibration|{}|42|$vib"
  "xr_walk from 6 s, vibration|{\"start_s\": 6}|42|$vib"
)
list="$out/cases.txt"
: >"$list"
i=0
for c in "${cases[@]}"; do
  IFS='|' read -r name traj seed imu <<<"$c"
  d="$out/case$i"
  mkdir -p "$d"
  echo "{\"duration_s\": $dur, \"seed\": ${seed:-42}, \"trajectory\": $traj, \"imu\": {${imu:-}}}" >"$d/simulate.json"
  echo "init_study.sh: [$((i + 1))/${#cases[@]}] $name"
  "$vf" simulate --config "$d/simulate.json" --force --out "$d/seq" >"$d/simulate.log" 2>&1
  for init in auto truth; do
    "$vf" run --in "$d/seq" --init "$init" --eval --force --out "$d/$init" >"$d/$init.log" 2>&1 ||
      true  # a run without output is a row of the table too
  done
  rm -rf "$d/seq/mav0/cam0" "$d/seq/mav0/cam1"  # the images are not needed any more
  printf '%s\t%s\n' "$d" "$name" >>"$list"
  i=$((i + 1))
done
"$py" "$root/scripts/init_study.py" "$list" "$out/init_study.json"

#!/usr/bin/env bash
# The opt-in OpenVINS check on every shipped rig (CTest entry `openvins.rigs`, label openvins;
# `make test-openvins OPENVINS_DIR=...`): per folder of rigs/, the rendered 20 s walk
# (`vifault simulate --rig`), then OpenVINS through estimators/openvins/openvins.json with
# `vifault run --eval`: status ok, a first pose, coverage and ATE within the rig's bound below.
# Control: tumvi's images with its equidistant lenses described as radial-tangential must
# exceed tumvi's bound (a bound the wrong lens model passes would say nothing).
#   tests/openvins/test_openvins_rigs.sh VIFAULT_EXE ESTIMATOR_JSON RIGS_DIR
set -euo pipefail
exe="$1"
est="$2"
rigs="$3"
# Measured (OpenVINS at rpng/open_vins 6948812, openvins.json): ATE se3 RMSE euroc 17.5 mm,
# xr_headset 41 mm, tumvi 10.2 mm; first pose after 4.55-4.6 s, coverage 0.77 on each
# (OpenVINS's initializer collects 2 s and waits for the walk's first jerk); the control 14.5 m.
# Our own filter's target on these walks (1 cm, first pose within 1 s) is not OpenVINS's:
# docs/estimators.md. The bounds leave room for other OpenVINS versions and compilers (on the
# default sequence, whose head frame differs from rigs/euroc's, OpenVINS ends at 172 mm).
declare -A max_ate_m=([euroc]=0.06 [xr_headset]=0.1 [tumvi]=0.03)
max_first_pose_s=6.0
min_coverage=0.6
if [ ! -x "$(dirname "$est")/build/vifault_openvins" ]; then
  echo "test_openvins_rigs: $(dirname "$est")/build/vifault_openvins missing: run estimators/openvins/build.sh" >&2
  exit 1
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
# check NAME SEQ BOUND: 0 when OpenVINS on SEQ is within the bounds, 1 otherwise.
check() {
  local name="$1" seq="$2" bound="$3" out="$tmp/run_$1"
  "$exe" run --estimator "$est" --in "$seq" --eval --out "$out" >"$tmp/$name.log" 2>&1 || true
  [ -f "$out/estimator.json" ] || { echo "$name: no estimator.json" >&2; return 1; }
  /usr/bin/python3 - "$out" "$name" "$bound" "$max_first_pose_s" "$min_coverage" <<'PY'
import json, sys
out, name = sys.argv[1], sys.argv[2]
max_ate, max_first, min_cov = map(float, sys.argv[3:])
e = json.load(open(f"{out}/estimator.json"))
try:
    m = json.load(open(f"{out}/metrics.json"))
    ate = m["ate"]["se3"]["translation_m"]["rmse"]
except (OSError, KeyError):
    ate = None
first = e.get("time_to_first_pose_s")
print(f"{name}: status {e['status']}, {e['poses']} poses, coverage {e['coverage']:.3f}, "
      f"first pose after {first} s, ATE se3 RMSE {ate} m (bound {max_ate} m)")
ok = (e["status"] == "ok" and first is not None and first <= max_first
      and e["coverage"] >= min_cov and ate is not None and ate <= max_ate)
sys.exit(0 if ok else 1)
PY
}
fail=0
for r in "$rigs"/*/; do
  r=${r%/}
  name=$(basename "$r")
  bound=${max_ate_m[$name]:-}
  [ -n "$bound" ] || { echo "test_openvins_rigs: no bound for rig $name" >&2; fail=1; continue; }
  "$exe" simulate --rig "$r" --duration 20 --out "$tmp/seq_$name" >"$tmp/sim_$name.log" 2>&1 ||
    { echo "$name: simulate failed" >&2; tail -3 "$tmp/sim_$name.log" >&2; fail=1; continue; }
  check "$name" "$tmp/seq_$name" "$bound" || { echo "$name: FAILED" >&2; fail=1; }
done
# The control: tumvi's lenses taken for radial-tangential.
if [ -d "$tmp/seq_tumvi" ]; then
  cp -r "$tmp/seq_tumvi" "$tmp/seq_ctl"
  sed -i 's/^distortion_model: equidistant/distortion_model: radial-tangential/' \
    "$tmp/seq_ctl/mav0/cam0/sensor.yaml" "$tmp/seq_ctl/mav0/cam1/sensor.yaml"
  if check tumvi_as_radtan "$tmp/seq_ctl" "${max_ate_m[tumvi]}"; then
    echo "test_openvins_rigs: the control (tumvi's lens taken for radial-tangential) passed the bound" >&2
    fail=1
  else
    echo "tumvi_as_radtan: outside the bounds, as it must be"
  fi
fi
[ "$fail" -eq 0 ] && echo "test_openvins_rigs: passed"
exit "$fail"

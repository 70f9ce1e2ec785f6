#!/usr/bin/env bash
# The opt-in OpenVINS check (CTest entry `openvins`, label openvins; `make test-openvins
# OPENVINS_DIR=...`): OpenVINS, through estimators/openvins/openvins.json, on a 20 s rendered
# sequence with a fault plan (pixel noise, then 5x IMU noise) must initialize with its own
# initializer, write poses, and keep its ATE within the bound below.
#   tests/openvins/test_openvins.sh VIFAULT_EXE ESTIMATOR_JSON
set -euo pipefail
exe="$1"
est="$2"
# Measured: OpenVINS on this sequence and plan, ATE mean 0.110 m (0.111 m without the faults),
# first pose after 4.6 s, coverage 0.77; after SE(3) alignment its orientation stays about
# 8 degrees off for the whole run (docs/estimators.md). On the 60 s default it reaches 13 mm. The bounds leave room for other OpenVINS versions and compilers; a
# filter that diverges or never initializes fails them.
max_ate_m=0.25
max_first_pose_s=8.0
min_coverage=0.5
if [ ! -x "$(dirname "$est")/build/vifault_openvins" ]; then
  echo "test_openvins: $(dirname "$est")/build/vifault_openvins missing: run estimators/openvins/build.sh" >&2
  exit 1
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$exe" simulate --duration 20 --out "$tmp/seq" > /dev/null
cat > "$tmp/plan.json" <<'PLAN'
{"seed": 1, "faults": [
  {"id": "noise", "type": "camera_noise", "start": {"time_s": 8}, "duration": {"time_s": 2}, "sigma": 10},
  {"id": "imu5x", "type": "imu_noise", "start": {"time_s": 12}, "duration": {"samples": 200}, "factor": 5}]}
PLAN
rc=0
"$exe" run --estimator "$est" --in "$tmp/seq" --faults "$tmp/plan.json" --eval --out "$tmp/out" || rc=$?
[ -f "$tmp/out/estimator.json" ] || { echo "test_openvins: no estimator.json (exit $rc)" >&2; exit 1; }
/usr/bin/python3 - "$tmp/out" "$max_ate_m" "$max_first_pose_s" "$min_coverage" <<'PY'
import json, sys
out, max_ate, max_first, min_cov = sys.argv[1], *map(float, sys.argv[2:])
e = json.load(open(f"{out}/estimator.json"))
m = json.load(open(f"{out}/metrics.json"))
ate = m.get("ate", {}).get("se3", {}).get("translation_m", {}).get("mean")
print(f"openvins: status {e['status']}, {e['poses']} poses, coverage {e['coverage']:.3f}, "
      f"first pose after {e['time_to_first_pose_s']} s, ATE mean {ate} m, CPU {e['cpu_s']:.1f} s")
ok = (e["status"] == "ok" and e["time_to_first_pose_s"] is not None
      and e["time_to_first_pose_s"] <= max_first and e["coverage"] >= min_cov
      and ate is not None and ate <= max_ate)
if not ok:
    print(f"test_openvins: FAILED (bounds: ATE <= {max_ate} m, first pose <= {max_first} s, "
          f"coverage >= {min_cov})\n" + e.get("log_tail", ""), file=sys.stderr)
    sys.exit(1)
print("test_openvins: passed")
PY

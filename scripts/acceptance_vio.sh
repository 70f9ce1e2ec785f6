#!/usr/bin/env bash
# The 30-run accuracy protocol on simulated feature tracks: feature seeds 1-20 on
# the default sequence (one IMU noise realization, seed 42) plus seeds 1-10 that also draw
# their own IMU noise (VIFAULT_ACCEPTANCE_VARY_IMU=1). Each run is the 60 s xr_walk, 200 tracks,
# 1 px, start from truth, through tests/vio's "diag: acceptance" case.
#   scripts/acceptance_vio.sh [BUILD_DIR] [MSCKF_JSON] [FEATURES_JSON] [SET]
# e.g. scripts/acceptance_vio.sh build '{"max_clones": 20}'. SET "tuning" (default) is the 30
# runs above, on which the defaults were chosen; "holdout" is 30 runs never used for tuning:
# feature seeds 21-40 on the default sequence and seeds 11-20 with their own IMU noise.
# Prints one line per run (set, seed, ATE se3 mm, RPE 1 s mm, NEES pos, NEES ori, pass) and a
# summary: runs where every per-run limit holds (ATE < 10 mm, RPE < 5 mm, NEES pos and ori
# in 1.5..6), ATE mean / max, NEES means.
# Takes about 70 s on the 2-core machine.
set -euo pipefail
build=${1:-build}
msckf=${2:-"{}"}
features=${3:-"{}"}
set_name=${4:-tuning}
case "$set_name" in
  tuning) d0=1 o0=1 ;;
  holdout) d0=21 o0=11 ;;
  *) echo "acceptance_vio.sh: SET must be tuning or holdout, not '$set_name'" >&2; exit 2 ;;
esac
bin="$build/tests/vio/test_vio"
[ -x "$bin" ] || { echo "acceptance_vio.sh: $bin not found (build first: make build)" >&2; exit 2; }
run() {  # first_seed n_seeds vary_imu tag (test_vio exits 1 when a run misses a limit: counted below)
  { VIFAULT_ACCEPTANCE_FIRST_SEED=$1 VIFAULT_ACCEPTANCE_SEEDS=$2 \
    VIFAULT_ACCEPTANCE_VARY_IMU=$3 VIFAULT_ACCEPTANCE_MSCKF="$msckf" \
    VIFAULT_ACCEPTANCE_FEATURES="$features" "$bin" -tc="diag: acceptance*" 2>&1 || true; } |
    { grep "^acceptance: diag seed" || true; } | sed "s/^acceptance: diag //" |
    awk -v tag="$4" '{print tag, $2, $4, $6, $8, $10}'
}
out=$({ run "$d0" 20 0 default_imu; run "$o0" 10 1 own_imu; })
[ -n "$out" ] || { echo "acceptance_vio.sh: no results from $bin" >&2; exit 1; }
echo "$out" | awk -v s="$set_name" -v m="$msckf" -v f="$features" '
  { n++; ok = ($3 < 10 && $4 < 5 && $5 > 1.5 && $5 < 6 && $6 > 1.5 && $6 < 6);
    pass += ok; ate += $3; np += $5; no += $6; if ($3 > mx) mx = $3;
    printf "%-11s seed %2d  ATE %6.2f mm  RPE1s %5.2f mm  NEES pos %5.2f ori %5.2f  %s\n",
           $1, $2, $3, $4, $5, $6, ok ? "pass" : "FAIL" }
  END { printf "%s set, msckf %s features %s: %d of %d runs pass; ATE mean %.2f max %.2f mm; NEES mean pos %.2f ori %.2f\n",
               s, m, f, pass, n, ate / n, mx, np / n, no / n }'

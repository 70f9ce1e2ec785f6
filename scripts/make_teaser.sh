#!/usr/bin/env bash
# Makes docs/figures/teaser.png, the README's picture, with the project's own commands: the
# demo campaign (a 20 s rendered sequence of the industrial room, a 2.5 s camera blackout, the
# image frontend, static start), the teaching video of its blackout run, one frame of it (the
# left camera with its tracks) and, beside it, that run's error over time (errors.csv).
#   scripts/make_teaser.sh [BUILD_DIR] [OUT_PNG]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build=${1:-build}
png=${2:-$root/docs/figures/teaser.png}
vf="$build/app/vifault"
py=/usr/bin/python3
[ -x "$py" ] || py=python3
[ -x "$vf" ] || { echo "make_teaser.sh: $vf not found (build first: make build)" >&2; exit 2; }
command -v ffmpeg >/dev/null || { echo "make_teaser.sh: ffmpeg not found" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
run_id="camera_drop/50 frames at 8 s"
"$vf" campaign "$root/campaigns/demo_video.json" --out "$work/c" >"$work/campaign.log" 2>&1
"$vf" demo --campaign "$work/c" --run "$run_id" --out "$work/demo.mp4" >"$work/demo.log" 2>&1
# A frame before the blackout (the video starts 3 s into the sequence: t = 6.5 s).
ffmpeg -loglevel error -ss 3.5 -i "$work/demo.mp4" -frames:v 1 "$work/frame.png"
errors=$(find "$work/c/runs" -path "*camera_drop*" -name errors.csv | head -1)
[ -n "$errors" ] || { echo "make_teaser.sh: no errors.csv for $run_id" >&2; exit 1; }
"$py" - "$work/frame.png" "$errors" "$png" <<'PY'
import csv, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.image as mpimg
import matplotlib.pyplot as plt
frame, errors, out = sys.argv[1:]
rows = list(csv.DictReader(open(errors)))
t = [float(r["t_s"]) for r in rows if r["finite"] == "1"]
e = [100.0 * float(r["se3_translation_m"]) for r in rows if r["finite"] == "1"]
fig, (a, b) = plt.subplots(1, 2, figsize=(12, 3.6), gridspec_kw={"width_ratios": [1.6, 1]})
a.imshow(mpimg.imread(frame))
a.set_axis_off()
a.set_title("rendered industrial room, tracks and trajectory (vifault demo)", fontsize=9)
b.plot(t, e, lw=1.2, color="#1f77b4")
b.axvspan(8.0, 10.5, color="#d62728", alpha=0.15, label="camera blackout, 50 frames")
b.set_xlabel("time [s]")
b.set_ylabel("position error [cm]")
b.set_title("error against the exact ground truth", fontsize=9)
b.grid(True, alpha=0.3)
b.legend(fontsize=8)
fig.tight_layout()
fig.savefig(out, dpi=110)
PY
echo "make_teaser.sh: wrote $png"

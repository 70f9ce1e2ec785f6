#!/usr/bin/env python3
"""Table of the initialization study (scripts/init_study.sh): per case, the speed and rate at
the first frame, the time from the first frame to the first pose with --init auto, how it
started (static, still: rest seen by the cameras, dynamic), the accelerometer's std over the
first second, and the ATE (SE(3)-aligned rmse) of --init auto and --init truth.
    init_study.py CASES.txt OUT.json"""
import csv
import json
import math
import os
import sys


def first_pose(run_dir):
    """(seconds from the first frame to the first pose, health flags there) or (None, None)."""
    t0 = None
    with open(os.path.join(run_dir, "health.csv")) as f:
        for row in csv.reader(f):
            if not row or row[0].startswith("#"):
                continue
            t = int(row[0])
            t0 = t if t0 is None else t0
            if row[2] not in ("uninitialized", "reinitializing", "rejected"):
                return (t - t0) * 1e-9, int(row[3])
    return None, None


def ate(run_dir):
    try:
        with open(os.path.join(run_dir, "metrics.json")) as f:
            m = json.load(f)
        return m["ate"]["se3"]["translation_m"]["rmse"]
    except (OSError, KeyError, ValueError):
        return None


def start_motion(seq_dir):
    gt = os.path.join(seq_dir, "mav0", "state_groundtruth_estimate0", "data.csv")
    imu = os.path.join(seq_dir, "mav0", "imu0", "data.csv")
    with open(gt) as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    v = math.sqrt(sum(float(x) ** 2 for x in rows[0][8:11]))
    with open(imu) as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    w = math.sqrt(sum(float(x) ** 2 for x in rows[0][1:4]))
    return v, w


def rest_accel_std(seq_dir):
    """The accelerometer's std over the first second (RMS over the axes) [m/s^2]: at rest, the
    white noise (the rig's model: 0.028) plus anything the trajectory fit or an IMU vibration
    adds."""
    with open(os.path.join(seq_dir, "mav0", "imu0", "data.csv")) as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    t0 = int(rows[0][0])
    a = [[float(x) for x in r[4:7]] for r in rows if int(r[0]) - t0 < 1e9]
    var = 0.0
    for k in range(3):
        m = sum(x[k] for x in a) / len(a)
        var += sum((x[k] - m) ** 2 for x in a) / (len(a) - 1)
    return math.sqrt(var / 3)


def main():
    cases, out = sys.argv[1], sys.argv[2]
    table = []
    with open(cases) as f:
        for line in f:
            d, name = line.rstrip("\n").split("\t")
            v, w = start_motion(os.path.join(d, "seq"))
            t_first, flags = first_pose(os.path.join(d, "auto"))
            a_auto, a_truth = ate(os.path.join(d, "auto")), ate(os.path.join(d, "truth"))
            how = (None if flags is None else "dynamic" if flags & 4096 else
                   "still" if flags & 65536 else "static")
            sd = rest_accel_std(os.path.join(d, "seq"))
            table.append({"case": name, "speed_m_s": v, "rate_rad_s": w, "init": how,
                          "time_to_first_pose_s": t_first, "ate_auto_m": a_auto,
                          "ate_truth_m": a_truth, "accel_std_first_s_m_s2": sd,
                          "ratio": a_auto / a_truth if a_auto and a_truth else None})
    with open(out, "w") as f:
        json.dump({"schema": "vifault.init_study/1", "cases": table}, f, indent=1)
        f.write("\n")

    def fmt(x, scale=1.0, nd=1):
        return "-" if x is None else f"{x * scale:.{nd}f}"

    print("| case | speed at start [m/s] | rate [rad/s] | accel std, 1st s [m/s^2] | started | "
          "first pose [s] | ATE auto [mm] | ATE truth [mm] | ratio |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in table:
        print(f"| {r['case']} | {fmt(r['speed_m_s'], nd=2)} | {fmt(r['rate_rad_s'], nd=2)} | "
              f"{fmt(r['accel_std_first_s_m_s2'], nd=3)} | "
              f"{r['init'] or 'never'} | {fmt(r['time_to_first_pose_s'], nd=2)} | "
              f"{fmt(r['ate_auto_m'], 1e3)} | {fmt(r['ate_truth_m'], 1e3)} | "
              f"{fmt(r['ratio'], nd=2)} |")


if __name__ == "__main__":
    main()

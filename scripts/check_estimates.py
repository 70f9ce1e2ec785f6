#!/usr/bin/env python3
"""Checks every run of a campaign folder: estimate.csv has one row per nominal camera frame (as
many as the baseline) and a finite pose (position and quaternion) on every row.
    /usr/bin/python3 scripts/check_estimates.py DIR
Prints one line per run and a summary; exit 0 when every run passes, 1 otherwise, 2 on bad input."""
import math
import os
import sys


def check(path):
    rows = finite = initialized = 0
    with open(path) as f:
        header = f.readline().lstrip("#").strip().split(",")
        cols = [header.index(c) for c in ("px", "py", "pz", "qw", "qx", "qy", "qz")]
        ini = header.index("initialized")
        for line in f:
            v = line.strip().split(",")
            if len(v) != len(header):
                continue
            rows += 1
            initialized += v[ini] == "1"
            try:
                finite += all(math.isfinite(float(v[c])) for c in cols)
            except ValueError:
                pass
    return rows, finite, initialized


def main():
    if len(sys.argv) != 2 or not os.path.isdir(os.path.join(sys.argv[1], "runs")):
        print("usage: check_estimates.py CAMPAIGN_DIR (a folder with runs/)", file=sys.stderr)
        return 2
    runs = os.path.join(sys.argv[1], "runs")
    names = sorted(os.listdir(runs))
    if "baseline" not in names:
        print(f"check_estimates: {runs}: no baseline run", file=sys.stderr)
        return 2
    frames = check(os.path.join(runs, "baseline", "estimate.csv"))[0]
    bad = 0
    print(f"{'run':40s} {'rows':>6s} {'finite':>6s} {'init':>6s}  result")
    for n in names:
        p = os.path.join(runs, n, "estimate.csv")
        if not os.path.exists(p):
            print(f"{n:40s} {'-':>6s} {'-':>6s} {'-':>6s}  MISSING estimate.csv")
            bad += 1
            continue
        rows, finite, ini = check(p)
        ok = rows == frames and finite == rows
        bad += not ok
        print(f"{n:40s} {rows:6d} {finite:6d} {ini:6d}  {'ok' if ok else 'FAILED'}")
    print(f"check_estimates: {len(names) - bad} of {len(names)} runs have a finite pose at all {frames} frames")
    return 0 if bad == 0 else 1


if __name__ == "__main__":
    sys.exit(main())

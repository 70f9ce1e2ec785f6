#!/usr/bin/env python3
"""Scaling figure from bench_pipeline's JSON: cost against sequence length and feature count.
Usage: bench_figure.py BENCH.json OUT.png"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

j = json.load(open(sys.argv[1]))
sc = j["scaling"]
fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
L = sc["length"]
d = [e["duration_s"] for e in L]
a.plot(d, [e["sim_cpu_ms"] for e in L], "o-", label="IMU + ground truth synthesis [ms]")
a.plot(d, [e["backend_total_cpu_ms"] for e in L], "s-", label="backend, whole sequence [ms]")
a.set_xlabel("sequence length [s]")
a.set_ylabel("CPU time [ms]")
a.set_xscale("log")
a.set_yscale("log")
a.grid(True, which="both", alpha=0.3)
a.legend(fontsize=8)
a.set_title("cost vs sequence length (linear = slope 1)")
F = sc["features"]
n = [e["features"] for e in F]
b.plot(n, [e["frontend_median_ms"] for e in F], "o-", label="frontend per stereo frame (median)")
b.plot(n, [e["backend_median_ms"] for e in F], "s-", label="backend per update (median)")
b.set_xlabel("features per frame")
b.set_ylabel("CPU time [ms]")
b.grid(True, alpha=0.3)
b.legend(fontsize=8)
b.set_title("cost vs feature count")
fig.suptitle(f"vifault bench ({j['machine'].get('cpu', '')}, commit {j['machine'].get('commit', '')})", fontsize=9)
fig.tight_layout()
fig.savefig(sys.argv[2], dpi=100)
print(sys.argv[2])

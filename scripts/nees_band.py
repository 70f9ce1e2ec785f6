#!/usr/bin/env python3
"""How often does a *perfectly consistent* estimator meet a per-run NEES band of 1.5-6?

Model: the 3-D position error of one 60 s run (1200 frames at 20 Hz) is a random walk (the
drift of an unobservable global position) plus white noise; the estimator reports exactly the
variance of that error at every frame, so the NEES at any one frame is chi-square with 3 dof
and its mean over many runs is 3. The band 1.5 < mean-over-the-run < 6 is then met by only
part of the runs, because the time average of a random walk's NEES has few independent
samples. Prints, for a few white/random-walk mixes, the spread of the run averages and the
chance that one run, and all of 10 runs, fall inside the band.
    /usr/bin/python3 scripts/nees_band.py [RUNS]
"""
import sys

import numpy as np

runs = int(sys.argv[1]) if len(sys.argv) > 1 else 4000
frames, lo, hi = 1200, 1.5, 6.0
rng = np.random.default_rng(1)
print(f"{runs} runs of {frames} frames; band {lo} < average NEES < {hi}")
for white in (0.0, 0.1, 0.25, 0.5):  # white-noise variance / final random-walk variance
    q = 1.0 / frames
    walk = np.cumsum(rng.standard_normal((runs, frames, 3)) * np.sqrt(q), axis=1)
    err = walk + rng.standard_normal((runs, frames, 3)) * np.sqrt(white)
    var = np.arange(1, frames + 1) * q + white
    nees = (err**2 / var[None, :, None]).sum(axis=2).mean(axis=1)
    p = np.mean((nees > lo) & (nees < hi))
    print(f"white/walk {white:4.2f}: mean {nees.mean():.2f}, 5-95 % {np.percentile(nees, 5):.2f}-"
          f"{np.percentile(nees, 95):.2f}, one run in band {p:.3f}, 10 of 10 {p**10:.3f}")

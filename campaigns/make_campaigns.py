#!/usr/bin/env python3
"""Writes campaigns/paper_table1*.json and the other campaigns here (run once; the JSON is committed).

Every row of the paper's Table 1 (data/paper/table1.json) becomes a family of runs here,
with the choices the paper leaves open written into the file's "choices"."""
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def fault(id_, type_, start, duration, **kw):
    f = {"id": id_, "type": type_, "start": start, "duration": duration}
    f.update(kw)
    return f


def paper_families(imu_readings=("imu_noise", "imu_scale")):
    fams = []
    fams.append({"family": "timing_camera_drop", "paper_family": "timing_camera_drop",
                 "runs": [{"label": f"start {s} s", "params": {"start_frame": f, "start_s": s},
                           "faults": [fault("blackout", "camera_drop", {"frame": f}, {"frames": 50})]}
                          for f, s in [(100, 5), (600, 30), (1000, 50)]]})
    for reading in imu_readings:
        fams.append({"family": f"timing_{reading}", "paper_family": "timing_imu_noise",
                     "stochastic": reading == "imu_noise",
                     "runs": [{"label": f"start {s} s", "params": {"start_sample": n, "start_s": s, "factor": 5},
                               "faults": [fault("imu5x", reading, {"sample": n}, {"samples": 200}, factor=5)]}
                              for n, s in [(1000, 5), (6000, 30), (10000, 50)]]})
    fams.append({"family": "duration_camera_drop", "paper_family": "duration_camera_drop",
                 "runs": [{"label": f"{n} frames", "params": {"frames": n, "duration_s": n / 20},
                           "faults": [fault("blackout", "camera_drop", {"time_s": 25}, {"frames": n})]}
                          for n in [5, 10, 20, 50, 100, 200]]})
    fams.append({"family": "duration_imu_dropout", "paper_family": "duration_imu_dropout",
                 "runs": [{"label": f"{n} samples", "params": {"samples": n, "duration_s": n / 200},
                           "faults": [fault("dropout", "imu_dropout", {"time_s": 25}, {"samples": n})]}
                          for n in [50, 100, 200, 400, 800]]})
    fams.append({"family": "random_camera_drop", "paper_family": "random_camera_drop", "stochastic": True,
                 "runs": [{"label": f"p {p:.2f}", "params": {"probability": p},
                           "faults": [fault("random_drop", "camera_random_drop", {"frame": 0}, "end",
                                            probability=p)]}
                          for p in [0.1, 0.2, 0.3, 0.5]]})
    for reading in imu_readings:
        fams.append({"family": f"severity_{reading}", "paper_family": "severity_imu_noise",
                     "stochastic": reading == "imu_noise",
                     "runs": [{"label": f"factor {k}", "params": {"factor": k},
                               "faults": [fault("imu_amp", reading, {"time_s": 25}, {"samples": 200}, factor=k)]}
                              for k in [2, 5, 10]]})
    # A gyro ramp from the first sample never looks like rest: a rest start never comes, so
    # this family starts from the ground truth (against a baseline started the same way).
    fams.append({"family": "imu_bias_drift", "paper_family": "imu_bias_drift", "init": "truth",
                 "runs": [{"label": f"rate {r}", "params": {"rate_rad_s2": r},
                           "faults": [fault("drift", "imu_bias_drift", {"sample": 0}, "end", gyro_rate=r)]}
                          for r in [0.01, 0.05, 0.1]]})
    fams.append({"family": "camera_noise", "paper_family": "camera_noise", "stochastic": True,
                 "runs": [{"label": f"sigma {s}", "params": {"sigma_grey": s},
                           "faults": [fault("pixel_noise", "camera_noise", {"frame": 0}, "end", sigma=s)]}
                          for s in [10, 30, 50]]})
    drop = fault("random_drop", "camera_random_drop", {"frame": 0}, "end", probability=0.1)
    imu = fault("imu5x", "imu_noise", {"time_s": 25}, {"samples": 200}, factor=5)
    fams.append({"family": "combined", "paper_family": "combined", "stochastic": True,
                 "runs": [{"label": "camera_only", "params": {"case": "camera_only"}, "faults": [drop]},
                          {"label": "imu_only", "params": {"case": "imu_only"}, "faults": [imu]},
                          {"label": "both", "params": {"case": "both"}, "faults": [drop, imu]}]})
    return fams


CHOICES = {
    "sequence": "The paper ran EuRoC V1_01 (first 60 s); this campaign simulates the default 60 s "
                "xr_walk headset sequence in the industrial room (exact truth). "
                "paper_table1_v101.json replays the V1_01 trajectory instead.",
    "imu_noise_reading": "'IMU noise amplification' is run twice: imu_noise (extra white noise, total "
                         "std = factor x nominal) and imu_scale (measurements multiplied by factor).",
    "timing_imu_noise": "200 samples (1 s) at 5x, starting at samples 1000/6000/10000 (5/30/50 s).",
    "severity_imu_noise_duration": "not stated in the paper; we use 200 samples (1 s) from t = 25 s, "
                                   "the same window as the timing family.",
    "camera_noise_window": "throughout the sequence (Table 1: 'throughout'), both cameras, "
                           "independent noise per camera.",
    "random_camera_drop": "throughout, both cameras drop together; repeated over the campaign seeds.",
    "imu_bias_drift": "gyro bias ramp rate * (t - t_start) on all three gyro axes from sample 0. "
                      "The family starts from the ground truth (init truth): a drifting gyro never "
                      "looks like rest, so a rest start never comes; its runs are scored against a "
                      "baseline started the same way.",
    "combined": "10% random camera drop throughout plus 5x imu_noise for 200 samples from 25 s.",
    "reference": "every run is scored against the exact ground truth and against the fault-free "
                 "baseline run of the same pipeline (the paper's reference).",
    "rpe_interval": "the paper does not state its RPE interval; we use 1 s.",
    "stochastic_repeats": "stochastic families are repeated over 'seeds'; the report gives the "
                          "median and the spread.",
}


def write(name, spec):
    with open(os.path.join(HERE, name), "w") as f:
        json.dump(spec, f, indent=2)
        f.write("\n")


base = {
    "description": "The paper's Table 1 (Saha and Absur), every row, on the default simulated sequence.",
    "sequence": {"simulate": {}},
    "frontend": "images",
    "init": "static",
    "metrics": {"align": "se3", "rpe_delta": "1s"},
    "seeds": [1, 2, 3],
    "choices": CHOICES,
}
write("paper_table1.json", dict({"name": "paper_table1"}, **base, families=paper_families()))
# Both estimators on the same rendered sequence and faults: our MSCKF (in process, static
# start) and OpenVINS (estimators/openvins, built by its build.sh), one seed per stochastic run.
ov = dict(base)
ov["description"] = ("The paper's Table 1 on the default rendered sequence with our MSCKF and "
                     "with OpenVINS (the paper's estimator), side by side.")
ov["estimators"] = ["internal", "openvins"]
ov["seeds"] = [1]
write("paper_table1_openvins.json", dict({"name": "paper_table1_openvins"}, **ov,
                                         families=paper_families()))
v101 = dict(base)
v101["description"] = ("The paper's Table 1 on the EuRoC V1_01 trajectory replayed in the simulated "
                       "room (data/trajectories).")
v101["sequence"] = {"simulate": {"trajectory": {"type": "file",
                                                "file": "../data/trajectories/euroc_V1_01_easy_gt.csv"}}}
write("paper_table1_v101.json", dict({"name": "paper_table1_v101"}, **v101, families=paper_families()))

quick = {
    "name": "quick",
    "description": "A quick look: one run per fault kind on a 20 s sequence, simulated feature tracks.",
    "sequence": {"simulate": {"duration_s": 20}},
    "frontend": "simulated",
    "init": "static",
    "metrics": {"align": "se3", "rpe_delta": "1s"},
    "seeds": [1],
    "choices": {"note": "short sequence and simulated tracks so it finishes in seconds"},
    "families": [
        {"family": "camera_drop", "runs": [{"label": "50 frames at 8 s", "params": {"frames": 50},
                                            "faults": [fault("blackout", "camera_drop", {"time_s": 8}, {"frames": 50})]}]},
        {"family": "imu_dropout", "runs": [{"label": "200 samples at 8 s", "params": {"samples": 200},
                                            "faults": [fault("dropout", "imu_dropout", {"time_s": 8}, {"samples": 200})]}]},
        {"family": "imu_noise", "stochastic": True,
         "runs": [{"label": "5x at 8 s", "params": {"factor": 5},
                   "faults": [fault("imu5x", "imu_noise", {"time_s": 8}, {"samples": 200}, factor=5)]}]},
        {"family": "imu_bias_drift", "runs": [{"label": "0.01", "params": {"rate_rad_s2": 0.01},
                                               "faults": [fault("drift", "imu_bias_drift", {"sample": 0}, "end", gyro_rate=0.01)]}]},
    ],
}
write("quick.json", quick)

tracks = dict(base)
tracks["description"] = ("The paper's Table 1 on the default sequence with feature tracks simulated from "
                         "the ground truth (no images, 1 px noise): the backend under every fault in a few "
                         "minutes. Pixel faults (camera_noise) cannot act on simulated tracks and are logged "
                         "as no-ops here; use paper_table1.json (the image frontend) for them.")
tracks["frontend"] = "simulated"
write("paper_table1_tracks.json", dict({"name": "paper_table1_tracks"}, **tracks, families=paper_families()))
# The same with our filter's fault mitigation off and on (vifault run --resilience): every run
# twice, each pass against its own baseline; twice the runtime of paper_table1_tracks.json.
tracks_res = dict(tracks)
tracks_res["description"] = ("paper_table1_tracks.json (the paper's Table 1 on simulated feature tracks) "
                             "run twice, with our MSCKF's fault mitigation off and on, each pass against "
                             "its own fault-free baseline.")
tracks_res["resilience"] = ["off", "on"]
write("paper_table1_tracks_resilience.json", dict({"name": "paper_table1_tracks_resilience"}, **tracks_res,
                                                  families=paper_families()))

video = {
    "name": "demo_video",
    "description": "A 20 s rendered sequence with a 2.5 s camera blackout, for the teaching video (vifault demo).",
    "sequence": {"simulate": {"duration_s": 20}},
    "frontend": "images",
    "init": "static",
    "metrics": {"align": "se3", "rpe_delta": "1s"},
    "seeds": [1],
    "choices": {"note": "short rendered sequence so the video's campaign takes a few minutes"},
    "families": [
        {"family": "camera_drop", "runs": [{"label": "50 frames at 8 s", "params": {"frames": 50},
                                            "faults": [fault("blackout", "camera_drop", {"time_s": 8}, {"frames": 50})]}]},
        {"family": "camera_noise", "runs": [{"label": "sigma 30 at 12 s", "params": {"sigma_grey": 30},
                                             "faults": [fault("pixel_noise", "camera_noise", {"time_s": 12}, {"time_s": 4}, sigma=30)]}]},
    ],
}
write("demo_video.json", video)

# Every fault type of plans/<type>.json on the default rendered sequence, at the example plan's
# severity (the paper's Table 1 values where the paper has the fault) and at twice it (the
# check: every run completes with a finite pose at every nominal camera time).
DOUBLE = {"factor", "probability", "sigma", "sigma_s", "offset_s", "length_px", "radius_px",
          "fraction", "lag_frames", "gyro_rate", "accel_rate", "gyro_offset", "accel_offset",
          "gyro_magnitude", "accel_magnitude", "offset"}
HALVE = {"gyro_limit", "accel_limit"}            # a lower saturation limit is the harsher one
DURATION_ONLY = {"camera_drop", "camera_freeze", "imu_dropout", "imu_freeze"}  # severity = length


def twice(f):
    g = dict(f)
    for k, v in f.items():
        if k in DOUBLE:
            g[k] = [2 * x for x in v] if isinstance(v, list) else 2 * v
            if k == "probability":
                g[k] = min(1.0, g[k])
            if k == "fraction":
                g[k] = min(0.9, g[k])
        elif k in HALVE:
            g[k] = v / 2
        elif k == "gain":
            g[k] = 1 + 2 * (v - 1)
    if f["type"] in DURATION_ONLY and isinstance(f["duration"], dict):
        g["duration"] = {u: 2 * n for u, n in f["duration"].items()}
    return g


PLANS = os.path.join(HERE, "..", "plans")
fams = []
for name in sorted(os.listdir(PLANS)):
    if not name.endswith(".json") or name.startswith("example"):
        continue
    with open(os.path.join(PLANS, name)) as fh:
        plan = json.load(fh)
    t = name[:-5]
    fams.append({"family": t, "runs": [
        {"label": "x1", "params": {"severity": 1}, "faults": plan["faults"]},
        {"label": "x2", "params": {"severity": 2}, "faults": [twice(f) for f in plan["faults"]]}]})
write("all_faults.json", {
    "name": "all_faults",
    "description": "Every fault type (plans/<type>.json) at its example severity and at twice it, on "
                   "the default rendered 60 s sequence through the image frontend, started from truth.",
    "sequence": {"simulate": {}},
    "frontend": "images",
    "init": "truth",
    "metrics": {"align": "se3", "rpe_delta": "1s"},
    "seeds": [1],
    "choices": {"x1": "the example plan's severity, the paper's Table 1 value where the paper has the fault",
                "x2": "magnitudes doubled (probabilities capped at 1, occluded fraction at 0.9), saturation "
                      "limits halved, exposure gain 1 + 2 (gain - 1); for drop / freeze / dropout faults, "
                      "whose severity is their length, the window doubled"},
    "families": fams,
})

# Random fault studies (the key `random`, docs/campaigns.md): plans drawn over every fault type
# with draw ranges, protected and unprotected. random_tracks.json: 40 plans on a 20 s sequence
# with simulated tracks (minutes); random_images.json: 200 plans on the rendered 60 s default.
random_base = {
    "metrics": {"align": "se3", "rpe_delta": "1s"},
    "init": "auto",
    "resilience": ["off", "on"],
}
write("random_tracks.json", dict({
    "name": "random_tracks",
    "description": "40 fault plans drawn at random (one or two faults each) on a 20 s walk with simulated "
                   "feature tracks, our MSCKF started by itself (init auto) with the fault mitigation off "
                   "and on. Every IMU type and the camera types that act on tracks (drops and time stamps; "
                   "pixel faults are logged only there).",
    "sequence": {"simulate": {"duration_s": 20}},
    "frontend": "simulated",
    "random": {"count": 40, "seed": 1,
               "types": ["imu_dropout", "imu_freeze", "imu_noise", "imu_scale", "imu_spike",
                         "imu_bias_drift", "imu_saturation", "imu_jitter", "camera_drop",
                         "camera_random_drop", "camera_jitter", "camera_time_offset"]}}, **random_base))
write("random_images.json", dict({
    "name": "random_images",
    "description": "200 fault plans drawn at random (one or two faults each, every fault type with draw "
                   "ranges) on the rendered 60 s default through the image frontend, our MSCKF started by "
                   "itself (init auto) with the fault mitigation off and on.",
    "sequence": {"simulate": {}},
    "frontend": "images",
    "random": {"count": 200, "seed": 1}}, **random_base))

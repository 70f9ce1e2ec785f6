#!/usr/bin/env python3
"""Writes docs/results.md (to stdout) from the JSON that scripts/results.sh collected in OUT:
bench.json (bench_pipeline), acceptance_tracks.json and acceptance_rendered.json (the CI
acceptance protocols of tests/vio), paper_tracks/ and paper_images/ (campaigns with their
report/summary.json) and durations.txt. Usage: results.py OUT
"""
import csv
import glob
import json
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def load(path):
    with open(path) as f:
        return json.load(f)


def mm(v):
    return f"{1e3 * v:.2f}"


def length(v):
    if v is None:
        return "-"
    if abs(v) < 1.0:
        return f"{100 * v:.2f} cm"
    return f"{v:.1f} m"


def commit():
    try:
        return subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"], check=True,
                              capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def durations(out):
    d = {}
    path = os.path.join(out, "durations.txt")
    if os.path.exists(path):
        for line in open(path):
            name, sec = line.split()
            d[name] = int(sec)
    return d


def minutes(sec):
    return f"{sec // 60} min {sec % 60:02d} s" if sec >= 60 else f"{sec} s"


def tracks_section(a):
    p, b = a["protocol"], a["bounds"]
    d, over, under = a["default"], a["told_0.6px"], a["told_1.6px"]
    ates = [r["ate_m"] for r in d["runs"]]
    rpes = [r["rpe1s_m"] for r in d["runs"]]
    lines = [
        "## Accuracy on simulated feature tracks",
        f"{p['runs']} independent runs (seeds {p['first_seed']}-{p['first_seed'] + p['runs'] - 1}, "
        f"each with its own IMU noise and 1 px tracks) of the default {p['duration_s']:.0f} s "
        "`xr_walk`, start from truth, default filter; the CTest entry `vio.acceptance_tracks`:",
        "`build/tests/vio/test_vio -tc=\"slow: acceptance on simulated*\"`",
        "",
        "| figure | measured | bound in the test |",
        "|---|---|---|",
        f"| ATE se3 mean / max over the runs [mm] | {mm(d['ate_mean_m'])} / {mm(d['ate_max_m'])} "
        f"(min {mm(min(ates))}) | < {mm(b['ate_mean_m'])} / < {mm(b['ate_max_m'])} |",
        f"| RPE 1 s, every run [mm] | {mm(min(rpes))}-{mm(max(rpes))} | < {mm(b['rpe1s_max_m'])} |",
        f"| NEES position, mean over runs (ideal 3) | {d['nees_position_mean']:.2f} | "
        f"{b['nees_position'][0]:.2f}-{b['nees_position'][1]:.2f} |",
        f"| NEES orientation, mean over runs (ideal 3) | {d['nees_orientation_mean']:.2f} | "
        f"{b['nees_orientation'][0]:.2f}-{b['nees_orientation'][1]:.2f} |",
        f"| control, filter told 0.6 px: NEES position / ATE mean | "
        f"{over['nees_position_mean']:.2f} / {mm(over['ate_mean_m'])} mm | outside the band |",
        f"| control, filter told 1.6 px: NEES position / ATE mean | "
        f"{under['nees_position_mean']:.2f} / {mm(under['ate_mean_m'])} mm | outside the band |",
        "",
    ]
    return lines


def rendered_section(a):
    runs = a["runs"]
    ates = [r["ate_m"] for r in runs]
    lines = [
        "## Accuracy on rendered images",
        f"The industrial room rendered by the OSMesa renderer (MSAA 4, sensor noise), a "
        f"{a['duration_s']:.0f} s `xr_walk` with 3 s of rest first, the image frontend, "
        f"{a['init']} initialization; the CTest entry `vio.acceptance_rendered` runs seed 1:",
        "`VIFAULT_RENDERED_SEEDS=" + ",".join(str(r["seed"]) for r in runs) +
        " build/tests/vio/test_vio -tc=\"slow: acceptance on rendered*\"`",
        "",
        "| seed | ATE se3 [mm] | RPE 1 s [mm] | initialized frames | vision off: ATE [m] |",
        "|---|---|---|---|---|",
    ]
    for r in runs:
        lines.append(f"| {r['seed']} | {mm(r['ate_m'])} | {mm(r['rpe1s_m'])} | "
                     f"{r['initialized_frames']} of {r['frames']} | {r['vision_off_ate_m']:.2f} |")
    lines += [
        "",
        f"Mean ATE {mm(statistics.mean(ates))} mm; bounds in the test: ATE < "
        f"{mm(a['bounds']['ate_m'])} mm, RPE 1 s < {mm(a['bounds']['rpe1s_m'])} mm, and the "
        "vision-off control above both.",
        "",
    ]
    return lines


def bench_section(b):
    m = b["machine"]
    lines = [
        "## Per-stage timings",
        f"`build/bench/bench_pipeline --out bench.json` on {m.get('cpu', '?')} ({m.get('cores', '?')} "
        f"cores), {m.get('compiler', '?')}, {m.get('build_type', '?')}; CPU time of the calling "
        "thread (render stages: wall time, llvmpipe threads):",
        "",
        "| stage | per | median [ms] | p90 | p99 | max | real-time factor |",
        "|---|---|---|---|---|---|---|",
    ]
    for s in b["stages"]:
        c = s["cpu_ms"]
        rtf = s.get("real_time_factor")
        lines.append(f"| {s['stage']} | {s['unit']} | {c['median']:.3g} | {c['p90']:.3g} | "
                     f"{c['p99']:.3g} | {c['max']:.3g} | {'' if rtf is None else f'{rtf:.2g}x'} |")
    lines.append("")
    return lines


def start_note(pairs):
    """'Started from the truth: F (...)' for the families whose runs started otherwise than
    most (campaign key families[].init); '' when every run started the same way."""
    starts = [i for _, i in pairs if i]
    if not starts:
        return ""
    main = max(set(starts), key=starts.count)
    other = {}
    for fam, i in pairs:
        if i and i != main and fam != "baseline":
            other.setdefault(i, []).append(fam)
    if not other:
        return ""
    parts = [f"{', '.join(dict.fromkeys(f))} started `{i}`" for i, f in sorted(other.items())]
    return (" " + "; ".join(parts) + f", against a baseline started the same way (the rest `{main}`; "
            "the campaign's `choices` say why).")


def paper_section(name, camp_dir, cmd, dur):
    summary = os.path.join(camp_dir, "report", "summary.json")
    if not os.path.exists(summary):
        return []
    s = load(summary)
    lines = [
        f"## The paper's Table 1, {name}",
        f"`{cmd}` then `vifault report OUT`" + (f" ({minutes(dur)} for the campaign)" if dur else "") +
        ". ATE of each faulted run against the fault-free baseline (median over seeds where "
        "stochastic), beside the paper's (OpenVINS on EuRoC V1_01)." +
        start_note([(r["family"], r.get("init")) for r in s["families"]]),
        "",
        "| family | run | vifault | paper |",
        "|---|---|---|---|",
    ]
    for r in s["families"]:
        lines.append(f"| {r['family']} | {r['label']} | {length(r['ate_vs_baseline_m'])} | "
                     f"{length(r['paper_ate_m'])} |")
    lines += ["", "The paper's findings on this data:", ""]
    for f in s["findings"]:
        lines.append(f"- **{f['verdict']}**: {f['finding']} ({f['why']})")
    lines.append("")
    return lines



def mitigation_section(camp_dir, cmd, dur):
    """Table 1 with the fault monitors' mitigation off and on, and the detections scored."""
    path = os.path.join(camp_dir, "results.csv")
    if not os.path.exists(path):
        return []
    rows = list(csv.DictReader(open(path)))
    order, ate = [], {}
    for r in rows:
        key = (r["family"], r["label"])
        if key not in order:
            order.append(key)
        v = r.get("ate_vs_baseline_m", "")
        if v not in ("", "nan"):
            ate.setdefault((key, r["resilience"]), []).append(float(v))
    lines = [
        "## Fault monitors and mitigation, Table 1 on simulated tracks",
        f"`{cmd}` ({minutes(dur) if dur else 'time not recorded'}). ATE against the fault-free "
        "baseline of the same setting (median over seeds; `-` = no pose)." +
        start_note([(r["family"], r.get("init")) for r in rows]),
        "",
        "| family | run | mitigation off | on |",
        "|---|---|---|---|",
    ]
    for key in order:
        cells = []
        for res in ("off", "on"):
            v = ate.get((key, res))
            cells.append(length(statistics.median(v)) if v else "-")
        lines.append(f"| {key[0]} | {key[1]} | {cells[0]} | {cells[1]} |")
    # Detections of the runs with mitigation on (the monitors run the same either way).
    by_type, fa, fa_min = {}, 0, 0.0
    for m in sorted(glob.glob(os.path.join(camp_dir, "runs", "*", "metrics.json"))):
        run = os.path.basename(os.path.dirname(m))
        if not run.startswith("resilience-on"):
            continue
        det = load(m).get("detection")
        if not det:
            continue
        fa += det["false_alarms"]["count"]
        fa_min += det.get("fault_free_s", 0.0) / 60.0
        for t, g in det["by_type"].items():
            a = by_type.setdefault(t, [0, 0, [], []])
            a[0] += g["windows"]
            a[1] += g["detected"]
            for w in det["windows"]:
                if w["type"] == t and w["detected"]:
                    a[2].append(w["latency_ms"])
                    a[3].append(1.0 if w["kind_correct"] else 0.0)
    if by_type:
        lines += ["", "Detections (docs/metrics.md), mitigation on, every faulted run and seed:", "",
                  "| fault type | windows | detected | median latency | kind right |",
                  "|---|---|---|---|---|"]
        for t, (w, d, lat, kind) in sorted(by_type.items()):
            med = f"{statistics.median(lat):.0f} ms" if lat else "-"
            kr = f"{100 * sum(kind) / len(kind):.0f} %" if kind else "-"
            lines.append(f"| {t} | {w} | {d} | {med} | {kr} |")
        lines += ["", f"False alarms: {fa} intervals in {fa_min:.1f} fault-free minutes.", ""]
    return lines

def init_section(path, dur):
    """The initialization study (scripts/init_study.sh): auto against truth per sequence."""
    if not os.path.exists(path):
        return []
    cases = load(path)["cases"]
    lines = ["## Initialization at rest and in motion", "",
             "`scripts/init_study.sh BUILD OUT` (rendered 20 s sequences through the KLT "
             "frontend, `vifault run --init auto` and `--init truth`"
             + (f"; {minutes(dur)}" if dur else "") + "). First pose: seconds from the first "
             "frame; started: static (IMU at rest), still (rest seen by the cameras) or dynamic "
             "(alignment); ratio: ATE auto / ATE truth.", "",
             "| case | speed at start [m/s] | rate [rad/s] | accel std, 1st s [m/s^2] | started | "
             "first pose [s] | ATE auto [mm] | ATE truth [mm] | ratio |",
             "|---|---|---|---|---|---|---|---|---|"]

    def f(x, scale=1.0, nd=1):
        return "-" if x is None else f"{x * scale:.{nd}f}"

    for r in cases:
        lines.append(f"| {r['case']} | {f(r['speed_m_s'], nd=2)} | {f(r['rate_rad_s'], nd=2)} | "
                     f"{f(r.get('accel_std_first_s_m_s2'), nd=3)} | "
                     f"{r['init'] or 'never'} | {f(r['time_to_first_pose_s'], nd=2)} | "
                     f"{f(r['ate_auto_m'], 1e3)} | {f(r['ate_truth_m'], 1e3)} | "
                     f"{f(r['ratio'], nd=2)} |")
    return lines + [""]


def rig_section(path, dur):
    """The shipped rigs (scripts/rig_study.sh): render cost, ATE and first pose per rig."""
    if not os.path.exists(path):
        return []
    a = load(path)
    lines = ["## Shipped rigs", "",
             f"`scripts/rig_study.sh BUILD OUT`: per folder of `rigs/` (and the headset at 30 Hz), "
             f"`vifault simulate --rig RIG` of the {a['duration_s']:g} s `xr_walk` with rendered "
             "images, then `vifault run --eval` with its defaults (image frontend, init auto)"
             + (f"; {minutes(dur)}" if dur else "") + ". Render: wall time of the whole "
             "simulation per stereo frame (rendering, noise and PNG writing on 2 cores). "
             "Detections: intervals the fault monitors opened on this fault-free run.", "",
             "| rig | cameras | IMU [Hz] | camera [Hz] | render [ms / stereo frame] | ATE [mm] | "
             "first pose [s] | detections |",
             "|---|---|---|---|---|---|---|---|"]
    for r in a["cases"]:
        c = r["cameras"][0]
        cams = f"{c['resolution']} {c['distortion_model']}"
        ini = r.get("initialization") or {}
        ate = "-" if r.get("ate_rmse_m") is None else mm(r["ate_rmse_m"])
        first = ini.get("time_to_first_pose_s")
        det = ", ".join(f"{k} {v}" for k, v in sorted(r["fault_free_detections"].items())) or "none"
        lines.append(f"| {r['rig']} | {cams} | {r['imu_rate_hz']:g} | {r['camera_rate_hz']:g} | "
                     f"{r['simulate_ms_per_stereo_frame']:.0f} | {ate} | "
                     f"{'-' if first is None else f'{first:.2f}'} | {det} |")
    return lines + [""]


def random_section(path, dur):
    """A random fault study (scripts/random_study.py's summary of campaigns/random_tracks.json)."""
    if not os.path.exists(path):
        return []
    t = load(path)["totals"]
    rec = "-" if t["recall"] is None else f"{t['recall']:.3f}"
    worse = (f"{len(t['plans_any_worse_with_mitigation'])} "
             f"({len(t['plans_worse_with_mitigation'])} by more than 5 % + 1 mm)")
    return ["## A random fault study on simulated tracks", "",
            "`vifault campaign campaigns/random_tracks.json --out OUT` then "
            "`scripts/random_study.py OUT --json OUT/random_study.json`"
            + (f" ({minutes(dur)} for the campaign)" if dur else "") + f": {t['plans']} plans drawn "
            "by the campaign's key `random` (the draw ranges in docs/campaigns.md), init auto, our "
            "MSCKF's fault mitigation off and on; `random_study.py` prints every plan's row.", "",
            "| plans | worst ATE, mitigation on | plans over 5 cm (on) | plans worse with mitigation | "
            "recall | false alarms (plans) |",
            "|---|---|---|---|---|---|",
            f"| {t['plans']} | {1e3 * t['worst_ate_on_m']:.1f} mm ({t['worst_plan']}) | "
            f"{t['plans_over_5cm_on']} | {worse} | {rec} ({t['detected']} of {t['windows']}) | "
            f"{t['false_alarms']} ({t['plans_with_false_alarms']}) |", ""]


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: results.py OUT")
    out = sys.argv[1]
    d = durations(out)
    lines = [
        "# Results",
        "",
        "Written by `scripts/results.sh` (`make results`) from the JSON of the runs below; do not "
        f"edit by hand. Commit {commit()}."
        + (f" The whole script took {minutes(sum(d.values()))}." if d else ""),
        "",
    ]
    path = os.path.join(out, "acceptance_tracks.json")
    if os.path.exists(path):
        lines += tracks_section(load(path))
    path = os.path.join(out, "acceptance_rendered.json")
    if os.path.exists(path):
        lines += rendered_section(load(path))
    path = os.path.join(out, "bench.json")
    if os.path.exists(path):
        lines += bench_section(load(path))
    lines += paper_section("on simulated feature tracks", os.path.join(out, "paper_tracks"),
                           "vifault campaign campaigns/paper_table1_tracks.json --out OUT",
                           d.get("campaign_tracks"))
    lines += mitigation_section(os.path.join(out, "paper_tracks_resilience"),
                                "vifault campaign campaigns/paper_table1_tracks_resilience.json "
                                "--out OUT", d.get("campaign_tracks_resilience"))
    lines += init_section(os.path.join(out, "init_study", "init_study.json"),
                          d.get("init_study"))
    lines += rig_section(os.path.join(out, "rig_study", "rig_study.json"), d.get("rig_study"))
    lines += random_section(os.path.join(out, "random_tracks", "random_study.json"),
                            d.get("campaign_random_tracks"))
    lines += paper_section("on rendered images", os.path.join(out, "paper_images"),
                           "vifault campaign campaigns/paper_table1.json --out OUT (fresh cache: "
                           "rendering included)", d.get("campaign_images"))
    print("\n".join(lines).rstrip() + "\n")


if __name__ == "__main__":
    main()

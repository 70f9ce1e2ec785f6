#!/usr/bin/env python3
"""Campaign report: figures (PNG and PDF, matplotlib) and a self-contained index.html.

Usage: report.py CAMPAIGN_DIR [--paper results.json]

Reads what the campaign wrote: results.json (the numbers, computed by vifault's metrics
library), runs/<id>/estimate.tum and plans/<id>.json (per run), sequence.txt (the sequence, for
the ground truth). Figures are drawn from those files only; every number in the tables comes
from results.json. Deterministic: the same campaign folder gives the same page.
"""
import argparse
import base64
import html
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
matplotlib.rcParams["svg.hashsalt"] = "vifault"
matplotlib.rcParams["pdf.compression"] = 6
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

CAM_RATE_HZ = 20.0
IMU_RATE_HZ = 200.0
COLORS = ["#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"]


def die(msg):
    print(f"vifault report: error: {msg}", file=sys.stderr)
    sys.exit(2)


def load_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        die(f"{path}: file not found")
    except json.JSONDecodeError as e:
        die(f"{path}:{e.lineno}:{e.colno}: invalid JSON: {e.msg}")


def read_tum(path):
    rows = []
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            v = line.split()
            rows.append([float(x) for x in v[:4]])
    a = np.array(rows, dtype=float)
    return (a[:, 0], a[:, 1:4]) if len(a) else (np.zeros(0), np.zeros((0, 3)))


def read_gt(seq_dir):
    path = os.path.join(seq_dir, "mav0", "state_groundtruth_estimate0", "data.csv")
    data = np.loadtxt(path, delimiter=",", comments="#", usecols=(0, 1, 2, 3), dtype=np.float64)
    t_ns = np.loadtxt(path, delimiter=",", comments="#", usecols=(0,), dtype=np.int64)
    return t_ns, data[:, 1:4]


def associate(t_est, t_ref_s, tol=0.01):
    idx = np.searchsorted(t_ref_s, t_est)
    idx = np.clip(idx, 1, len(t_ref_s) - 1)
    left = t_ref_s[idx - 1]
    right = t_ref_s[idx]
    idx = np.where(np.abs(t_est - left) <= np.abs(t_est - right), idx - 1, idx)
    ok = np.abs(t_ref_s[idx] - t_est) <= tol
    return idx, ok


def umeyama_se3(src, dst):
    """R, t minimising |dst - (R src + t)| (no scale), with the reflection fix."""
    mu_s, mu_d = src.mean(0), dst.mean(0)
    C = (dst - mu_d).T @ (src - mu_s) / len(src)
    U, _, Vt = np.linalg.svd(C)
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        S[2, 2] = -1
    R = U @ S @ Vt
    return R, mu_d - R @ mu_s


class Run:
    def __init__(self, row, camp, t0_s, gt_t_s, gt_p):
        self.row = row
        self.id = row["id"]
        self.family = row["family"]
        self.label = row["label"]
        name = "".join(c if (c.isalnum() or c in "-_.") else "_" for c in self.id)
        self.t, self.p = read_tum(os.path.join(camp, "runs", name, "estimate.tum"))
        plan_path = os.path.join(camp, "plans", name + ".json")
        self.plan = load_json(plan_path) if os.path.exists(plan_path) else {"faults": []}
        self.windows = [fault_window(f, t0_s, gt_t_s[-1]) for f in self.plan.get("faults", [])]
        # Error over time against truth, after SE(3) alignment on the finite poses.
        idx, ok = associate(self.t, gt_t_s)
        ok &= np.all(np.isfinite(self.p), axis=1)
        self.err_t = self.t[ok] - t0_s
        if ok.sum() >= 3:
            R, tt = umeyama_se3(self.p[ok], gt_p[idx[ok]])
            self.pa = (R @ self.p.T).T + tt
            self.err = np.linalg.norm(self.pa[ok] - gt_p[idx[ok]], axis=1)
        else:
            self.pa = self.p
            self.err = np.zeros(0)


def fault_window(f, t0_s, t_end_s):
    """[start, end] in seconds from the sequence start, from a fault's start and duration."""
    s = f.get("start", {})
    if "frame" in s:
        a = s["frame"] / CAM_RATE_HZ
    elif "sample" in s:
        a = s["sample"] / IMU_RATE_HZ
    else:
        a = float(s.get("time_s", 0.0))
    d = f.get("duration", "end")
    if d == "end":
        b = t_end_s - t0_s
    elif "frames" in d:
        b = a + d["frames"] / CAM_RATE_HZ
    elif "samples" in d:
        b = a + d["samples"] / IMU_RATE_HZ
    else:
        b = a + float(d.get("time_s", 0.0))
    return a, b


def save(fig, out_dir, name):
    png = os.path.join(out_dir, name + ".png")
    fig.savefig(png, dpi=110, metadata={"Software": None})
    fig.savefig(os.path.join(out_dir, name + ".pdf"), metadata={"CreationDate": None, "Producer": None, "Creator": None})
    plt.close(fig)
    return png


def num(v):
    return float(v) if isinstance(v, (int, float)) and v is not None and math.isfinite(v) else float("nan")


def fmt_m(v):
    v = num(v)
    if math.isnan(v):
        return "–"
    if abs(v) < 1.0:
        return f"{100 * v:.2f} cm"
    return f"{v:.2f} m"


def median_over_seeds(runs, key):
    vals = [num(r.row.get(key)) for r in runs]
    vals = [v for v in vals if not math.isnan(v)]
    if not vals:
        return float("nan"), float("nan"), float("nan")
    return float(np.median(vals)), float(min(vals)), float(max(vals))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("campaign")
    ap.add_argument("--paper", default=None, help="the paper's results.json")
    args = ap.parse_args()
    camp = args.campaign
    res = load_json(os.path.join(camp, "results.json"))
    seq_txt = os.path.join(camp, "sequence.txt")
    if not os.path.exists(seq_txt):
        die(f"{seq_txt}: file not found (is {camp} a campaign output folder?)")
    seq = open(seq_txt).read().strip()
    gt_t_ns, gt_p = read_gt(seq)
    t0_ns = int(gt_t_ns[0])
    gt_t_s = (gt_t_ns - t0_ns) * 1e-9 + t0_ns * 1e-9
    t0_s = t0_ns * 1e-9
    paper = None
    if args.paper and os.path.exists(args.paper):
        paper = load_json(args.paper)

    runs = [Run(r, camp, t0_s, gt_t_s, gt_p) for r in res["runs"]]
    base = next((r for r in runs if r.family == "baseline"), None)
    if base is None:
        die(f"{camp}/results.json: no baseline run")
    fams = []
    for r in runs:
        if r.family != "baseline" and r.family not in fams:
            fams.append(r.family)

    out = os.path.join(camp, "report")
    os.makedirs(out, exist_ok=True)
    figures = []  # (title, png path, caption)

    # Per family: trajectory (top view) and error over time.
    for fam in fams:
        fr = [r for r in runs if r.family == fam]
        labels = []
        for r in fr:
            if r.label not in labels:
                labels.append(r.label)
        first = {lab: next(r for r in fr if r.label == lab) for lab in labels}

        fig, ax = plt.subplots(figsize=(6.4, 5.2))
        ax.plot(base.pa[:, 0], base.pa[:, 1], color="black", lw=1.4, label="baseline")
        ax.plot(gt_p[:, 0], gt_p[:, 1], color="grey", lw=0.8, ls="--", label="ground truth")
        for i, lab in enumerate(labels):
            r = first[lab]
            c = COLORS[i % len(COLORS)]
            fin = np.all(np.isfinite(r.pa), axis=1)
            ax.plot(r.pa[fin, 0], r.pa[fin, 1], color=c, lw=1.0, label=lab)
            for a, b in r.windows:
                m = fin & (r.t - t0_s >= a) & (r.t - t0_s <= b)
                ax.plot(r.pa[m, 0], r.pa[m, 1], color=c, lw=3.0, alpha=0.5)
        lim_lo = gt_p[:, :2].min(0) - 1.0
        lim_hi = gt_p[:, :2].max(0) + 1.0
        ax.set_xlim(lim_lo[0], lim_hi[0])
        ax.set_ylim(lim_lo[1], lim_hi[1])
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"{fam}: trajectories (SE(3)-aligned to truth; thick = fault window)")
        ax.legend(fontsize=7, loc="best")
        figures.append((f"{fam}: trajectory", save(fig, out, f"traj_{fam}"),
                        "Top view. Baseline black, faulted runs in colour (first seed); thick segments are inside the fault window. Axes clipped to 1 m around the truth."))

        fig, ax = plt.subplots(figsize=(7.5, 4.0))
        if len(base.err):
            ax.semilogy(base.err_t, np.maximum(base.err, 1e-5), color="black", lw=1.2, label="baseline")
        for i, lab in enumerate(labels):
            r = first[lab]
            c = COLORS[i % len(COLORS)]
            if len(r.err):
                ax.semilogy(r.err_t, np.maximum(r.err, 1e-5), color=c, lw=1.0, label=lab)
            for a, b in r.windows:
                ax.axvspan(a, b, color=c, alpha=0.12)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("position error [m] (log)")
        ax.set_title(f"{fam}: error against ground truth over time (shaded = fault window)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="best")
        fig.tight_layout()
        figures.append((f"{fam}: error over time", save(fig, out, f"error_{fam}"),
                        "Translation error after SE(3) alignment on the whole run, log scale, fault windows shaded."))

    # Bar charts: ATE and RPE per family against the baseline (log scale), beside the paper.
    paper_by_family = {}
    if paper:
        for f in paper.get("families", []):
            paper_by_family[f["family"]] = f
    for key, pkey, title in [("ate_vs_baseline_m", "ate_m", "ATE"), ("rpe_vs_baseline_m", "rpe_m", "RPE")]:
        fig, ax = plt.subplots(figsize=(max(8, 0.35 * len(runs)), 4.5))
        names, ours, spread_lo, spread_hi, theirs = [], [], [], [], []
        for fam, lab, (med, lo, hi), pv in family_rows(runs, fams, paper_by_family, key, pkey):
            names.append(f"{fam}\n{lab}")
            ours.append(med)
            spread_lo.append(med - lo if not math.isnan(med) else 0)
            spread_hi.append(hi - med if not math.isnan(med) else 0)
            theirs.append(float("nan") if pv is None else pv)
        x = np.arange(len(names))
        ours_a = np.array(ours)
        ax.bar(x - 0.2, np.where(np.isnan(ours_a), 0, np.maximum(ours_a, 1e-5)), 0.4,
               yerr=[spread_lo, spread_hi], label="vifault (median over seeds, min-max)", color="#1f77b4")
        th = np.array(theirs)
        ax.bar(x + 0.2, np.where(np.isnan(th), 0, th), 0.4, label="paper (OpenVINS, EuRoC V1_01)", color="#ff7f0e")
        ax.set_yscale("log")
        ax.set_xticks(x)
        ax.set_xticklabels(names, rotation=90, fontsize=6)
        ax.set_ylabel(f"{title} against the baseline [m] (log)")
        ax.set_title(f"{title} per run, against the fault-free baseline")
        ax.legend(fontsize=7)
        ax.grid(True, axis="y", which="both", alpha=0.3)
        fig.tight_layout()
        figures.append((f"{title} per family", save(fig, out, f"bars_{title.lower()}"),
                        f"{title} of each faulted run against the fault-free baseline run, ours beside the paper's Table 1 where it gives a number."))

    # Growth rate for bias drift: derivative of the error, smoothed over 2 s.
    drift = [r for r in runs if "drift" in r.family]
    growth = {}
    if drift:
        fig, ax = plt.subplots(figsize=(7.5, 4.0))
        for i, r in enumerate(drift):
            if len(r.err) < 50:
                continue
            w = int(2.0 * CAM_RATE_HZ)
            e = np.convolve(r.err, np.ones(w) / w, mode="same")
            g = np.gradient(e, r.err_t)
            ax.plot(r.err_t, g, color=COLORS[i % len(COLORS)], lw=1.0, label=r.label)
            n = len(g)
            growth[r.id] = (float(np.mean(g[: n // 3])), float(np.mean(g[2 * n // 3:])))
        ax.set_xlabel("time [s]")
        ax.set_ylabel("error growth rate [m/s]")
        ax.set_title("IMU bias drift: growth rate of the error (2 s moving average)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        figures.append(("bias drift growth rate", save(fig, out, "growth_bias_drift"),
                        "Derivative of the position error over time for the gyro bias ramps."))

    camp_cfg = load_json(os.path.join(camp, "campaign.json")) if os.path.exists(os.path.join(camp, "campaign.json")) else {}
    findings = evaluate_findings(runs, fams, growth, paper, camp_cfg.get("frontend", "images"))
    write_html(out, res, runs, fams, figures, findings, paper_by_family)
    write_summary(out, runs, fams, findings, paper_by_family)
    print(os.path.join(out, "index.html"))


def fam_runs(runs, prefix):
    return [r for r in runs if r.family == prefix]


def label_median(runs, fam, label, key="ate_vs_baseline_m"):
    return median_over_seeds([r for r in runs if r.family == fam and r.label == label], key)[0]


def evaluate_findings(runs, fams, growth, paper, frontend="images"):
    """Each of the paper's findings, checked on our numbers: (finding, verdict, why)."""
    out = []
    texts = (paper or {}).get("findings", [""] * 7) + [""] * 7
    cam = [num(r.row.get("ate_vs_baseline_m")) for r in runs
           if r.family in ("timing_camera_drop", "duration_camera_drop", "random_camera_drop", "camera_noise")]
    imu = [num(r.row.get("ate_vs_baseline_m")) for r in runs
           if r.family in ("timing_imu_noise", "duration_imu_dropout", "severity_imu_noise", "imu_bias_drift")]
    cam = [v for v in cam if not math.isnan(v)]
    imu = [v for v in imu if not math.isnan(v)]
    scaled = [num(r.row.get("ate_vs_baseline_m")) for r in runs
              if r.family in ("timing_imu_scale", "duration_imu_dropout", "severity_imu_scale", "imu_bias_drift")]
    scaled = [v for v in scaled if not math.isnan(v)]
    if cam and imu:
        ratio = float(np.median(imu) / max(np.median(cam), 1e-9))
        ratio_s = float(np.median(scaled) / max(np.median(cam), 1e-9)) if scaled else float("nan")
        best = max(ratio, ratio_s if not math.isnan(ratio_s) else 0.0)
        out.append((texts[0] or "camera faults bounded, IMU faults orders of magnitude larger",
                    "reproduced" if best >= 100 else ("partly" if best > 3 else "not reproduced"),
                    f"median ATE vs baseline: camera families {fmt_m(np.median(cam))}; IMU families with the "
                    f"imu_noise reading {fmt_m(np.median(imu))} (ratio {ratio:.3g}), with the imu_scale reading "
                    f"{fmt_m(np.median(scaled)) if scaled else '–'} (ratio {ratio_s:.3g}); the paper's is 10^3-10^4."))
    t = [label_median(runs, "timing_camera_drop", f"start {s} s") for s in (5, 30, 50)]
    if not any(math.isnan(v) for v in t):
        mono = t[0] > t[1] > t[2]
        out.append((texts[1] or "earlier faults give larger error",
                    "reproduced" if mono else "not reproduced",
                    "camera drop at 5/30/50 s: " + ", ".join(fmt_m(v) for v in t)))
    blk = label_median(runs, "duration_camera_drop", "50 frames")
    rnd = label_median(runs, "random_camera_drop", "p 0.10")
    if not (math.isnan(blk) or math.isnan(rnd)):
        out.append((texts[2] or "blackout worse than random drops",
                    "reproduced" if blk > rnd else "not reproduced",
                    f"50-frame blackout {fmt_m(blk)} vs 10% random drop (about 120 frames lost) {fmt_m(rnd)}"))
    d = [label_median(runs, "duration_imu_dropout", f"{n} samples") for n in (50, 100, 200, 400, 800)]
    if not any(math.isnan(v) for v in d):
        diffs = np.diff(d)
        nonmono = bool(np.any(diffs < 0))
        out.append((texts[3] or "IMU dropout non-monotonic",
                    "reproduced" if nonmono else "not reproduced",
                    "dropout 0.25/0.5/1/2/4 s: " + ", ".join(fmt_m(v) for v in d)))
    cn = label_median(runs, "camera_noise", "sigma 10")
    if frontend == "simulated" and not math.isnan(cn):
        out.append((texts[4] or "corrupted worse than missing", "not testable",
                    "this campaign feeds simulated feature tracks, on which pixel noise has no effect; "
                    "run paper_table1.json (the image frontend) for this finding"))
    elif not (math.isnan(cn) or math.isnan(rnd)):
        out.append((texts[4] or "corrupted worse than missing",
                    "reproduced" if cn > rnd else "not reproduced",
                    f"camera noise sigma 10: {fmt_m(cn)} vs 10% random drop {fmt_m(rnd)}"))
    if growth:
        inc = [late > early for early, late in growth.values()]
        out.append((texts[5] or "gyro drift compounds",
                    "reproduced" if all(inc) else ("partly" if any(inc) else "not reproduced"),
                    "mean growth rate first third vs last third: " +
                    "; ".join(f"{k.split('/')[-1]}: {a:.3g} → {b:.3g} m/s" for k, (a, b) in growth.items())))
    io = label_median(runs, "combined", "imu_only")
    bo = label_median(runs, "combined", "both")
    co = label_median(runs, "combined", "camera_only")
    if not any(math.isnan(v) for v in (io, bo, co)):
        rel = abs(bo - io) / max(io, 1e-9)
        dominated = io > co
        out.append((texts[6] or "IMU fault dominates combined faults",
                    "reproduced" if dominated and rel <= 0.02 else ("partly" if dominated else "not reproduced"),
                    f"camera only {fmt_m(co)}, IMU only {fmt_m(io)}, both {fmt_m(bo)} (both vs IMU only: {100 * rel:.1f}%)"))
    return out


def label_groups(runs, fams, paper_by_family):
    """Per family and run label, in order: (family, label, its runs over seeds, the paper's row
    for it or None)."""
    for fam in fams:
        fr = [r for r in runs if r.family == fam]
        labels = []
        for r in fr:
            if r.label not in labels:
                labels.append(r.label)
        pf = paper_by_family.get(fr[0].row.get("params", {}).get("paper_family", ""), None)
        for j, lab in enumerate(labels):
            prow = pf["runs"][j] if pf and j < len(pf["runs"]) else None
            yield fam, lab, [r for r in fr if r.label == lab], prow


def family_rows(runs, fams, paper_by_family, key, pkey):
    """Per family and run label, in order: (family, label, (median, min, max) of `key` over
    seeds, the paper's `pkey` for that row or None)."""
    for fam, lab, rr, prow in label_groups(runs, fams, paper_by_family):
        pv = float(prow[pkey]) if prow and prow.get(pkey) is not None else None
        yield fam, lab, median_over_seeds(rr, key), pv


def write_summary(out, runs, fams, findings, paper_by_family):
    """report/summary.json: per family and run label our ATE against the baseline (median, min,
    max over seeds) beside the paper's, and the findings' verdicts (scripts/results.py reads it)."""
    rows = []
    for fam, lab, (med, lo, hi), paper_ate in family_rows(runs, fams, paper_by_family,
                                                          "ate_vs_baseline_m", "ate_m"):
        rows.append({"family": fam, "label": lab,
                     "ate_vs_baseline_m": None if math.isnan(med) else med,
                     "min_m": None if math.isnan(lo) else lo,
                     "max_m": None if math.isnan(hi) else hi,
                     "paper_ate_m": paper_ate})
    doc = {"families": rows,
           "findings": [{"finding": f, "verdict": v, "why": w} for f, v, w in findings]}
    with open(os.path.join(out, "summary.json"), "w") as fh:
        json.dump(doc, fh, indent=1)
        fh.write("\n")


def img_tag(png):
    with open(png, "rb") as f:
        b64 = base64.b64encode(f.read()).decode()
    return f'<img alt="{html.escape(os.path.basename(png))}" src="data:image/png;base64,{b64}">'


def write_html(out, res, runs, fams, figures, findings, paper_by_family):
    h = ["<!DOCTYPE html><html><head><meta charset='utf-8'>",
         f"<title>vifault campaign {html.escape(res.get('campaign', ''))}</title>",
         "<style>body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}"
         "table{border-collapse:collapse;font-size:12px}td,th{border:1px solid #ccc;padding:2px 6px}"
         "img{max-width:100%}.ok{color:#080}.no{color:#a00}.part{color:#a60}</style></head><body>",
         f"<h1>vifault campaign: {html.escape(res.get('campaign', ''))}</h1>",
         f"<p>{html.escape(res.get('description', ''))}</p>",
         "<h2>The paper's findings, on our data</h2><table><tr><th>finding</th><th>verdict</th><th>why</th></tr>"]
    for f, v, why in findings:
        cls = {"reproduced": "ok", "not reproduced": "no", "not testable": "part"}.get(v, "part")
        h.append(f"<tr><td>{html.escape(f)}</td><td class='{cls}'>{v}</td><td>{html.escape(why)}</td></tr>")
    h.append("</table>")
    h.append("<h2>Results beside the paper</h2><table><tr><th>family</th><th>run</th><th>seeds</th>"
             "<th>ATE vs baseline (median)</th><th>RPE vs baseline</th><th>ATE vs truth</th>"
             "<th>paper ATE</th><th>paper RPE</th><th>diverged</th></tr>")
    for fam, lab, rr, prow in label_groups(runs, ["baseline"] + fams, paper_by_family):
        a = median_over_seeds(rr, "ate_vs_baseline_m")
        rp = median_over_seeds(rr, "rpe_vs_baseline_m")[0]
        at = median_over_seeds(rr, "ate_m")[0]
        pa = pr = "–"
        if prow is not None:
            pa = fmt_m(prow.get("ate_m"))
            pr = fmt_m(prow.get("rpe_m"))
        spread = f" ({fmt_m(a[1])}–{fmt_m(a[2])})" if len(rr) > 1 else ""
        div = sum(1 for r in rr if r.row.get("diverged"))
        h.append(f"<tr><td>{html.escape(fam)}</td><td>{html.escape(lab)}</td><td>{len(rr)}</td>"
                 f"<td>{fmt_m(a[0])}{spread}</td><td>{fmt_m(rp)}</td><td>{fmt_m(at)}</td>"
                 f"<td>{pa}</td><td>{pr}</td><td>{div}/{len(rr)}</td></tr>")
    h.append("</table>")
    ch = res.get("choices") or {}
    if ch:
        h.append("<h2>Choices the paper leaves open</h2><ul>")
        for k, v in ch.items():
            h.append(f"<li><b>{html.escape(str(k))}</b>: {html.escape(str(v))}</li>")
        h.append("</ul>")
    h.append("<h2>Figures</h2>")
    for title, png, cap in figures:
        h.append(f"<figure><figcaption><b>{html.escape(title)}</b>. {html.escape(cap)}</figcaption>{img_tag(png)}</figure>")
    # A browser-side check that every embedded figure decodes (read by the headless-Chromium
    # test in tests/app/test_campaign.cpp; harmless for a reader).
    h.append("<p id='image-check' style='color:#888;font-size:11px'>figures: not checked (JavaScript off)</p>"
             "<script>window.addEventListener('load',function(){var im=document.images,n=0;"
             "for(var i=0;i<im.length;i++){if(im[i].complete&&im[i].naturalWidth>0)n++;}"
             "document.getElementById('image-check').textContent='figures loaded: '+n+' of '+im.length;});"
             "</script>")
    h.append("</body></html>")
    with open(os.path.join(out, "index.html"), "w") as f:
        f.write("\n".join(h))


if __name__ == "__main__":
    main()

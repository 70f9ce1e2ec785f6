#!/usr/bin/env python3
"""Campaign report: figures (PNG and PDF, matplotlib) and a self-contained index.html.

Usage: report.py CAMPAIGN_DIR [--paper results.json]

Reads what the campaign wrote: results.json (the numbers, computed by vifault's metrics
library), runs/<id>/estimate.tum, runs/<id>/estimator.json (an external estimator's status
detail), runs/<id>/metrics.json (its `detection` section: the fault monitors' detections scored
against the fault log) and plans/<id>.json (per run), sequence.txt (the sequence, for the
ground truth). Figures are drawn from those files only; every number in the tables comes from
results.json, the fault-detection tables' from the runs' metrics.json.
Deterministic: the same campaign folder gives the same page.

A campaign with several estimators (results.json `estimators`, each row's `estimator`) gets
them side by side: one column group per estimator in the results table, grouped bars, one
panel per estimator in the per-family figures, the findings per estimator, and a table of the
runs that did not end ok. With one estimator the page is laid out as it always was. A
campaign with the key `resilience` (each row's `resilience`) shows each pass the same way, as
"<estimator> resilience-<value>" beside the others, each against its own baseline, and gets a
table of the ATE with the mitigation off beside on. The fault monitors' detections (each run's
metrics.json `detection`) are pooled per fault type and per family, with the false alarms per
fault-free minute; runs without the section are left out (a note when none has it).
"""
import argparse
import base64
import html
import json
import math
import os
import shutil
import sys


def missing_module(e):
    print(f"vifault: error: report: {sys.executable} cannot import {e.name} (install "
          "python3-matplotlib and python3-numpy, or set VIFAULT_PYTHON to a python that has them)",
          file=sys.stderr)
    sys.exit(1)


try:
    import numpy as np
except ImportError as _e:
    missing_module(_e)
plt = None  # matplotlib.pyplot, imported by import_plotting()


def import_plotting():
    """matplotlib, imported once every input has been read and checked: it writes its font
    cache (under ~/.cache or $MPLCONFIGDIR) when first imported, and a refused folder should
    leave nothing written."""
    global plt
    try:
        import matplotlib

        matplotlib.use("Agg")
        matplotlib.rcParams["svg.hashsalt"] = "vifault"
        matplotlib.rcParams["pdf.compression"] = 6
        import matplotlib.pyplot as pyplot
    except ImportError as e:
        missing_module(e)
    plt = pyplot

CAM_RATE_HZ = 20.0
IMU_RATE_HZ = 200.0
COLORS = ["#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"]
# One colour per estimator in the grouped bar charts; the paper keeps its orange.
EST_COLORS = ["#1f77b4", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#7f7f7f", "#bcbd22"]
PAPER_COLOR = "#ff7f0e"


def die(msg, status=2):
    print(f"vifault: error: {msg}", file=sys.stderr)
    sys.exit(status)


class InputProblem(Exception):
    """A file of the campaign folder the report cannot use: where (the path, with :line where
    known) and what is wrong. main's caller turns it into one `vifault: error:` line, exit 2."""

    def __init__(self, where, what):
        super().__init__(f"{where}: {what}")


def read_input(path, parse):
    """The one way the report reads a file: `parse` gets the open file (UTF-8 text) and returns
    what it holds. A missing or unreadable file, bytes that are not UTF-8, invalid JSON, or
    anything `parse` raises on malformed content becomes one InputProblem naming the file."""
    try:
        with open(path, encoding="utf-8") as f:
            return parse(f)
    except InputProblem:
        raise
    except FileNotFoundError:
        raise InputProblem(path, "file not found") from None
    except IsADirectoryError:
        raise InputProblem(path, "is a folder, expected a file") from None
    except NotADirectoryError:
        raise InputProblem(path, "file not found (a part of the path is not a folder)") from None
    except PermissionError:
        raise InputProblem(path, "cannot read (permission denied)") from None
    except UnicodeDecodeError:
        raise InputProblem(path, "not UTF-8 text") from None
    except json.JSONDecodeError as e:
        raise InputProblem(f"{path}:{e.lineno}:{e.colno}", f"invalid JSON: {e.msg}") from None
    except OSError as e:
        raise InputProblem(path, f"cannot read: {e.strerror or e}") from None
    except (ValueError, TypeError, KeyError, IndexError, AttributeError, OverflowError) as e:
        raise InputProblem(path, f"malformed content ({type(e).__name__}: {e})") from None


def load_json(path, kind=dict):
    """A JSON file whose top level is a `kind` (an object unless told)."""
    v = read_input(path, json.load)
    if not isinstance(v, kind):
        raise InputProblem(path, f"expected a JSON {'object' if kind is dict else 'array'}, "
                                 f"got {type(v).__name__}")
    return v


def read_text(path):
    return read_input(path, lambda f: f.read())


def _numbers(fields, where, what):
    try:
        return [float(x) for x in fields]
    except ValueError:
        raise InputProblem(where, f"expected {what}, got '{' '.join(fields)}'") from None


def read_tum(path):
    """Times [s] and positions of a TUM file (t tx ty tz qx qy qz qw per line)."""
    def parse(f):
        rows = []
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            v = line.split()
            if len(v) != 8:
                raise InputProblem(f"{path}:{n}", f"expected 8 fields (t tx ty tz qx qy qz qw), got {len(v)}")
            rows.append(_numbers(v[:4], f"{path}:{n}", "numbers"))
        return rows
    a = np.array(read_input(path, parse), dtype=float)
    return (a[:, 0], a[:, 1:4]) if len(a) else (np.zeros(0), np.zeros((0, 3)))


def read_gt(seq_dir):
    """Stamps [ns] and positions of a EuRoC ground truth (timestamp,p_x,p_y,p_z,...)."""
    path = os.path.join(seq_dir, "mav0", "state_groundtruth_estimate0", "data.csv")

    def parse(f):
        t, p = [], []
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            v = [x.strip() for x in line.split(",")]
            if len(v) < 4:
                raise InputProblem(f"{path}:{n}", f"expected at least 4 fields (timestamp,p_x,p_y,p_z), got {len(v)}")
            try:
                t.append(int(v[0]))
            except ValueError:
                raise InputProblem(f"{path}:{n}", f"'{v[0]}' is not a time stamp in nanoseconds") from None
            xyz = _numbers(v[1:4], f"{path}:{n}", "numbers")
            if not all(math.isfinite(x) for x in xyz):
                raise InputProblem(f"{path}:{n}", "the position is not finite")
            p.append(xyz)
        if len(t) < 2:
            raise InputProblem(path, "fewer than 2 ground-truth poses")
        if any(b <= a for a, b in zip(t, t[1:])):
            raise InputProblem(path, "time stamps do not increase")
        return t, p
    t, p = read_input(path, parse)
    return np.array(t, dtype=np.int64), np.array(p, dtype=np.float64)


def _expect(cond, where, what):
    if not cond:
        raise InputProblem(where, what)


def _opt(d, key, types):
    """d[key] is absent, null or one of `types`."""
    return d.get(key) is None or isinstance(d.get(key), types)


def check_results(res, path):
    """The shape of results.json that the report relies on (vifault writes it so)."""
    _expect(isinstance(res.get("runs"), list), path, "key 'runs': expected an array of runs")
    for k, t in (("campaign", str), ("description", str), ("init", str), ("frontend", str),
                 ("choices", dict), ("estimators", list), ("resilience", list)):
        _expect(_opt(res, k, t), path, f"key '{k}': expected {'a string' if t is str else 'an ' + ('object' if t is dict else 'array')}")
    for i, r in enumerate(res["runs"]):
        _expect(isinstance(r, dict), path, f"key 'runs[{i}]': expected an object")
        for k in ("id", "family", "label"):
            _expect(isinstance(r.get(k), str) and r.get(k), path, f"key 'runs[{i}].{k}': expected a non-empty string")
        for k in ("estimator", "resilience", "init", "status"):
            _expect(_opt(r, k, str), path, f"key 'runs[{i}].{k}': expected a string")
        _expect(_opt(r, "params", dict), path, f"key 'runs[{i}].params': expected an object")


def check_paper(paper, path):
    """The shape of the paper's numbers (data/paper/table1.json)."""
    _expect(_opt(paper, "families", list), path, "key 'families': expected an array")
    _expect(_opt(paper, "findings", list) and all(isinstance(x, str) for x in paper.get("findings") or []),
            path, "key 'findings': expected an array of strings")
    for i, f in enumerate(paper.get("families") or []):
        w = f"key 'families[{i}]"
        _expect(isinstance(f, dict) and isinstance(f.get("family"), str), path, w + ".family': expected a string")
        _expect(isinstance(f.get("runs"), list), path, w + ".runs': expected an array")
        for j, row in enumerate(f["runs"]):
            _expect(isinstance(row, dict), path, f"{w}.runs[{j}]': expected an object")
            for k in ("ate_m", "rpe_m"):
                v = row.get(k)
                _expect(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)), path,
                        f"{w}.runs[{j}].{k}': expected a number or null")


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
        # The estimator file's name; the column group also names the resilience pass, if any.
        self.estimator_name = row.get("estimator") or "internal"
        self.estimator = self.estimator_name
        if row.get("resilience"):
            self.estimator += " resilience-" + str(row["resilience"])
        self.status = row.get("status") or "ok"
        # How the run started (results column `init`, only when some family sets its own).
        self.init = row.get("init")
        name = safe_file_name(self.id)
        self.dir = os.path.join(camp, "runs", name)
        self.t, self.p = read_tum(os.path.join(camp, "runs", name, "estimate.tum"))
        plan_path = os.path.join(camp, "plans", name + ".json")
        self.plan = load_json(plan_path) if os.path.exists(plan_path) else {"faults": []}
        self.detection = read_detection(os.path.join(self.dir, "metrics.json"))
        faults = self.plan.get("faults", [])
        _expect(isinstance(faults, list), plan_path, "key 'faults': expected an array")
        self.windows = []
        for i, f in enumerate(faults):
            try:
                self.windows.append(fault_window(f, t0_s, gt_t_s[-1]))
            except (AttributeError, TypeError, KeyError, ValueError):
                raise InputProblem(plan_path, f"key 'faults[{i}]': not a fault (start, duration)") from None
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

    def has_poses(self):
        return bool(np.any(np.all(np.isfinite(self.pa), axis=1))) if len(self.pa) else False

    def detail(self):
        """Why an external estimator's run did not end ok (runs/<dir>/estimator.json)."""
        path = os.path.join(self.dir, "estimator.json")
        if not os.path.exists(path):
            return ""
        try:
            return str(load_json(path).get("detail") or "")
        except InputProblem:
            return ""


def read_detection(path):
    """The `detection` section of a run's metrics.json, or None (no file, no section: a run
    without a fault plan, an external estimator's, a campaign from before the fault monitors).
    A metrics.json that is there but damaged is an InputProblem."""
    if not os.path.exists(path):
        return None
    d = load_json(path).get("detection")
    return d if isinstance(d, dict) and isinstance(d.get("windows"), list) else None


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


def safe_file_name(s):
    """vifault's safe_file_name (app/src/util.cpp): every byte of the UTF-8 text other than an
    ASCII letter, digit, '-', '_' or '.' becomes '_' (so "café" is "caf__", as the run folder)."""
    keep = b"abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_."
    return "".join(chr(b) if b in keep else "_" for b in s.encode("utf-8"))


_figure_names = {}


def save(fig, out_dir, name):
    # A family name may hold '/' or '..' and two may map to one file name ("a b", "a_b"): the
    # file name is made safe, and unique within the report ("-2", "-3", ...).
    used = _figure_names.setdefault(out_dir, set())
    base = safe_file_name(name)
    name, k = base, 1
    while name in used:
        k += 1
        name = f"{base}-{k}"
    used.add(name)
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
    res_path = os.path.join(camp, "results.json")
    res = load_json(res_path)
    check_results(res, res_path)
    seq_txt = os.path.join(camp, "sequence.txt")
    if not os.path.exists(seq_txt):
        raise InputProblem(seq_txt, f"file not found (is {camp} a campaign output folder?)")
    seq = read_text(seq_txt).strip()
    if not seq:
        raise InputProblem(seq_txt, "empty (expected the sequence folder)")
    gt_t_ns, gt_p = read_gt(seq)
    t0_ns = int(gt_t_ns[0])
    gt_t_s = (gt_t_ns - t0_ns) * 1e-9 + t0_ns * 1e-9
    t0_s = t0_ns * 1e-9
    paper = None
    if args.paper and os.path.exists(args.paper):
        paper = load_json(args.paper)
        check_paper(paper, args.paper)
    camp_json = os.path.join(camp, "campaign.json")
    camp_cfg = load_json(camp_json) if os.path.exists(camp_json) else {}

    runs = [Run(r, camp, t0_s, gt_t_s, gt_p) for r in res["runs"]]
    ests = estimator_names(res, runs)
    multi = len(ests) > 1
    by_est = {e: [r for r in runs if r.estimator == e] for e in ests}
    bases = {e: next((r for r in by_est[e] if r.family == "baseline"), None) for e in ests}
    if all(b is None for b in bases.values()):
        raise InputProblem(res_path, "no baseline run")
    fams = []
    for r in runs:
        if r.family != "baseline" and r.family not in fams:
            fams.append(r.family)

    # The page and its figures go into a temporary sibling of report/ that replaces it when
    # complete (removed on any error): no half-written report. An earlier report is replaced;
    # a report/ holding anything the report does not write is left alone and refused.
    final = os.path.join(camp, "report")
    check_report_folder(final)
    import_plotting()
    out = os.path.join(camp, f".report.partial{os.getpid()}")
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    try:
        draw_report(camp, res, runs, ests, multi, by_est, bases, fams, paper, camp_cfg, gt_p, t0_s, out)
        if os.path.lexists(final):
            shutil.rmtree(final)
        os.rename(out, final)
    finally:
        shutil.rmtree(out, ignore_errors=True)
    print(os.path.join(final, "index.html"))


def check_report_folder(final):
    """InputProblem unless `final` is absent or a folder of what the report writes."""
    if not os.path.lexists(final):
        return
    if not os.path.isdir(final) or os.path.islink(final):
        raise InputProblem(final, "not a folder, so not an earlier report; move it away")
    for n in sorted(os.listdir(final)):
        if n not in ("index.html", "summary.json") and not n.endswith((".png", ".pdf")):
            raise InputProblem(final, f"holds '{n}', which the report does not write; move it away")


def draw_report(camp, res, runs, ests, multi, by_est, bases, fams, paper, camp_cfg, gt_p, t0_s, out):
    """The figures, index.html and summary.json into `out`."""
    figures = []  # (title, png path, caption)

    # Per family: trajectory (top view) and error over time; with several estimators one panel
    # per estimator that wrote poses, the same colour for the same run in every panel.
    for fam in fams:
        fr = [r for r in runs if r.family == fam]
        labels = []
        for r in fr:
            if r.label not in labels:
                labels.append(r.label)
        if not multi:
            e = ests[0]
            base = base_for(runs, e, bases[e], fr[0].init)
            first = {lab: next(r for r in fr if r.label == lab) for lab in labels}
            fig, ax = plt.subplots(figsize=(6.4, 5.2))
            traj_panel(ax, base, labels, first, gt_p, t0_s,
                       f"{fam}: trajectories (SE(3)-aligned to truth; thick = fault window)")
            figures.append((f"{fam}: trajectory", save(fig, out, f"traj_{fam}"),
                            "Top view. Baseline black, faulted runs in colour (first seed); thick segments are inside the fault window. Axes clipped to 1 m around the truth."))
            fig, ax = plt.subplots(figsize=(7.5, 4.0))
            error_panel(ax, base, labels, first, f"{fam}: error against ground truth over time (shaded = fault window)")
            fig.tight_layout()
            figures.append((f"{fam}: error over time", save(fig, out, f"error_{fam}"),
                            "Translation error after SE(3) alignment on the whole run, log scale, fault windows shaded."))
            continue
        drawn, empty = [], []
        for e in ests:
            fe = [r for r in fr if r.estimator == e]
            first = {}
            for lab in labels:
                r = next((r for r in fe if r.label == lab), None)
                if r is not None:
                    first[lab] = r
            b = base_for(runs, e, bases[e], fe[0].init if fe else None)
            if any(r.has_poses() for r in first.values()) or (b is not None and b.has_poses()):
                drawn.append((e, b, first))
            else:
                empty.append(e)
        none_note = (f" No poses from {', '.join(empty)} (see the runs that did not end ok)." if empty else "")
        if not drawn:
            continue
        n = len(drawn)
        ncol = min(n, 3)
        nrow = (n + ncol - 1) // ncol
        fig, axes = plt.subplots(nrow, ncol, figsize=(max(6.4, 4.6 * ncol), 4.3 * nrow), squeeze=False)
        for k, (e, b, first) in enumerate(drawn):
            traj_panel(axes[k // ncol][k % ncol], b, labels, first, gt_p, t0_s, e, legend=(k == 0))
        for k in range(n, nrow * ncol):
            axes[k // ncol][k % ncol].set_visible(False)
        fig.suptitle(f"{fam}: trajectories (SE(3)-aligned to truth; thick = fault window)", fontsize=10)
        fig.tight_layout()
        figures.append((f"{fam}: trajectory", save(fig, out, f"traj_{fam}"),
                        "Top view, one panel per estimator. Its own baseline black, faulted runs in colour (first seed), "
                        "the same colour for the same run in every panel; thick segments are inside the fault window. "
                        "Axes clipped to 1 m around the truth." + none_note))
        fig, axes = plt.subplots(n, 1, figsize=(7.5, 0.6 + 2.6 * n), squeeze=False, sharex=True, sharey=True)
        for k, (e, b, first) in enumerate(drawn):
            error_panel(axes[k][0], b, labels, first, e, legend=(k == 0), xlabel=(k == n - 1))
        fig.suptitle(f"{fam}: error against ground truth over time (shaded = fault window)", fontsize=10)
        fig.tight_layout()
        figures.append((f"{fam}: error over time", save(fig, out, f"error_{fam}"),
                        "Translation error after SE(3) alignment on the whole run, log scale, fault windows shaded; "
                        "one panel per estimator, the same scales." + none_note))

    # Bar charts: ATE and RPE per family against the baseline (log scale), beside the paper;
    # with several estimators one bar per estimator (each against its own baseline).
    paper_by_family = {}
    if paper:
        for f in paper.get("families", []):
            paper_by_family[f["family"]] = f
    for key, pkey, title in [("ate_vs_baseline_m", "ate_m", "ATE"), ("rpe_vs_baseline_m", "rpe_m", "RPE")]:
        groups = list(label_groups(runs, fams, paper_by_family))
        width_in = 0.35 * len(runs) if not multi else min(30.0, len(groups) * (0.25 + 0.1 * (len(ests) + 1)))
        fig, ax = plt.subplots(figsize=(max(8, width_in), 4.5))
        names = [f"{fam}\n{lab}" for fam, lab, _, _ in groups]
        theirs = [float("nan") if prow is None or prow.get(pkey) is None else float(prow[pkey])
                  for _, _, _, prow in groups]
        x = np.arange(len(names))
        slots = len(ests) + 1
        width = 0.8 / slots
        for k, e in enumerate(ests):
            ours, spread_lo, spread_hi = [], [], []
            for _, _, rr, _ in groups:
                med, lo, hi = median_over_seeds([r for r in rr if r.estimator == e], key)
                ours.append(med)
                spread_lo.append(med - lo if not math.isnan(med) else 0)
                spread_hi.append(hi - med if not math.isnan(med) else 0)
            ours_a = np.array(ours)
            label = f"{'vifault' if e == 'internal' else e} (median over seeds, min-max)" if not multi else e
            xk = x + (-0.4 + width * (k + 0.5))
            color = EST_COLORS[k % len(EST_COLORS)]
            ax.bar(xk, np.where(np.isnan(ours_a), 0, np.maximum(ours_a, 1e-5)), width,
                   yerr=[spread_lo, spread_hi], label=label, color=color)
            if multi and np.any(np.isnan(ours_a)):
                # No number (the run did not end ok): a cross at the foot of its slot.
                ax.plot(xk[np.isnan(ours_a)], np.full(int(np.isnan(ours_a).sum()), 0.03), "x", color=color,
                        ms=5, transform=ax.get_xaxis_transform(), clip_on=False)
        th = np.array(theirs)
        ax.bar(x + (0.4 - width / 2), np.where(np.isnan(th), 0, th), width, label="paper (OpenVINS, EuRoC V1_01)",
               color=PAPER_COLOR)
        ax.set_yscale("log")
        ax.set_xticks(x)
        ax.set_xticklabels(names, rotation=90, fontsize=6)
        ax.set_ylabel(f"{title} against the baseline [m] (log)")
        ax.set_title(f"{title} per run, against the fault-free baseline" +
                     (" of each estimator" if multi else ""))
        if multi:
            ax.legend(fontsize=7, title="median over seeds, min-max", title_fontsize=7)
        else:
            ax.legend(fontsize=7)
        ax.grid(True, axis="y", which="both", alpha=0.3)
        fig.tight_layout()
        cap = (f"{title} of each faulted run against the fault-free baseline run, ours beside the paper's Table 1 where it gives a number."
               if not multi else
               f"{title} of each faulted run against the fault-free baseline run of the same estimator, one bar per "
               "estimator, beside the paper's Table 1 where it gives a number. An estimator without a number (the run "
               "did not end ok, or shares no time with its baseline) is a cross at the foot of its slot.")
        figures.append((f"{title} per family", save(fig, out, f"bars_{title.lower()}"), cap))

    # Growth rate for bias drift: derivative of the error, smoothed over 2 s (per estimator).
    growth = {e: {} for e in ests}
    drift_by_est = [(e, [r for r in by_est[e] if "drift" in r.family]) for e in ests]
    drift_by_est = [(e, d) for e, d in drift_by_est if any(len(r.err) >= 50 for r in d)]
    if drift_by_est:
        n = len(drift_by_est)
        fig, axes = plt.subplots(n, 1, figsize=(7.5, 4.0 if not multi else 0.6 + 2.6 * n), squeeze=False,
                                 sharex=True)
        for k, (e, drift) in enumerate(drift_by_est):
            ax = axes[k][0]
            for i, r in enumerate(drift):
                if len(r.err) < 50:
                    continue
                w = int(2.0 * CAM_RATE_HZ)
                ev = np.convolve(r.err, np.ones(w) / w, mode="same")
                g = np.gradient(ev, r.err_t)
                ax.plot(r.err_t, g, color=COLORS[i % len(COLORS)], lw=1.0, label=r.label)
                m = len(g)
                growth[e][r.id] = (float(np.mean(g[: m // 3])), float(np.mean(g[2 * m // 3:])))
            if k == n - 1:
                ax.set_xlabel("time [s]")
            ax.set_ylabel("error growth rate [m/s]")
            ax.set_title("IMU bias drift: growth rate of the error (2 s moving average)" if not multi else e)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7)
        if multi:
            fig.suptitle("IMU bias drift: growth rate of the error per estimator (2 s moving average)", fontsize=10)
        fig.tight_layout()
        figures.append(("bias drift growth rate", save(fig, out, "growth_bias_drift"),
                        "Derivative of the position error over time for the gyro bias ramps." +
                        (" One panel per estimator." if multi else "")))

    setup = {"init": res.get("init") or camp_cfg.get("init", "static"),
             "frontend": res.get("frontend") or camp_cfg.get("frontend", "images")}
    findings = {e: evaluate_findings(by_est[e], fams, growth[e], paper, setup["frontend"]) for e in ests}
    specs = estimator_specs(res, runs, ests)
    detection = detection_summary(runs, ests, fams, specs)
    resilience = resilience_rows(res, runs, fams, paper_by_family)
    write_html(out, res, runs, ests, fams, figures, findings, paper_by_family, setup, detection, resilience)
    write_summary(out, runs, ests, fams, findings, paper_by_family, setup, detection, resilience)


def estimator_names(res, runs):
    """The campaign's estimators in its order (results.json `estimators`), those with runs."""
    names = []
    for e in res.get("estimators") or []:
        n = e.get("name") if isinstance(e, dict) else e
        if isinstance(n, str) and n not in names:
            names.append(n)
    for r in runs:
        if r.estimator not in names:
            names.append(r.estimator)
    return [n for n in names if any(r.estimator == n for r in runs)]


def base_for(runs, e, default, init):
    """The baseline of estimator `e` started as `init` (a family that sets its own start is
    scored against such a baseline); `default` when the runs carry no init."""
    if init is None:
        return default
    return next((r for r in runs if r.estimator == e and r.family == "baseline" and r.init == init),
                default)


def starts_text(rr):
    """The starts the runs `rr` used ('truth', 'static / own'), '' when they carry none."""
    seen = []
    for r in rr:
        if r.init is not None and r.init not in seen:
            seen.append(r.init)
    return " / ".join(seen)


def traj_panel(ax, base, labels, first, gt_p, t0_s, title, legend=True):
    """Top view of one estimator's runs of a family: its baseline black, the truth dashed, each
    run label in its colour, thick inside the fault windows."""
    if base is not None:
        ax.plot(base.pa[:, 0], base.pa[:, 1], color="black", lw=1.4, label="baseline")
    ax.plot(gt_p[:, 0], gt_p[:, 1], color="grey", lw=0.8, ls="--", label="ground truth")
    for i, lab in enumerate(labels):
        r = first.get(lab)
        if r is None:
            continue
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
    ax.set_title(title)
    if legend:
        ax.legend(fontsize=7, loc="best")


def error_panel(ax, base, labels, first, title, legend=True, xlabel=True):
    """Error against the truth over time of one estimator's runs of a family (log scale)."""
    if base is not None and len(base.err):
        ax.semilogy(base.err_t, np.maximum(base.err, 1e-5), color="black", lw=1.2, label="baseline")
    for i, lab in enumerate(labels):
        r = first.get(lab)
        if r is None:
            continue
        c = COLORS[i % len(COLORS)]
        if len(r.err):
            ax.semilogy(r.err_t, np.maximum(r.err, 1e-5), color=c, lw=1.0, label=lab)
        for a, b in r.windows:
            ax.axvspan(a, b, color=c, alpha=0.12)
    if xlabel:
        ax.set_xlabel("time [s]")
    ax.set_ylabel("position error [m] (log)")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    if legend:
        ax.legend(fontsize=7, loc="best")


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
    """Per family and run label, in order: (family, label, its runs over seeds (of every
    estimator), the paper's row for it or None)."""
    for fam in fams:
        fr = [r for r in runs if r.family == fam]
        if not fr:
            continue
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


def status_text(rr):
    """How a run label's seeds ended: "ok", or the other statuses with their counts over the
    seeds ("crashed", "1/2 timeout")."""
    counts = {}
    for r in rr:
        counts[r.status] = counts.get(r.status, 0) + 1
    bad = [(s, n) for s, n in counts.items() if s != "ok"]
    if not bad:
        return "ok"
    if len(rr) == 1:
        return bad[0][0]
    return ", ".join(f"{n}/{len(rr)} {s}" for s, n in bad)


def fmt_num(v, spec, scale=1.0):
    """v times scale in the format spec, or a dash when it is missing or not a number."""
    v = num(v)
    return "–" if math.isnan(v) else spec.format(scale * v)


def fmt_frac(v):
    return fmt_num(v, "{:.1f}%", 100.0)


def fmt_s(v):
    return fmt_num(v, "{:.2f} s", 1.0)


def nan_none(v):
    return None if math.isnan(v) else v


def ratio_or_none(a, b):
    return a / b if b else None


def window_stats(windows):
    """Fault windows pooled over runs (metrics.json detection.windows[]): how many, how many
    detected, recall, median and p90 latency (numpy's linear interpolation) and median time to
    clear over the detected ones, the share of the detected ones whose kind was right."""
    det = [w for w in windows if w.get("detected") is True]
    lat = [v for v in (num(w.get("latency_ms")) for w in det) if not math.isnan(v)]
    ttc = [v for v in (num(w.get("time_to_clear_s")) for w in det) if not math.isnan(v)]
    return {"windows": len(windows),
            "detected": len(det),
            "recall": ratio_or_none(len(det), len(windows)),
            "latency_ms_median": float(np.median(lat)) if lat else None,
            "latency_ms_p90": float(np.percentile(lat, 90)) if lat else None,
            "time_to_clear_s_median": float(np.median(ttc)) if ttc else None,
            "kind_accuracy": ratio_or_none(sum(1 for w in det if w.get("kind_correct") is True), len(det))}


def false_alarm_stats(dets):
    """False alarms summed over runs' detection sections: intervals, their seconds, the
    fault-free seconds, and intervals per fault-free minute (sum of counts / sum of fault-free
    minutes; None without fault-free time)."""
    def total(d, *keys):
        for k in keys:
            d = d.get(k) if isinstance(d, dict) else None
        v = num(d)
        return 0.0 if math.isnan(v) else v
    count = sum(total(d, "false_alarms", "count") for d in dets)
    secs = sum(total(d, "false_alarms", "total_s") for d in dets)
    free = sum(total(d, "fault_free_s") for d in dets)
    return {"false_alarms": int(round(count)), "false_alarm_s": secs, "fault_free_s": free,
            "false_alarms_per_min": count / (free / 60.0) if free > 0 else None}


def detection_summary(runs, ests, fams, specs):
    """The fault monitors' detections per estimator (each resilience pass its own), over the
    faulted runs whose metrics.json has a detection section: rows per fault type, per family
    (with the false alarms) and over all families; and the estimators without such runs, with
    why (an external estimator has no fault monitors)."""
    doc = {"estimators": [], "by_type": [], "by_family": [], "overall": []}
    for e in ests:
        fr = [r for r in runs if r.estimator == e and r.family != "baseline"]
        dr = [r for r in fr if r.detection is not None]
        internal = bool(specs[e].get("internal"))
        why = None
        if not internal:
            why = "no fault monitors"
        elif not dr:
            why = "no detection section"
        doc["estimators"].append({"estimator": e, "monitors": internal, "runs": len(dr), "why": why})
        if why:
            continue
        wins = [(r, w) for r in dr for w in r.detection["windows"] if isinstance(w, dict)]
        for t in sorted({str(w.get("type", "")) for _, w in wins}):
            doc["by_type"].append({"estimator": e, "type": t,
                                   **window_stats([w for _, w in wins if str(w.get("type", "")) == t])})
        for fam in fams:
            fd = [r for r in dr if r.family == fam]
            if not fd:
                continue
            doc["by_family"].append({"estimator": e, "family": fam, "runs": len(fd),
                                     **window_stats([w for r, w in wins if r.family == fam]),
                                     **false_alarm_stats([r.detection for r in fd])})
        doc["overall"].append({"estimator": e, "runs": len(dr), **window_stats([w for _, w in wins]),
                               **false_alarm_stats([r.detection for r in dr])})
    return doc


def resilience_rows(res, runs, fams, paper_by_family):
    """With the campaign key `resilience`: per estimator, family and run label the ATE against
    the baseline of each pass (median, min, max over seeds), off beside on, and on / off of the
    medians. None without the key."""
    values = [str(r.row["resilience"]) for r in runs if r.row.get("resilience")]
    if not res.get("resilience") and not values:
        return None
    rows = []
    names = []
    for r in runs:
        if r.estimator_name not in names:
            names.append(r.estimator_name)
    for name in names:
        nr = [r for r in runs if r.estimator_name == name]
        for fam, lab, rr, _ in label_groups(nr, fams, paper_by_family):
            row = {"estimator": name, "family": fam, "label": lab}
            for v in ("off", "on"):
                vr = [r for r in rr if str(r.row.get("resilience") or "") == v]
                med, lo, hi = median_over_seeds(vr, "ate_vs_baseline_m")
                row[v] = {"seeds": len(vr), "ate_vs_baseline_m": nan_none(med),
                          "min_m": nan_none(lo), "max_m": nan_none(hi)}
            a, b = row["off"]["ate_vs_baseline_m"], row["on"]["ate_vs_baseline_m"]
            row["on_over_off"] = b / a if a is not None and b is not None and a > 0 else None
            rows.append(row)
    return {"values": sorted(set(values)), "rows": rows}


def write_summary(out, runs, ests, fams, findings, paper_by_family, setup, detection, resilience):
    """report/summary.json: per estimator, family and run label our ATE against the estimator's
    own baseline (median, min, max over seeds) beside the paper's, how the runs ended, and each
    estimator's findings' verdicts (scripts/results.py reads it); the fault monitors'
    detections (`detection`, see detection_summary) and, with the campaign key `resilience`,
    the ATE of each run label with the mitigation off beside on (`resilience`)."""
    rows = []
    for e in ests:
        er = [r for r in runs if r.estimator == e]
        for fam, lab, rr, prow in label_groups(er, fams, paper_by_family):
            med, lo, hi = median_over_seeds(rr, "ate_vs_baseline_m")
            paper_ate = float(prow["ate_m"]) if prow and prow.get("ate_m") is not None else None
            rows.append({"estimator": e, "family": fam, "label": lab,
                         "ate_vs_baseline_m": nan_none(med),
                         "min_m": nan_none(lo),
                         "max_m": nan_none(hi),
                         "paper_ate_m": paper_ate,
                         "status": status_text(rr),
                         **({"init": starts_text(rr)} if starts_text(rr) else {}),
                         "pose_coverage": nan_none(median_over_seeds(rr, "pose_coverage")[0]),
                         "first_pose_s": nan_none(median_over_seeds(rr, "first_pose_s")[0])})
    doc = {"estimators": ests, "init": setup["init"], "frontend": setup["frontend"],
           "families": rows,
           "findings": [{"estimator": e, "finding": f, "verdict": v, "why": w}
                        for e in ests for f, v, w in findings[e]],
           "detection": detection}
    if resilience is not None:
        doc["resilience"] = resilience["rows"]
    with open(os.path.join(out, "summary.json"), "w") as fh:
        json.dump(doc, fh, indent=1)
        fh.write("\n")


def img_tag(png):
    with open(png, "rb") as f:
        b64 = base64.b64encode(f.read()).decode()
    return f'<img alt="{html.escape(os.path.basename(png))}" src="data:image/png;base64,{b64}">'


VERDICT_CLASS = {"reproduced": "ok", "not reproduced": "no", "not testable": "part"}


def estimator_how(spec):
    """How an estimator of results.json `estimators` runs, for the page."""
    if spec.get("internal"):
        return "vifault's MSCKF, with the campaign's initialization and frontend"
    cmd = " ".join(str(c) for c in spec.get("command") or [])
    where = f" ({spec['file']})" if spec.get("file") else ""
    return f"{cmd}{where}, timeout {spec.get('timeout_s', '–')} s"


def estimator_specs(res, runs, ests):
    """Each estimator's entry of results.json `estimators` (an internal one if it has none)."""
    by_name = {e.get("name"): e for e in res.get("estimators") or [] if isinstance(e, dict)}
    specs = {}
    for e in ests:
        name = next(r.estimator_name for r in runs if r.estimator == e)
        specs[e] = by_name.get(name, {"internal": name == "internal"})
    return specs


def fmt_ms(v):
    return fmt_num(v, "{:.1f} ms", 1.0)


def fmt_ratio(v):
    return fmt_num(v, "{:.3g}", 1.0)


def fmt_rate(v):
    return fmt_num(v, "{:.2f}", 1.0)


def detection_cells(row):
    return (f"<td>{row['windows']}</td><td>{row['detected']}</td><td>{fmt_frac(row['recall'])}</td>"
            f"<td>{fmt_ms(row['latency_ms_median'])}</td><td>{fmt_ms(row['latency_ms_p90'])}</td>"
            f"<td>{fmt_s(row['time_to_clear_s_median'])}</td><td>{fmt_frac(row['kind_accuracy'])}</td>")


def false_alarm_cells(row):
    return (f"<td>{row['false_alarms']}</td><td>{fmt_s(row['false_alarm_s'])}</td>"
            f"<td>{fmt_s(row['fault_free_s'])}</td><td>{fmt_rate(row['false_alarms_per_min'])}</td>")


DET_HEADER = ("<th>fault windows</th><th>detected</th><th>recall</th><th>latency (median)</th>"
              "<th>latency (p90)</th><th>time to clear (median)</th><th>kind accuracy</th>")


def detection_html(detection, multi):
    """The fault monitors' detections: a table per fault type, one per family with the false
    alarms (and a row over all families); with several estimators a first column names the
    estimator, and one without detections says why in its row. Without any run's detection
    section, a one-line note instead."""
    h = ["<h2>Fault detection</h2>"]
    have = [g for g in detection["estimators"] if not g["why"]]
    if not have:
        h.append("<p id='detection-none' class='na'>No fault detections to show: no faulted run's "
                 "metrics.json has a detection section (a campaign from before the fault monitors, "
                 "or estimators without them).</p>")
        return h
    h.append("<p>The fault monitors' detection intervals scored against the fault log "
             "(runs/&lt;run&gt;/metrics.json <code>detection</code>, docs/metrics.md), pooled over the "
             "faulted runs" + (" of each estimator" if multi else "") + ": a fault window per fault and "
             "stream, recall = detected / windows, latency from the window's start to the first matching "
             "onset and time to clear from its end to the last offset (over the detected windows), kind "
             "accuracy = detected windows whose suspected kind is the fault's type / detected. False alarms: "
             "intervals that match no fault window, their seconds, the fault-free time, and false alarms "
             "per fault-free minute (sum of intervals / sum of fault-free minutes).</p>")
    est_th = "<th>estimator</th>" if multi else ""
    est_td = (lambda e: f"<td>{html.escape(e)}</td>") if multi else (lambda e: "")
    h.append(f"<table id='detection-type'><tr>{est_th}<th>fault type</th>{DET_HEADER}</tr>")
    for g in detection["estimators"]:
        e = g["estimator"]
        if g["why"]:
            h.append(f"<tr>{est_td(e)}<td colspan='8' class='na'>{html.escape(g['why'])}</td></tr>")
            continue
        for row in detection["by_type"]:
            if row["estimator"] == e:
                h.append(f"<tr>{est_td(e)}<td>{html.escape(row['type'])}</td>{detection_cells(row)}</tr>")
    h.append("</table>")
    h.append(f"<table id='detection-family'><tr>{est_th}<th>family</th><th>runs</th>{DET_HEADER}"
             "<th>false alarms</th><th>false-alarm time</th><th>fault-free time</th>"
             "<th>false alarms per fault-free min</th></tr>")
    for g in detection["estimators"]:
        e = g["estimator"]
        if g["why"]:
            h.append(f"<tr>{est_td(e)}<td colspan='13' class='na'>{html.escape(g['why'])}</td></tr>")
            continue
        for row in detection["by_family"]:
            if row["estimator"] == e:
                h.append(f"<tr>{est_td(e)}<td>{html.escape(row['family'])}</td><td>{row['runs']}</td>"
                         f"{detection_cells(row)}{false_alarm_cells(row)}</tr>")
        for row in detection["overall"]:
            if row["estimator"] == e:
                h.append(f"<tr>{est_td(e)}<td>all families</td><td>{row['runs']}</td>"
                         f"{detection_cells(row)}{false_alarm_cells(row)}</tr>")
    h.append("</table>")
    return h


def resilience_html(resilience):
    """With the campaign key `resilience`: one table, per family and run label the ATE against
    the baseline of its pass with the mitigation off beside on (median over seeds, min-max)."""
    h = ["<h2>Mitigation off and on</h2>"]
    if not ("off" in resilience["values"] and "on" in resilience["values"]):
        h.append("<p id='resilience-none' class='na'>The campaign ran one resilience pass ("
                 + html.escape(", ".join(resilience["values"]) or "none") + "): nothing to compare.</p>")
        return h
    names = []
    for row in resilience["rows"]:
        if row["estimator"] not in names:
            names.append(row["estimator"])
    est_th = "<th>estimator</th>" if len(names) > 1 else ""
    h.append("<p>ATE against the fault-free baseline of the same pass, the unprotected filter "
             "(resilience off) beside the protected one (on); median over seeds, min-max; on / off of "
             "the medians.</p>"
             f"<table id='resilience'><tr>{est_th}<th>family</th><th>run</th><th>seeds</th>"
             "<th>ATE vs baseline, off</th><th>ATE vs baseline, on</th><th>on / off</th></tr>")

    def cell(c):
        spread = (f" ({fmt_m(c['min_m'])}–{fmt_m(c['max_m'])})"
                  if c["seeds"] > 1 and c["ate_vs_baseline_m"] is not None else "")
        return f"<td>{fmt_m(c['ate_vs_baseline_m'])}{spread}</td>"
    for row in resilience["rows"]:
        est_td = f"<td>{html.escape(row['estimator'])}</td>" if len(names) > 1 else ""
        seeds = max(row["off"]["seeds"], row["on"]["seeds"])
        h.append(f"<tr>{est_td}<td>{html.escape(row['family'])}</td><td>{html.escape(row['label'])}</td>"
                 f"<td>{seeds}</td>{cell(row['off'])}{cell(row['on'])}<td>{fmt_ratio(row['on_over_off'])}</td></tr>")
    h.append("</table>")
    return h


def write_html(out, res, runs, ests, fams, figures, findings, paper_by_family, setup, detection, resilience):
    multi = len(ests) > 1
    specs = estimator_specs(res, runs, ests)
    external = [e for e in ests if not specs[e].get("internal")]
    h = ["<!DOCTYPE html><html><head><meta charset='utf-8'>",
         f"<title>vifault campaign {html.escape(res.get('campaign') or '')}</title>",
         "<style>body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}"
         "table{border-collapse:collapse;font-size:12px}td,th{border:1px solid #ccc;padding:2px 6px}"
         "img{max-width:100%}.ok{color:#080}.no{color:#a00}.part{color:#a60}.na{color:#888}"
         ".why{color:#444;font-size:11px}table.est td{white-space:nowrap}</style></head><body>",
         f"<h1>vifault campaign: {html.escape(res.get('campaign') or '')}</h1>",
         f"<p>{html.escape(res.get('description') or '')}</p>",
         f"<p id='setup'>Initialization <b>{html.escape(str(setup['init']))}</b>, frontend "
         f"<b>{html.escape(str(setup['frontend']))}</b>"
         + (" (those of the internal estimator; an external estimator reads the sequence folder and "
            "starts as its own command says)" if external else "") + "." +
         (" Some families start otherwise (column <i>start</i> of the results: <i>truth</i> is the "
          "ground-truth pose, velocity and zero biases at the first camera frame, <i>own</i> an external "
          "estimator's own start); each such run is scored against a fault-free baseline started the "
          "same way." if any(r.init is not None for r in runs) else "") + "</p>"]
    if multi or external:
        h.append("<h2>Estimators</h2><table><tr><th>estimator</th><th>runs ok</th><th>how it runs</th></tr>")
        for e in ests:
            er = [r for r in runs if r.estimator == e]
            n_ok = sum(1 for r in er if r.status == "ok")
            spec = specs[e]
            h.append(f"<tr><td>{html.escape(e)}</td><td>{n_ok}/{len(er)}</td>"
                     f"<td>{html.escape(estimator_how(spec))}</td></tr>")
        h.append("</table>")
    h.append("<h2>The paper's findings, on our data</h2>")
    if not multi:
        h.append("<table><tr><th>finding</th><th>verdict</th><th>why</th></tr>")
        for f, v, why in findings[ests[0]]:
            cls = VERDICT_CLASS.get(v, "part")
            h.append(f"<tr><td>{html.escape(f)}</td><td class='{cls}'>{v}</td><td>{html.escape(why)}</td></tr>")
        h.append("</table>")
    else:
        h.append("<p>Each estimator's verdicts on its own runs, each run against that estimator's own "
                 "baseline. No data: the runs the finding needs gave that estimator no numbers.</p>")
        h.append("<table id='findings'><tr><th>finding</th>" +
                 "".join(f"<th>{html.escape(e)}</th>" for e in ests) + "</tr>")
        order = []
        for e in ests:
            for f, _, _ in findings[e]:
                if f not in order:
                    order.append(f)
        if not order:
            h.append("<tr><td colspan='%d' class='na'>none of the findings can be checked on these "
                     "families</td></tr>" % (1 + len(ests)))
        for f in order:
            cells = []
            for e in ests:
                got = next(((v, why) for ff, v, why in findings[e] if ff == f), None)
                if got is None:
                    cells.append("<td class='na'>no data</td>")
                else:
                    v, why = got
                    cells.append(f"<td class='{VERDICT_CLASS.get(v, 'part')}'>{v}"
                                 f"<div class='why'>{html.escape(why)}</div></td>")
            h.append(f"<tr><td>{html.escape(f)}</td>{''.join(cells)}</tr>")
        h.append("</table>")
    with_start = any(r.init is not None for r in runs)
    start_th = "<th>start</th>" if with_start else ""
    if not multi:
        h.append("<h2>Results beside the paper</h2><table><tr><th>family</th><th>run</th>" + start_th + "<th>seeds</th>"
                 "<th>ATE vs baseline (median)</th><th>RPE vs baseline</th><th>ATE vs truth</th>"
                 "<th>paper ATE</th><th>paper RPE</th><th>diverged</th></tr>")
    else:
        h.append("<h2>Results beside the paper</h2>"
                 "<p>One column group per estimator: ATE against that estimator's own fault-free baseline "
                 "(median over seeds, min-max), how its runs ended, its pose coverage (the fraction of camera "
                 "times with a pose within one frame period) and the time from the first camera frame to its "
                 "first pose (medians over seeds).</p>"
                 "<div style='overflow-x:auto'><table class='est'><tr><th rowspan='2'>family</th><th rowspan='2'>run</th>" +
                 start_th.replace("<th>", "<th rowspan='2'>") + "<th rowspan='2'>seeds</th>" +
                 "".join(f"<th colspan='4'>{html.escape(e)}</th>" for e in ests) +
                 "<th rowspan='2'>paper ATE</th><th rowspan='2'>paper RPE</th></tr><tr>" +
                 "<th>ATE vs baseline</th><th>status</th><th>coverage</th><th>first pose</th>" * len(ests) +
                 "</tr>")
    for fam, lab, rr, prow in label_groups(runs, ["baseline"] + fams, paper_by_family):
        start_td = f"<td>{html.escape(starts_text(rr))}</td>" if with_start else ""
        pa = pr = "–"
        if prow is not None:
            pa = fmt_m(prow.get("ate_m"))
            pr = fmt_m(prow.get("rpe_m"))
        if not multi:
            a = median_over_seeds(rr, "ate_vs_baseline_m")
            rp = median_over_seeds(rr, "rpe_vs_baseline_m")[0]
            at = median_over_seeds(rr, "ate_m")[0]
            spread = f" ({fmt_m(a[1])}–{fmt_m(a[2])})" if len(rr) > 1 else ""
            div = sum(1 for r in rr if r.row.get("diverged"))
            h.append(f"<tr><td>{html.escape(fam)}</td><td>{html.escape(lab)}</td>{start_td}<td>{len(rr)}</td>"
                     f"<td>{fmt_m(a[0])}{spread}</td><td>{fmt_m(rp)}</td><td>{fmt_m(at)}</td>"
                     f"<td>{pa}</td><td>{pr}</td><td>{div}/{len(rr)}</td></tr>")
            continue
        cells = []
        n_seeds = 0
        for e in ests:
            er = [r for r in rr if r.estimator == e]
            n_seeds = max(n_seeds, len(er))
            a = median_over_seeds(er, "ate_vs_baseline_m")
            spread = f" ({fmt_m(a[1])}–{fmt_m(a[2])})" if len(er) > 1 and not math.isnan(a[0]) else ""
            st = status_text(er) if er else "–"
            cells.append(f"<td>{fmt_m(a[0])}{spread}</td><td class='{'ok' if st == 'ok' else 'no'}'>"
                         f"{html.escape(st)}</td>"
                         f"<td>{fmt_frac(median_over_seeds(er, 'pose_coverage')[0])}</td>"
                         f"<td>{fmt_s(median_over_seeds(er, 'first_pose_s')[0])}</td>")
        h.append(f"<tr><td>{html.escape(fam)}</td><td>{html.escape(lab)}</td>{start_td}<td>{n_seeds}</td>"
                 f"{''.join(cells)}<td>{pa}</td><td>{pr}</td></tr>")
    h.append("</table></div>" if multi else "</table>")
    bad = [r for r in runs if r.status != "ok"]
    if bad or multi:
        h.append("<h2>Runs that did not end ok</h2>")
        if not bad:
            h.append("<p>Every run ended ok.</p>")
        else:
            h.append("<p>Their metrics are empty; the detail is the estimator runner's "
                     "(runs/&lt;run&gt;/estimator.json, its output in estimator.log).</p>"
                     "<table id='status'><tr><th>estimator</th><th>run</th><th>status</th><th>detail</th></tr>")
            for r in bad:
                h.append(f"<tr><td>{html.escape(r.estimator)}</td><td>{html.escape(r.id)}</td>"
                         f"<td class='no'>{html.escape(r.status)}</td><td>{html.escape(r.detail())}</td></tr>")
            h.append("</table>")
    if resilience is not None:
        h.extend(resilience_html(resilience))
    h.extend(detection_html(detection, multi))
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


def run():
    """main() with every failure as one `vifault: error:` line and no traceback: a file of the
    campaign folder that cannot be used exits 2, an output that cannot be written 1, anything
    else (a fault of this script) 1 with the exception (the traceback with VIFAULT_DEBUG=1)."""
    try:
        main()
        sys.stdout.flush()
    except InputProblem as e:
        die(str(e))
    except BrokenPipeError:
        # stdout closed early (`vifault report DIR | head -0`): the report is written; say
        # nothing more, and let no flush at exit raise again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except OSError as e:
        die(f"{e.filename or 'report'}: cannot write: {e.strerror or e}", 1)
    except Exception as e:  # noqa: BLE001 - the contract is one line, never a traceback
        if os.environ.get("VIFAULT_DEBUG"):
            raise
        die(f"report: cannot make the report of {sys.argv[1:2]}: {type(e).__name__}: {e}", 1)


if __name__ == "__main__":
    run()

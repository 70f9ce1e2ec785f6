#!/usr/bin/env python3
"""Summary of a random fault study (a campaign with the key `random` and `resilience` off and
on): per drawn plan its faults, the ATE against truth unprotected and protected, and the fault
monitors' recall, kind accuracy and false alarms on the protected run; then the totals the
acceptance of a random study reads (worst ATE with mitigation, runs worse with mitigation than
without, recall, false alarms). Usage: random_study.py OUT [--json FILE]"""
import argparse
import json
import os
import sys


def load(path):
    with open(path) as f:
        return json.load(f)


def describe(params):
    out = []
    for f in params.get("faults", []):
        sev = ", ".join("%s %g" % (k, v) for k, v in f.items()
                        if k not in ("type", "start_s", "duration_s") and isinstance(v, (int, float)))
        out.append("%s %.2f+%.2f s%s" % (f["type"], f["start_s"], f["duration_s"],
                                          (" (" + sev + ")") if sev else ""))
    return "; ".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", help="the campaign's output folder")
    ap.add_argument("--json", help="also write the per-plan rows and totals here")
    a = ap.parse_args()
    res = load(os.path.join(a.out, "results.json"))
    by_plan = {}
    for r in res["runs"]:
        if r["family"] != "random":
            continue
        by_plan.setdefault(r["label"], {})[r.get("resilience", "")] = r
    rows = []
    for label in sorted(by_plan):
        runs = by_plan[label]
        off, on = runs.get("off"), runs.get("on")
        if off is None or on is None:
            sys.exit("random_study.py: %s: needs the runs with resilience off and on" % label)
        m = load(os.path.join(a.out, "runs", "resilience-on_random_" + label, "metrics.json"))
        det = m.get("detection", {})
        o = det.get("overall", {})
        rows.append({
            "plan": label, "faults": on["params"].get("faults", []),
            "ate_off_m": off["ate_m"], "ate_on_m": on["ate_m"],
            "windows": o.get("windows", 0), "detected": o.get("detected", 0),
            "kind_accuracy": o.get("kind_accuracy"),
            "false_alarms": det.get("false_alarms", {}).get("count", 0),
        })
    if not rows:
        sys.exit("random_study.py: %s has no runs of the family 'random'" % a.out)

    def num(v):
        return v if isinstance(v, (int, float)) else float("inf")

    print("| plan | faults | ATE off [mm] | ATE on [mm] | detected | kind | false alarms |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print("| %s | %s | %.1f | %.1f | %d/%d | %s | %d |" % (
            r["plan"], describe({"faults": r["faults"]}), 1e3 * num(r["ate_off_m"]),
            1e3 * num(r["ate_on_m"]), r["detected"], r["windows"],
            "-" if r["kind_accuracy"] is None else "%.2f" % r["kind_accuracy"], r["false_alarms"]))
    worst = max(rows, key=lambda r: num(r["ate_on_m"]))
    # Worse with mitigation: at all, and beyond run-to-run noise (5 % + 1 mm).
    worse_any = [r for r in rows if num(r["ate_on_m"]) > num(r["ate_off_m"])]
    worse = [r for r in rows if num(r["ate_on_m"]) > num(r["ate_off_m"]) * 1.05 + 1e-3]
    windows = sum(r["windows"] for r in rows)
    detected = sum(r["detected"] for r in rows)
    totals = {
        "plans": len(rows),
        "worst_ate_on_m": num(worst["ate_on_m"]), "worst_plan": worst["plan"],
        "plans_over_5cm_on": sum(1 for r in rows if num(r["ate_on_m"]) > 0.05),
        "plans_worse_with_mitigation": [r["plan"] for r in worse],
        "plans_any_worse_with_mitigation": [r["plan"] for r in worse_any],
        "windows": windows, "detected": detected,
        "recall": detected / windows if windows else None,
        "false_alarms": sum(r["false_alarms"] for r in rows),
        "plans_with_false_alarms": sum(1 for r in rows if r["false_alarms"] > 0),
    }
    print()
    print("plans %d; worst ATE with mitigation %.1f mm (%s); over 5 cm: %d; worse with mitigation "
          "than without: %d %s, by more than 5 %% + 1 mm: %d %s; recall %s (%d of %d windows); "
          "false alarms %d in %d plans" % (
              totals["plans"], 1e3 * totals["worst_ate_on_m"], totals["worst_plan"],
              totals["plans_over_5cm_on"], len(worse_any), totals["plans_any_worse_with_mitigation"],
              len(worse), totals["plans_worse_with_mitigation"],
              "-" if totals["recall"] is None else "%.3f" % totals["recall"], detected, windows,
              totals["false_alarms"], totals["plans_with_false_alarms"]))
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"rows": rows, "totals": totals}, f, indent=2)
            f.write("\n")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Markdown table of `otdf train` run directories grouped by method (the directory name up to
"-seed"): final and best normalized target score, final source-env score, mean dataset
log-likelihood of the policy (first and last logged value), wall time per run.
mean +- std over seeds, std = sample std (n - 1); "n/a" for one seed.

--at-step N reads every run at its evaluation of step N instead (final = that evaluation, best =
the best up to it), so runs of different lengths compare at one step.

Usage: scripts/summarize_runs.py RUN_DIR... [--label NAME] [--at-step N]"""
import argparse
import csv
import json
import math
import os
import sys
from collections import OrderedDict


def stats(xs):
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    if not xs:
        return "n/a"
    m = sum(xs) / len(xs)
    if len(xs) < 2:
        return f"{m:.2f} +- n/a"
    s = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1))
    return f"{m:.2f} +- {s:.2f}"


def read_run(d):
    with open(os.path.join(d, "summary.json")) as f:
        s = json.load(f)
    with open(os.path.join(d, "progress.csv")) as f:
        rows = list(csv.DictReader(f))
    lp = [float(r["mean_log_prob"]) for r in rows if r.get("mean_log_prob") not in (None, "", "nan")]
    lp = [x for x in lp if math.isfinite(x)]
    return s, rows, lp


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--label", default="")
    ap.add_argument("--at-step", type=int, default=None)
    a = ap.parse_args()
    groups = OrderedDict()
    for d in a.runs:
        name = os.path.basename(os.path.normpath(d)).split("-seed")[0]
        s, rows, lp = read_run(d)
        if a.at_step is not None:
            upto = [r for r in rows if int(float(r["step"])) <= a.at_step]
            if not upto or int(float(upto[-1]["step"])) != a.at_step:
                print(f"{d}: no evaluation at step {a.at_step}", file=sys.stderr)
                return 1
            s = dict(s, steps=a.at_step, final_target_score=float(upto[-1]["target_score"]),
                     best_target_score=max(float(r["target_score"]) for r in upto),
                     final_source_score=float(upto[-1]["source_score"]), wall_time_s=float(upto[-1]["wall_s"]))
            lp = [float(r["mean_log_prob"]) for r in upto if r.get("mean_log_prob") not in (None, "", "nan")]
            lp = [x for x in lp if math.isfinite(x)]
        groups.setdefault(name, []).append((s, rows, lp))
    print(f"| method{(' (' + a.label + ')') if a.label else ''} | seeds | steps | final target score | best target score "
          "| final source-env score | mean log-likelihood (first, last eval) | wall time per run |")
    print("|---|---|---|---|---|---|---|---|")
    for name, runs in groups.items():
        steps = sorted({r[0]["steps"] for r in runs})
        first = [r[2][0] for r in runs if r[2]]
        last = [r[2][-1] for r in runs if r[2]]
        wall = [r[0]["wall_time_s"] for r in runs if r[0].get("wall_time_s") is not None]
        print(f"| {name} | {len(runs)} | {'/'.join(map(str, steps))} "
              f"| {stats([r[0]['final_target_score'] for r in runs])} "
              f"| {stats([r[0]['best_target_score'] for r in runs])} "
              f"| {stats([r[0]['final_source_score'] for r in runs])} "
              f"| {(stats(first) + ', ' + stats(last)) if first else 'n/a'} "
              f"| {sum(wall) / len(wall):.0f} s |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

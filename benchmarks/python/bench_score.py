#!/usr/bin/python3
"""otdf.score against POT from Python, on the 10000 x 5000 problem of docs/performance.md, in one
run; prints JSON {case: seconds, ...} on stdout.

    PYTHONPATH=build/python /usr/bin/python3 benchmarks/python/bench_score.py [--n 10000 --m 5000]

Inputs: benchmarks/compare_pot.py's recipe (X n x 40, Y m x 40 standard normal from numpy's
default_rng(7), the cosine cost scaled by its max, reg = 0.05 x mean scaled cost, uniform
weights). Cases:
  otdf.score           the whole OTDF score from the feature matrices (cost, scaling, epsilon,
                       kernel, exactly 100 iterations, -sum_j P_ij C_ij), one chunk;
  pot/<method>         ot.sinkhorn(a, b, M, reg, method, numItermax=100, stopThr=0) on the
                       precomputed scaled cost M (the solver call only, as compare_pot.py);
  pot/<method>+score   that call plus what the score needs around it in numpy: the cosine
                       cost, its scaling and -sum_j P_ij C_ij (the same work as otdf.score).
The scores of each POT method are checked against otdf's (max relative difference reported).
"""
import argparse
import json
import sys
import time

import numpy as np
import ot

import otdf


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def pot_score(x, y, method):
    """The OTDF score with numpy + POT (what a Python user writes without otdf); also returns
    the seconds of the ot.sinkhorn call alone."""
    nx, ny = np.linalg.norm(x, axis=1), np.linalg.norm(y, axis=1)
    c = 1.0 - (x @ y.T) / (nx[:, None] * ny[None, :] + 1e-8)
    ct = c / c.max()
    solve_s, p = timed(lambda: ot.sinkhorn([], [], ct, 0.05 * ct.mean(), method=method, numItermax=100,
                                           stopThr=0.0, warn=False))
    return -(p * c).sum(axis=1), solve_s


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10000)
    ap.add_argument("--m", type=int, default=5000)
    ap.add_argument("--d", type=int, default=40)
    ap.add_argument("--methods", default="sinkhorn,sinkhorn_log", help="POT methods (comma-separated)")
    ap.add_argument("--threads", type=int, default=0, help="otdf threads (0 = all)")
    args = ap.parse_args()

    rng = np.random.default_rng(7)
    x, y = rng.standard_normal((args.n, args.d)), rng.standard_normal((args.m, args.d))
    res = {"shape": [args.n, args.m, args.d], "threads": args.threads, "cpu": cpu_name()}
    t, s = timed(lambda: otdf.score(x, y, chunk=0, max_iterations=100, threshold=0.0, threads=args.threads,
                                  kernel_precision="double"))  # POT's precision
    res["otdf.score"] = t
    for method in filter(None, args.methods.split(",")):
        res[f"pot/{method}+score"], (ref, res[f"pot/{method}"]) = timed(lambda: pot_score(x, y, method))
        res[f"max_rel_diff/{method}"] = float(np.max(np.abs(s - ref) / np.abs(ref)))
        res[f"speedup/{method}+score"] = res[f"pot/{method}+score"] / res["otdf.score"]
    json.dump(res, sys.stdout, indent=2)
    print()


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            return next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        return "unknown"


if __name__ == "__main__":
    main()

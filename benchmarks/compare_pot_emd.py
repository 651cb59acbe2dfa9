#!/usr/bin/python3
"""Times POT's exact solver ot.emd on the inputs of the otdf benchmark ot/exact/2000x1000x40.

Recipe (same distribution as benchmarks/bench_exact.cpp, not the same random stream):
  X ~ N(0, I) of shape (n, d), Y ~ N(0, I) of shape (m, d), n=2000, m=1000, d=40;
  cosine cost C_ij = 1 - <x_i, y_j> / (|x_i| |y_j|), one GEMM on L2-normalised rows;
  max_cost scaling M = C / max(C); uniform marginals a = 1/n, b = 1/m.
As in the C++ benchmark, one timed repetition = building M + one full ot.emd solve.
numItermax = 1e7 so that the solver always reaches optimality.

Usage: /usr/bin/python3 benchmarks/compare_pot_emd.py [--repeats R] [--large]
Prints JSON {"ot/exact/2000x1000x40": seconds} (wall clock, the median over R repetitions);
--large also times 10000x5000x40 once. Per-run wall and CPU times go to stderr (run with
OMP_NUM_THREADS=1; CPU time is the fairer number on a loaded machine).
"""
import argparse
import json
import sys
import time

import numpy as np
import ot


def cosine_cost(x, y):
    xn = x / np.linalg.norm(x, axis=1, keepdims=True)
    yn = y / np.linalg.norm(y, axis=1, keepdims=True)
    c = 1.0 - xn @ yn.T
    return c / c.max()


def time_emd(n, m, d, seed):
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((n, d))
    y = rng.standard_normal((m, d))
    a = np.full(n, 1.0 / n)
    b = np.full(m, 1.0 / m)
    t0, c0 = time.perf_counter(), time.process_time()
    M = cosine_cost(x, y)
    G, log = ot.emd(a, b, M, numItermax=int(1e7), log=True)
    elapsed, cpu = time.perf_counter() - t0, time.process_time() - c0
    if log["warning"] is not None:
        print("warning:", log["warning"], file=sys.stderr)
    print(f"{n}x{m}x{d}: cost {log['cost']:.12f}, {elapsed:.3f} s wall, {cpu:.3f} s CPU",
          file=sys.stderr)
    return elapsed


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--large", action="store_true")
    args = parser.parse_args()
    times = [time_emd(2000, 1000, 40, seed) for seed in range(args.repeats)]
    result = {"ot/exact/2000x1000x40": float(np.median(times))}
    if args.large:
        result["ot/exact/10000x5000x40"] = time_emd(10000, 5000, 40, 0)
    print(json.dumps(result))


if __name__ == "__main__":
    main()

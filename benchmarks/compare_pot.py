#!/usr/bin/python3
"""Time POT on the inputs of the otdf OT benchmarks and print JSON {name: seconds}.

Run with the system python that has python3-pot:

    /usr/bin/python3 benchmarks/compare_pot.py [--otdf-bench build/bin/otdf_bench] [--repeat 1]

Inputs (same recipe as benchmarks/bench_sinkhorn.cpp, different generator): X (n x d) and
Y (m x d) with i.i.d. standard normal entries (numpy default_rng(7)), the cosine cost
C = 1 - <x,y>/(|x||y| + 1e-8), scaled C~ = C / max C (ott's scale_cost='max_cost'), and
reg = 0.05 * mean(C~) (ott 0.4.5's default epsilon), uniform weights a = 1/n, b = 1/m.
POT takes an absolute reg and no scaling, so it is called with M = C~ and reg = epsilon.
Building M is not part of the POT timings (the otdf benchmark includes its own preparation).

Every timed case is one function `case_<name>(inputs) -> seconds`; add new cases (e.g. ot.emd)
the same way and list them in CASES. With --otdf-bench the otdf benchmarks are run in the same
invocation and their real times are added under "otdf:<benchmark name>".
"""
import argparse
import json
import subprocess
import sys
import time

import numpy as np
import ot


def make_inputs(n, m, d, seed=7):
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((n, d))
    y = rng.standard_normal((m, d))
    nx = np.linalg.norm(x, axis=1)
    ny = np.linalg.norm(y, axis=1)
    c = 1.0 - (x @ y.T) / (nx[:, None] * ny[None, :] + 1e-8)
    c_scaled = c / c.max()
    return {
        "a": np.full(n, 1.0 / n),
        "b": np.full(m, 1.0 / m),
        "M": c_scaled,
        "C": c,
        "reg": 0.05 * c_scaled.mean(),
        "shape": (n, m, d),
    }


def timed(fn):
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def case_pot_sinkhorn_log(inp):
    """ot.sinkhorn(method='sinkhorn_log'), 100 iterations (stopThr=0 is never reached)."""
    return timed(lambda: ot.sinkhorn(inp["a"], inp["b"], inp["M"], inp["reg"], method="sinkhorn_log",
                                     numItermax=100, stopThr=0.0, warn=False))


def case_pot_sinkhorn(inp):
    """ot.sinkhorn(method='sinkhorn') (kernel / Sinkhorn-Knopp), 100 iterations."""
    return timed(lambda: ot.sinkhorn(inp["a"], inp["b"], inp["M"], inp["reg"], method="sinkhorn",
                                     numItermax=100, stopThr=0.0, warn=False))


CASES = {
    "pot/sinkhorn_log": case_pot_sinkhorn_log,
    "pot/sinkhorn": case_pot_sinkhorn,
}


def run_otdf(bench, pattern):
    out = subprocess.run([bench, "--benchmark_filter=" + pattern, "--benchmark_format=json"],
                         check=True, capture_output=True, text=True).stdout
    result = {}
    benchmarks = json.loads(out)["benchmarks"] if out.strip() else []
    if not benchmarks:
        sys.stderr.write("compare_pot.py: no otdf benchmark matched '%s'\n" % pattern)
    for b in benchmarks:
        unit = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[b.get("time_unit", "ns")]
        result["otdf:" + b["name"].replace("/real_time", "")] = b["real_time"] * unit
    return result


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--n", type=int, default=10000)
    p.add_argument("--m", type=int, default=5000)
    p.add_argument("--d", type=int, default=40)
    p.add_argument("--repeat", type=int, default=1, help="runs per case; the minimum is reported")
    p.add_argument("--cases", default=",".join(CASES), help="comma-separated subset of: " + ",".join(CASES))
    p.add_argument("--otdf-bench", help="path to build/bin/otdf_bench to time in the same run")
    p.add_argument("--otdf-filter", default="^ot/sinkhorn(_cold)?(_f32kernel)?/10000x5000x40(/real_time)?$",
                   help="--benchmark_filter for otdf_bench (UseRealTime names end in /real_time)")
    args = p.parse_args()

    inp = make_inputs(args.n, args.m, args.d)
    shape = "%dx%dx%d" % (args.n, args.m, args.d)
    results = {}
    for name in args.cases.split(","):
        if name not in CASES:
            sys.exit("unknown case '%s' (known: %s)" % (name, ", ".join(CASES)))
        results[name + "/" + shape] = min(CASES[name](inp) for _ in range(args.repeat))
        sys.stderr.write("%s/%s: %.3f s\n" % (name, shape, results[name + "/" + shape]))
    if args.otdf_bench:
        results.update(run_otdf(args.otdf_bench, args.otdf_filter))
    print(json.dumps(results, indent=2, sort_keys=True))


if __name__ == "__main__":
    main()

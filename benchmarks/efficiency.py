#!/usr/bin/env python3
"""Issue 15's per-node efficiency ratios from one otdf_bench JSON run (docs/performance.md).

    build/bin/otdf_bench --benchmark_filter='^(core/fma_peak|core/read_bandwidth|nn/gemm_probe|nn/cvae_logprob_grad|ot/sinkhorn(_f32kernel)?(_20iter)?/10000|ot/sweep_phase)' \
        --benchmark_format=json > run.json
    /usr/bin/python3 benchmarks/efficiency.py run.json

Ratios are taken within the run, on wall time (the benchmarks' own counters) and, because the
machine may be shared, on CPU time as well: with OMP_NUM_THREADS=1 the main thread's CPU time
is the whole work and leaves out the time other processes held the core.
"""
import json
import sys

UNIT_MS = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}
PEAK, BW = "core/fma_peak/fp32", "core/read_bandwidth/400MB"
GEMM, CVAE = "nn/gemm_probe/2300x750x750", "nn/cvae_logprob_grad/230x10"
SK, SK32 = "ot/sinkhorn/10000x5000x40", "ot/sinkhorn_f32kernel/10000x5000x40"
SWEEPS, KERNEL_GB = 101, 0.4  # stored-kernel sweeps per solve, bytes of the double kernel
PHASES = ("fused", "dots", "column_update")  # ot/sweep_phase/*: one sweep on one thread


def seconds(bench, clock):
    return bench[clock] * UNIT_MS[bench["time_unit"]] / 1e3


def ratios(rows, clock):
    out = {}
    if PEAK in rows:
        peak = rows[PEAK]
        peak_gflop = peak["GFLOP/s"] * peak["wall_s_per_iter"]  # GFLOP of one iteration
        peak_rate = peak_gflop / seconds(peak, clock)
        out["fma_peak_GFLOP/s"] = peak_rate
        for name, key in ((GEMM, "gemm_probe/peak"), (CVAE, "cvae/peak")):
            if name in rows:
                out[key] = rows[name]["GFLOP"] / seconds(rows[name], clock) / peak_rate
    if BW in rows and SK in rows:
        bw = KERNEL_GB / seconds(rows[BW], clock)
        out["read_GB/s"] = bw
        out["sinkhorn/roofline"] = SWEEPS * KERNEL_GB / bw / seconds(rows[SK], clock)
    if SK in rows and SK32 in rows:
        out["f32kernel/double"] = seconds(rows[SK32], clock) / seconds(rows[SK], clock)
    # full (101 sweeps) and 20-iteration (21 sweeps) solves: per sweep and per solve, in ms
    for name, tag in ((SK, "double"), (SK32, "f32kernel")):
        short = name.replace("/10000", "_20iter/10000")
        if name in rows and short in rows:
            sweep = (seconds(rows[name], clock) - seconds(rows[short], clock)) / (SWEEPS - 21)
            out[f"{tag}_ms_per_sweep"] = 1e3 * sweep
            out[f"{tag}_ms_per_solve_besides_sweeps"] = 1e3 * (seconds(rows[short], clock) - 21 * sweep)
    # one sweep against the read roofline (meaningful with OMP_NUM_THREADS=1: the phases run on one thread)
    if BW in rows:
        for phase in PHASES:
            name = f"ot/sweep_phase/{phase}"
            if name in rows:
                out[f"sweep_{phase}/roofline"] = seconds(rows[BW], clock) / seconds(rows[name], clock)
        f32, f64 = "ot/sweep_phase/fused_f32", "ot/sweep_phase/fused"
        if f32 in rows and f64 in rows:
            out["sweep_f32/sweep_double"] = seconds(rows[f32], clock) / seconds(rows[f64], clock)
    return out


def main():
    run = json.load(open(sys.argv[1]))
    ctx = run["context"]
    rows = {b["name"].removesuffix("/real_time"): b for b in run["benchmarks"]}
    print(f"kernel_isa={ctx.get('kernel_isa')} host_cpu={ctx.get('host_cpu')} "
          f"load_avg={ctx.get('load_avg')} date={ctx.get('date')}")
    found = False
    for clock in ("real_time", "cpu_time"):
        r = ratios(rows, clock)
        found = found or bool(r)
        print(clock, {k: round(v, 3) for k, v in r.items()})
    if not found:
        sys.exit(f"{sys.argv[1]}: none of the benchmarks the ratios need is in this run (see the command in docs/performance.md)")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""`otdf score` over MPI ranks: wall time of the chunked protocol for 1, 2, ... ranks.

    /usr/bin/python3 benchmarks/bench_mpi_score.py --otdf build/bin/otdf [--rows 200000]
        [--target-rows 5000] [--ranks 1 2] [--threads 1] [--chunk 10000] [--out bench_mpi.json]
        [--session-per-rank]

Writes random HalfCheetah-shaped datasets (obs 17, act 6: 40 features [s, a, s']) to a scratch
directory, runs `mpirun -np R otdf score --threads T` for each R (one after another), checks
that every run wrote the same scores bit for bit, and prints (and writes with --out) JSON:
per run the wall time, the time per chunk and rank (wall x ranks / chunks), the CPU time of
all ranks (and per chunk: the cost a loaded machine inflates least), and the machine's load
average before and after (the machine may be shared: compare runs of one invocation).
"""
import argparse
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time

import h5py
import numpy as np


def write_dataset(path, rows, seed):
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(rows, 17)).astype(np.float32)
    with h5py.File(path, "w") as f:
        f["observations"] = obs
        f["actions"] = rng.uniform(-1, 1, size=(rows, 6)).astype(np.float32)
        f["next_observations"] = (obs + 0.1 * rng.normal(size=(rows, 17))).astype(np.float32)
        f["rewards"] = rng.normal(size=(rows,)).astype(np.float32)
        f["terminals"] = np.zeros((rows,), dtype=bool)


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def run(otdf, ranks, threads, src, tar, out, chunk, session_per_rank):
    cmd = ["mpirun", "-np", str(ranks), "--oversubscribe", "--bind-to", "none"]
    if os.geteuid() == 0:
        cmd.append("--allow-run-as-root")
    if session_per_rank:
        cmd += ["setsid", "-w"]
    cmd += [otdf, "score", "--source", src, "--target", tar, "--out", out, "--chunk", str(chunk),
            "--threads", str(threads), "--quiet"]
    load_before = os.getloadavg()[0]
    cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True)
    wall = time.perf_counter() - t0
    cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)  # the ranks are mpirun's children, waited for
    cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
    return wall, cpu, load_before, os.getloadavg()[0]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--otdf", default="build/bin/otdf")
    ap.add_argument("--rows", type=int, default=200000)
    ap.add_argument("--target-rows", type=int, default=5000)
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--chunk", type=int, default=10000)
    ap.add_argument("--out", help="also write the JSON here")
    ap.add_argument("--session-per-rank", action="store_true",
                    help="start each rank in its own session (setsid): with the kernel's autogroup scheduling "
                         "(/proc/sys/kernel/sched_autogroup_enabled) all processes of one session share one "
                         "CPU share, so on a loaded machine N ranks of one mpirun get no more CPU than one")
    a = ap.parse_args()
    if not shutil.which("mpirun"):
        sys.exit("bench_mpi_score: mpirun not found (Debian: openmpi-bin)")
    chunks = -(-a.rows // a.chunk)
    work = tempfile.mkdtemp(prefix="otdf-bench-mpi-")
    try:
        src, tar = os.path.join(work, "src.hdf5"), os.path.join(work, "tar.hdf5")
        write_dataset(src, a.rows, 1)
        write_dataset(tar, a.target_rows, 2)
        runs, reference = [], None
        for r in a.ranks:
            out = os.path.join(work, f"scores_{r}.hdf5")
            wall, cpu, before, after = run(os.path.abspath(a.otdf), r, a.threads, src, tar, out, a.chunk,
                                           a.session_per_rank)
            with h5py.File(out, "r") as f:
                cost = f["cost"][()].tobytes()
            reference = reference or cost
            runs.append({"name": f"mpi/score/{a.rows}x{a.target_rows}x40/ranks:{r}/threads:{a.threads}",
                         "ranks": r, "threads": a.threads, "wall_s": round(wall, 3),
                         "s_per_chunk_rank": round(wall * r / chunks, 4),
                         "cpu_s": round(cpu, 3), "cpu_s_per_chunk": round(cpu / chunks, 4),
                         "speedup_vs_first": round(runs[0]["wall_s"] / wall, 3) if runs else 1.0,
                         "same_scores_as_first": cost == reference,
                         "load_before": before, "load_after": after})
        result = {"context": {"date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "host": platform.node(),
                              "cpu": cpu_model(), "cores": os.cpu_count(), "rows": a.rows,
                              "target_rows": a.target_rows, "features": 40, "chunk": a.chunk, "chunks": chunks,
                              "session_per_rank": a.session_per_rank},
                  "runs": runs}
        text = json.dumps(result, indent=2)
        print(text)
        if a.out:
            with open(a.out, "w") as f:
                f.write(text + "\n")
        return 0 if all(x["same_scores_as_first"] for x in runs) else 1
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Independent reference for `otdf score`: the official make_otdf_cost.py semantics
(cosine cost, max_cost scaling, epsilon = 0.05 * mean(scaled cost), 100 Sinkhorn iterations,
chunks of CHUNK source rows solved against the whole target) computed with numpy and POT's
log-domain Sinkhorn, in float64.  Usage: reference_scores.py SRC.hdf5 TAR.hdf5 CHUNK OUT.npy [SCALE]
SCALE: max_cost (default) or median (numpy's median of each chunk's cost, as jnp.median).
Writes OUT.npy (scores) and OUT.eps.npy (each chunk's epsilon)."""
import sys

import h5py
import numpy as np
import ot


def features(path):
    with h5py.File(path, "r") as f:
        return np.concatenate([f["observations"][()], f["actions"][()], f["next_observations"][()]],
                              axis=1).astype(np.float64)


def cosine(x, y):
    nx = np.linalg.norm(x, axis=1)[:, None]
    ny = np.linalg.norm(y, axis=1)[None, :]
    return 1.0 - (x @ y.T) / (nx * ny + 1e-8)


def main():
    src, tar, chunk, out = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
    scale = sys.argv[5] if len(sys.argv) > 5 else "max_cost"
    xs, xt = features(src), features(tar)
    scores, epsilons = [], []
    for r0 in range(0, len(xs), chunk):
        c = cosine(xs[r0:r0 + chunk], xt)
        ct = c / (np.median(c) if scale == "median" else c.max())
        eps = 0.05 * ct.mean()
        epsilons.append(eps)
        a = np.full(len(ct), 1.0 / len(ct))
        b = np.full(len(xt), 1.0 / len(xt))
        p = ot.sinkhorn(a, b, ct, eps, method="sinkhorn_log", numItermax=100, stopThr=0.0)
        scores.append(-(p * c).sum(axis=1))
    np.save(out, np.concatenate(scores))
    np.save(out[:-4] + ".eps.npy" if out.endswith(".npy") else out + ".eps.npy", np.array(epsilons))


if __name__ == "__main__":
    main()

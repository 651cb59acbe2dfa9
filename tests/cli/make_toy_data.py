#!/usr/bin/env python3
"""Writes small D4RL-layout HDF5 files for CLI tests: make_toy_data.py OUT.hdf5 N SEED [variant]
variant: ok (default), nan (a NaN in observations row 3), nokey (no 'actions'), dims (obs dim 4)."""
import sys

import h5py
import numpy as np

out, n, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
variant = sys.argv[4] if len(sys.argv) > 4 else "ok"
rng = np.random.default_rng(seed)
od = 4 if variant == "dims" else 3
obs = rng.normal(size=(n, od)).astype(np.float32)
act = rng.uniform(-1, 1, size=(n, 2)).astype(np.float32)
nxt = (obs + 0.1 * rng.normal(size=(n, od))).astype(np.float32)
if variant == "nan":
    obs[3, 1] = np.nan
with h5py.File(out, "w") as f:
    f["observations"] = obs
    if variant != "nokey":
        f["actions"] = act
    f["next_observations"] = nxt
    f["rewards"] = rng.normal(size=(n, 1)).astype(np.float32)
    f["terminals"] = np.zeros((n,), dtype=bool)

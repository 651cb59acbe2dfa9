"""Helpers for the CLI tests: tiny D4RL-layout datasets (shapes of a Gym robot, random
content) and a tiny training config, so `otdf train` runs in seconds."""
import sys

import h5py
import numpy as np

DIMS = {"halfcheetah": (17, 6), "hopper": (11, 3), "walker2d": (17, 6), "ant": (111, 8)}


def dataset(path, robot, rows, seed):
    obs_dim, act_dim = DIMS[robot]
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(rows, obs_dim)).astype(np.float32)
    with h5py.File(path, "w") as f:
        f["observations"] = obs
        f["next_observations"] = (obs + 0.1 * rng.normal(size=obs.shape)).astype(np.float32)
        f["actions"] = rng.uniform(-1, 1, size=(rows, act_dim)).astype(np.float32)
        f["rewards"] = rng.normal(size=rows).astype(np.float32)
        f["terminals"] = np.zeros(rows, dtype=np.float32)


def in_episode_order(path, timeouts=()):
    """Rewrites a dataset as episodes (ended by time limit at the rows `timeouts`, flagged in a
    timeouts key): next_observations[i] = observations[i+1] inside each, what the readings that
    take s' = observations[i+1] (next_obs official, qlearning, shifted) require."""
    with h5py.File(path, "r+") as f:
        obs, nxt = f["observations"][()], f["next_observations"][()]
        t = np.zeros(len(obs), bool)
        t[list(timeouts)] = True
        inside = ~(t[:-1] | (f["terminals"][()][:-1] != 0))
        nxt[:-1][inside] = obs[1:][inside]
        f["next_observations"][...] = nxt
        if timeouts:
            f["timeouts"] = t


TINY_CONFIG = """# tiny networks and short evaluations: a smoke-test configuration
# the datasets above are random transitions, not episodes: s' from their next_observations
next_obs: stored
hidden_sizes: 16
batch_size: 16
vae_steps: 20
vae_hidden: 16
eval_episodes: 2
eval_horizon: 25
steps: 60
eval_freq: 20
"""

if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "dataset":
        dataset(sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5]))
    elif cmd == "episodes":  # episodes PATH [TIMEOUT_ROW ...]
        in_episode_order(sys.argv[2], [int(r) for r in sys.argv[3:]])
    elif cmd == "config":
        with open(sys.argv[2], "w") as f:
            f.write(TINY_CONFIG)
    else:
        raise SystemExit("unknown command " + cmd)

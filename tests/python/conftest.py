"""Shared fixtures of the Python-module tests: small source/target datasets made with the
module's own environments (random actions, HalfCheetah source domain vs kinematic target), and
a tiny trained run. The tests are registered only when the module is built, so a module that
does not import (an undefined symbol, another ABI) is a failure, never a skip."""
import os

import numpy as np
import pytest

import otdf


@pytest.fixture
def main_thread_stall():
    """main_thread_stall(calls) -> (duration, stall): runs the zero-argument callables of
    `calls` in a thread, one after the other until one takes over 0.2 s (fast and slow
    machines), while this thread keeps running Python code; returns that call's duration and
    the longest gap between this thread's steps (all of it if the call held the GIL)."""
    import threading
    import time

    def measure(calls):
        duration = stall = 0.0
        for call in calls:
            t = threading.Thread(target=call)
            stamps = [time.perf_counter()]
            t.start()
            while t.is_alive():
                stamps.append(time.perf_counter())
            t.join()
            duration, stall = stamps[-1] - stamps[0], float(np.max(np.diff(stamps)))
            if duration > 0.2:
                break
        return duration, stall
    return measure


def rollouts(env, n, seed):
    """n transitions of uniform random actions as a D4RL dict."""
    rng = np.random.default_rng(seed)
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    keys = {k: [] for k in ("observations", "actions", "next_observations", "rewards", "terminals", "timeouts")}
    for _ in range(n):
        a = rng.uniform(-1, 1, size=env.action_space.shape).astype(np.float32)
        nxt, r, term, trunc, _ = env.step(a)
        for k, v in zip(keys, (obs, a, nxt, r, term, trunc)):
            keys[k].append(v)
        obs = env.reset()[0] if term or trunc else nxt
    out = {k: np.asarray(v, dtype=np.float32) for k, v in keys.items()}
    out["terminals"] = out["terminals"].astype(bool)
    out["timeouts"] = out["timeouts"].astype(bool)
    return out


@pytest.fixture(scope="session")
def data_dir(tmp_path_factory):
    """source.hdf5 (600 rows, shift none) and target.hdf5 (300 rows, kinematic)."""
    d = tmp_path_factory.mktemp("data")
    otdf.save_d4rl(d / "source.hdf5", rollouts(otdf.make_env("halfcheetah", max_episode_steps=200), 600, 1))
    otdf.save_d4rl(d / "target.hdf5", rollouts(otdf.make_env("halfcheetah", "kinematic", max_episode_steps=200), 300, 2))
    return d


TINY = dict(robot="halfcheetah", shift="kinematic", steps=40, eval_freq=20, eval_episodes=2, eval_horizon=30,
            vae_steps=20, batch_size=16, hidden_sizes=16, vae_hidden=16, threads=1, seed=3)


@pytest.fixture(scope="session")
def tiny_run(data_dir, tmp_path_factory):
    """A finished 40-step OTDF run on the fixture data (about a second)."""
    out = tmp_path_factory.mktemp("runs") / "tiny"
    summary = otdf.train(dict(TINY, source=str(data_dir / "source.hdf5"), target=str(data_dir / "target.hdf5")),
                         out=out, quiet=True)
    return out, summary


@pytest.fixture(scope="session")
def otdf_bin():
    b = os.environ.get("OTDF_BIN")
    if not b or not os.path.exists(os.path.join(b, "otdf")):
        pytest.skip("OTDF_BIN (the directory of the otdf program) is not set")
    return os.path.join(b, "otdf")

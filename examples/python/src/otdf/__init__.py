"""otdf: optimal-transport data filtering for cross-domain offline RL (OTDF, Lyu et al. ICLR 2025).

The compiled core (otdf._core) is the C++ library; this file gives it the shapes Python users
already know:

* ``score(source, target, ...)``: OT deviation scores, the keywords and defaults of ``otdf score``.
* ``sinkhorn(a, b, M, reg, ...)`` / ``emd(a, b, M, ...)``: POT's ``ot.sinkhorn`` / ``ot.emd``
  signatures and return values.
* ``load_d4rl(path)`` / ``save_d4rl(path, dataset)``: D4RL dicts of numpy arrays.
* ``make_env(robot, shift=...)``: a Gymnasium-API environment; ``evaluate(policy, env, ...)``:
  batched evaluation with raw and normalized returns.
* ``train(config, out=...)``: the trainer of ``otdf train``; ``load_policy(run_dir)``: its actor.

docs/guide.md, section "Python", maps every name to POT, Gymnasium and the official code.
"""
import json
import operator
import os
import secrets
import warnings

import numpy as np

from . import _core
from ._core import load_d4rl, save_d4rl, score  # noqa: F401  (score: docstring below)

__version__ = _core.__version__

__all__ = ["score", "sinkhorn", "emd", "load_d4rl", "save_d4rl", "Box", "Env", "make_env", "evaluate",
           "train", "load_policy", "Policy"]


def _integer(name, value, lo, hi):
    """An integer argument in [lo, hi], or an error naming it (not the extension's TypeError
    with the whole signature)."""
    try:
        v = operator.index(value)
    except TypeError:
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}") from None
    if not lo <= v <= hi:
        raise ValueError(f"{name} must be in [{lo}, {hi}], got {v}")
    return v


_INT32 = (-2**31, 2**31 - 1)
_UINT64 = (0, 2**64 - 1)


# ---- optimal transport (POT's signatures) -----------------------------------------------------

def _cost_matrix(M):
    M = np.asarray(M, dtype=np.float64)
    if M.ndim != 2:
        raise ValueError(f"M must be a 2-D array, got {M.ndim} dimensions")
    if M.size == 0:  # no uniform weights 1 / 0, no problem to solve
        raise ValueError(f"cost matrix M is empty ({M.shape[0]}x{M.shape[1]})")
    return M


def _weights(w, n):
    """POT's convention: an empty list means uniform weights."""
    w = np.asarray(w, dtype=np.float64).ravel()
    return np.full(n, 1.0 / n) if w.size == 0 else w


def sinkhorn(a, b, M, reg, method="sinkhorn", numItermax=1000, stopThr=1e-9, verbose=False, log=False,
             warn=True, **kwargs):
    """Entropic OT plan as ``ot.sinkhorn``: min <P, M> - reg H(P) s.t. P 1 = a, P^T 1 = b.

    Returns the (n, m) plan, and with ``log=True`` also POT's log dict: ``err`` (marginal errors
    every 10 iterations), ``niter``, ``u``, ``v`` (scalings, P = diag(u) K diag(v) with
    K = exp(-M / reg)) and ``log_u`` / ``log_v``. otdf's solver picks the scaling or the
    log-domain path itself, so ``method`` may be ``"sinkhorn"`` or ``"sinkhorn_log"``; its
    error is the L1 norm of the column-marginal violation (POT: L2). ``threads=`` (0 = all).
    """
    if method not in ("sinkhorn", "sinkhorn_log"):
        raise ValueError(f"method must be 'sinkhorn' or 'sinkhorn_log' (otdf chooses the path), got {method!r}")
    threads = kwargs.pop("threads", 0)
    if kwargs:
        raise TypeError(f"sinkhorn: unexpected keyword arguments {sorted(kwargs)}")
    M = _cost_matrix(M)
    a, b = _weights(a, M.shape[0]), _weights(b, M.shape[1])
    r = _core._sinkhorn(a, b, M, float(reg), _integer("numItermax", numItermax, *_INT32), float(stopThr),
                        _integer("threads", threads, *_INT32))
    if verbose:
        for it, err in zip(r["error_iterations"], r["errors"]):
            print(f"{it:5d}|{err:8e}|")
    if warn and not r["converged"]:
        warnings.warn("Sinkhorn did not converge. You might want to increase the number of iterations "
                      "`numItermax` or the regularization parameter `reg`.")
    if not log:
        return r["plan"]
    log_u, log_v = r["f"] / reg, r["g"] / reg
    return r["plan"], {"err": list(r["errors"]), "niter": r["iterations"], "u": np.exp(log_u),
                       "v": np.exp(log_v), "log_u": log_u, "log_v": log_v}


_EMD_RESULT = {"optimal": (1, None),
               "max_iterations": (3, "numItermax reached before optimality. Try to increase numItermax."),
               "infeasible": (0, "Problem infeasible. Check that a and b are in the simplex")}


def emd(a, b, M, numItermax=100000, log=False, center_dual=True, numThreads=1):
    """Exact OT plan as ``ot.emd`` (network simplex): min <P, M> s.t. P 1 = a, P^T 1 = b.

    Returns the dense (n, m) plan, and with ``log=True`` also POT's log dict: ``cost``, ``u``,
    ``v`` (duals, centered when ``center_dual``), ``warning`` and ``result_code`` (1 optimal,
    3 iteration cap). ``numThreads`` is accepted for compatibility (the solve is sequential).
    """
    del numThreads
    M = _cost_matrix(M)
    a, b = _weights(a, M.shape[0]), _weights(b, M.shape[1])
    if a.shape[0] != M.shape[0] or b.shape[0] != M.shape[1]:
        raise ValueError("Dimension mismatch, check dimensions of M with a and b")
    if abs(a.sum() - b.sum()) > 1e-7 * max(1.0, a.sum()):
        raise ValueError(f"a and b vector must have the same sum (sum(a) = {a.sum()!r}, sum(b) = {b.sum()!r})")
    if b.sum() > 0:  # no mass at all: the zero plan (not 0 / 0 = NaN weights)
        b = b * (a.sum() / b.sum())  # as POT: equal up to round-off
    r = _core._emd(a, b, M, _integer("numItermax", numItermax, -2**63, 2**63 - 1), bool(center_dual))
    code, message = _EMD_RESULT[r["status"]]
    if message:
        warnings.warn(message)
    if not log:
        return r["plan"]
    return r["plan"], {"cost": r["cost"], "u": r["u"], "v": r["v"], "warning": message, "result_code": code}


# ---- environments (the Gymnasium API) ------------------------------------------------------------

class Box:
    """A box space as ``gymnasium.spaces.Box``: ``shape``, ``low``, ``high``, ``dtype``,
    ``sample()``, ``seed()``, ``contains()``."""

    def __init__(self, low, high, shape=None, dtype=np.float64, seed=None):
        self.dtype = np.dtype(dtype)
        shape = tuple(shape) if shape is not None else np.shape(low)
        self.low = np.broadcast_to(np.asarray(low, dtype=self.dtype), shape).copy()
        self.high = np.broadcast_to(np.asarray(high, dtype=self.dtype), shape).copy()
        self.shape = shape
        self.np_random = np.random.default_rng(seed)

    def seed(self, seed=None):
        self.np_random = np.random.default_rng(seed)
        return [seed]

    def sample(self):
        """Uniform in a bounded box; normal where a side is unbounded (Gymnasium's rule)."""
        lo, hi = self.low.astype(np.float64), self.high.astype(np.float64)
        x = self.np_random.normal(size=self.shape)
        both = np.isfinite(lo) & np.isfinite(hi)
        x[both] = self.np_random.uniform(lo[both], hi[both])
        only_lo, only_hi = np.isfinite(lo) & ~np.isfinite(hi), ~np.isfinite(lo) & np.isfinite(hi)
        x[only_lo] = lo[only_lo] + self.np_random.exponential(size=int(only_lo.sum()))
        x[only_hi] = hi[only_hi] - self.np_random.exponential(size=int(only_hi.sum()))
        return x.astype(self.dtype)

    def contains(self, x):
        x = np.asarray(x)
        return x.shape == self.shape and bool(np.all(x >= self.low) and np.all(x <= self.high))

    __contains__ = contains

    def __repr__(self):
        return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"


class Env:
    """A Gym MuJoCo robot in an OTDF domain with the Gymnasium API (``reset(seed=...) -> (obs,
    info)``, ``step(a) -> (obs, reward, terminated, truncated, info)``). Observations are
    float64, actions float32 in [-1, 1] as Gymnasium's MuJoCo v4 envs. ``reset(seed=s)`` restarts
    the reset stream at s; without a seed the first reset draws one from the OS (Gymnasium's rule)."""

    metadata = {"render_modes": []}
    render_mode = None
    spec = None

    def __init__(self, robot, shift="none", max_episode_steps=1000, inertia="legacy"):
        self._core = _core._Env(robot, shift, int(max_episode_steps), inertia)
        self.robot, self.shift, self.max_episode_steps = self._core.robot, self._core.shift, int(max_episode_steps)
        n = self._core.obs_dim
        self.observation_space = Box(-np.inf, np.inf, (n,), np.float64)
        self.action_space = Box(self._core.action_low, self._core.action_high, (self._core.act_dim,), np.float32)
        self._seeded = False

    @property
    def unwrapped(self):
        return self

    @property
    def dt(self):
        return self._core.dt

    def reset(self, *, seed=None, options=None):
        del options
        if seed is None and not self._seeded:
            seed = secrets.randbits(63)
        if seed is not None:
            self._seeded = True
        return self._core.reset(None if seed is None else _integer("seed", seed, *_UINT64)), {}

    def step(self, action):
        obs, reward, terminated, truncated = self._core.step(np.asarray(action, dtype=np.float64).ravel())
        return obs, float(reward), bool(terminated), bool(truncated), {}

    def close(self):
        pass

    def __repr__(self):
        return f"otdf.Env({self.robot!r}, shift={self.shift!r})"


def make_env(robot, shift="none", max_episode_steps=1000, inertia="legacy"):
    """``gymnasium.make("HalfCheetah-v2")`` for otdf: robot halfcheetah | hopper | walker2d | ant,
    shift none (source domain) | kinematic | morph | gravity (the OTDF target domains)."""
    return Env(robot, shift, max_episode_steps, inertia)


def evaluate(policy, env, episodes=10, seed=0, threads=0):
    """Runs ``episodes`` episodes side by side, ``policy`` called once per step on the batch of
    observations ((episodes, obs_dim) float64 -> (episodes, act_dim)); episode i resets from
    seed's i-th stream. Returns raw returns and normalized scores (D4RL's for shift none, the
    OTDF references for a target domain): ``returns``, ``normalized``, ``lengths``,
    ``mean_return``, ``std_return``, ``mean_normalized``. ``otdf eval`` of a run with seed s is
    ``evaluate(load_policy(run), make_env(robot, shift, eval_horizon), episodes, seed=s + 100)``.
    """
    if isinstance(policy, Policy):
        policy = policy._native
    r = _core._evaluate(policy, env._core, _integer("episodes", episodes, *_INT32), _integer("seed", seed, *_UINT64),
                        _integer("threads", threads, *_INT32))
    for key in ("returns", "normalized", "lengths"):
        r[key] = np.asarray(r[key])
    return r


# ---- training --------------------------------------------------------------------------------------

def _yaml_mapping(d):
    """A flat dict as YAML text (JSON scalars are YAML)."""
    lines = []
    for k, v in d.items():
        if isinstance(v, os.PathLike):
            v = os.fspath(v)
        if isinstance(v, np.generic):
            v = v.item()
        if not isinstance(v, (str, bool, int, float)) or v is None:
            raise ValueError(f"config key {k!r}: value must be a string, number or bool, got {type(v).__name__}")
        # JSON scalars are YAML, but not JSON's \ud83d\ude00 surrogate pairs (yaml-cpp refuses
        # them): characters outside the BMP go through as UTF-8.
        lines.append(f"{json.dumps(str(k), ensure_ascii=False)}: {json.dumps(v, ensure_ascii=False)}")
    return "\n".join(lines) + "\n"


def train(config=None, out=None, *, resume=False, quiet=False, accept_foreign_scores=False, **overrides):
    """Runs ``otdf train``'s trainer: ``config`` is a YAML path (official OTDF key names) or a
    dict of config keys; keyword ``overrides`` are config keys applied after it (e.g.
    ``steps=1000, seed=1``). Progress on stderr unless ``quiet``; Ctrl-C raises
    KeyboardInterrupt between steps and ``resume=True`` continues from the last checkpoint.
    ``accept_foreign_scores=True`` (``--accept-foreign-scores``): a ``scores`` file without
    otdf's provenance (make_otdf_cost.py's output, a .npy) is used with only its row count
    checked. Returns the run's summary.json as a dict."""
    if out is None:
        raise ValueError("out (the run directory) is required")
    keys = {}
    config_file = ""
    if isinstance(config, dict):
        keys.update(config)
    elif config is not None:
        config_file = os.fspath(config)
    keys.update(overrides)
    run = _core._train(os.fspath(out), config_file, _yaml_mapping(keys) if keys else "", bool(resume), bool(quiet),
                       bool(accept_foreign_scores))
    with open(os.path.join(run, "summary.json")) as f:
        return json.load(f)


class Policy:
    """A trained run's deterministic actor: ``policy(obs)`` maps (obs_dim,) or (batch, obs_dim)
    observations to actions (float64); ``info`` says which run and step it is."""

    def __init__(self, native, info):
        self._native, self.info = native, info

    def __call__(self, obs):
        obs = np.asarray(obs, dtype=np.float64)
        if obs.ndim == 1:
            return self._native.act(obs[None, :])[0]
        return self._native.act(obs)

    def __repr__(self):
        return f"otdf.Policy({self.info['run_dir']!r}, step {self.info['step']})"


def load_policy(run_dir):
    """The newest checkpoint of a run directory written by ``otdf train`` / ``otdf.train``."""
    native, info = _core._load_policy(os.fspath(run_dir))
    return Policy(native, info)

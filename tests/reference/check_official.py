#!/usr/bin/python3
"""Replay an `otdf train --trace` HDF5 trace through the OFFICIAL OTDF PyTorch code.

The official code (Lyu et al., ICLR 2025; algo/OTDF.py) is imported and run unchanged.
Only its inputs are stubbed:
  * replay buffers whose sample() returns the traced batches,
  * torch.randn_like (VAE forward / dataset_prob) and
    torch.distributions.normal._standard_normal (Normal.rsample in Policy.forward)
    return the traced standard normals, permuted into the official batch order,
  * a no-op tensorboard writer for train_vae.
Losses are observed by wrapping methods on the instance (their return values are passed
through untouched) and, for train_vae, by observing Tensor.backward.

Usage: check_official.py TRACE.hdf5 [--official DIR] [--rtol 1e-4] [--skip-missing] [--expect-fail]
                         [--param-rtol 1e-3] [--pretrain-rtol 1e-3] [--loss-floor 1e-6]
Optional trace dataset understood beyond otdf-trace-1: steps/actor_lr (K,) float64, the actor
LR used in each step (compared at 1e-10: the only way a wrong cosine horizon shows in a short
trace).
Optional attribute trace_from S (default 0): the trace starts after S training steps. init/* then
holds the networks after step S, init_optimizer/{exp_avg,exp_avg_sq}/<module>/<key> the Adam
moments of policy, q_funcs and v_func, optimizer_steps their step count (= S); the replay loads
them into the official optimizers, steps the official LR scheduler S times, and pre-training is
not replayed (P = 0).
--expect-terminals / --expect-clip fail the check unless the replayed batches hold a row with
not_done = 0 / an exp-advantage the official clamp(max=100) cuts (so a test knows it covers them).
The coverage line also counts the raw policy log-stds the official clamp(-20, 2) cuts in the
constraint's policy sample (docs/reliability.md: why no test asks for them).
Exit: 0 PASS, 1 FAIL (a quantity out of tolerance or a semantic/format difference),
      2 error (official code missing without --skip-missing, or a crash of the checker).
      --expect-fail swaps 0 and 1 (negative tests); 2 stays 2.
Always run with /usr/bin/python3 (needs torch, numpy, h5py, yaml).
"""
import argparse
import contextlib
import importlib.util
import math
import os
import sys

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DEFAULT_OFFICIAL = os.path.join(REPO, "..", "shared", "reference", "official-otdf")
NETS = ["policy", "q_funcs", "target_q_funcs", "v_func", "vae_policy"]
TRAINED_NETS = ["policy", "q_funcs", "target_q_funcs", "v_func"]
LR_RTOL = 1e-10
OFFICIAL_VAE_STEPS = 10000  # OTDF.train_vae: `for t in range(int(1e4))`


class CheckFailure(Exception):
    """A semantic or format difference: the trace cannot be what the official code does."""


class _StopPretrain(Exception):
    """Raised by the stub target buffer to leave train_vae after P steps."""


def fail(msg):
    raise CheckFailure(msg)


# --------------------------------------------------------------------------- trace access
def attr(f, name, kind, required=True):
    if name not in f.attrs:
        if required:
            fail(f"trace: root attribute '{name}' missing")
        return None
    v = f.attrs[name]
    if kind is str:
        if hasattr(v, "shape") and v.shape != ():
            v = v.reshape(-1)[0]
        if isinstance(v, (bytes, bytearray)) or type(v).__name__ == "bytes_":
            v = bytes(v).decode("utf-8")
        return str(v).rstrip("\x00")
    if hasattr(v, "shape") and v.shape != ():
        if v.size != 1:
            fail(f"trace: attribute '{name}' is not a scalar (shape {v.shape})")
        v = v.reshape(-1)[0]
    return kind(v)


def dset(f, path, shape=None, dtype=None):
    import numpy as np
    if path not in f:
        fail(f"trace: dataset '{path}' missing")
    a = f[path][()]
    if shape is not None and tuple(a.shape) != tuple(shape):
        fail(f"trace: '{path}' has shape {a.shape}, expected {tuple(shape)}")
    if dtype is not None and a.dtype != np.dtype(dtype):
        fail(f"trace: '{path}' has dtype {a.dtype}, expected {np.dtype(dtype)}")
    return a


def group_params(f, path):
    import numpy as np
    if path not in f:
        fail(f"trace: group '{path}' missing")
    g = f[path]
    out = {}
    for k in g.keys():
        a = g[k][()]
        if a.dtype != np.float32:
            fail(f"trace: '{path}/{k}' has dtype {a.dtype}, expected float32")
        out[k] = a
    return out


def load_net(module, params, where):
    """Strict load with a readable diff of names/shapes before torch's own strict check."""
    import torch
    ref = module.state_dict()
    missing = sorted(set(ref) - set(params))
    extra = sorted(set(params) - set(ref))
    if missing or extra:
        fail(f"{where}: parameter names differ from the official state_dict: "
             f"missing {missing}, unexpected {extra}")
    for k, v in ref.items():
        if tuple(v.shape) != tuple(params[k].shape):
            fail(f"{where}/{k}: shape {tuple(params[k].shape)}, official {tuple(v.shape)}")
    module.load_state_dict({k: torch.from_numpy(params[k].copy()) for k in ref}, strict=True)


def snapshot(module):
    return {k: v.detach().to(dtype=__import__("torch").float32).cpu().numpy().copy()
            for k, v in module.state_dict().items()}


# --------------------------------------------------------------------------- noise injection
class NoiseFeeder:
    """Patches the two sources of randomness the official training code uses.

    `expect(kind, shape, tensor)` queues the tensor the next call of that kind must return;
    any call without a queued tensor, or with another shape, is a failure.
    kind 'randn_like'      <- torch.randn_like(std) in VAE_Policy.forward / dataset_prob
    kind 'standard_normal' <- _standard_normal(shape, ...) in Normal.rsample (Policy.forward)
    """

    def __init__(self):
        self.queue = {"randn_like": [], "standard_normal": []}
        self.where = ""

    def expect(self, kind, tensor):
        self.queue[kind].append(tensor)

    def _take(self, kind, shape, dtype):
        if not self.queue[kind]:
            fail(f"{self.where}: unexpected call {kind}{tuple(shape)}: the official code draws "
                 f"noise the trace does not provide")
        t = self.queue[kind].pop(0)
        if tuple(t.shape) != tuple(shape):
            fail(f"{self.where}: official {kind} call has shape {tuple(shape)}, traced noise has "
                 f"shape {tuple(t.shape)}")
        return t.to(dtype=dtype)

    def assert_consumed(self):
        for k, q in self.queue.items():
            if q:
                fail(f"{self.where}: the official code did not draw the traced {k} noise "
                     f"({len(q)} left)")

    @contextlib.contextmanager
    def patched(self):
        import torch
        import torch.distributions.normal as tdn
        orig_rl, orig_sn = torch.randn_like, tdn._standard_normal

        def randn_like(inp, *a, **kw):
            return self._take("randn_like", inp.shape, inp.dtype)

        def standard_normal(shape, dtype=None, device=None):
            return self._take("standard_normal", shape, dtype)

        torch.randn_like, tdn._standard_normal = randn_like, standard_normal
        try:
            yield self
        finally:
            torch.randn_like, tdn._standard_normal = orig_rl, orig_sn


@contextlib.contextmanager
def observe_backward(record):
    """Record the value of every tensor .backward() is called on (the loss), then backward."""
    import torch
    orig = torch.Tensor.backward

    def backward(self, *a, **kw):
        record.append(float(self.detach().item()))
        return orig(self, *a, **kw)

    torch.Tensor.backward = backward
    try:
        yield
    finally:
        torch.Tensor.backward = orig


# --------------------------------------------------------------------------- comparison
class Report:
    def __init__(self, rtol, floor, pretrain_rtol):
        self.rtol, self.floor, self.pretrain_rtol = rtol, floor, pretrain_rtol
        self.rows = []      # [quantity, worst, where, n]
        self.failures = []
        self.notes = []

    def _row(self, q):
        for r in self.rows:
            if r[0] == q:
                return r
        r = [q, 0.0, "-", 0, self.rtol]
        self.rows.append(r)
        return r

    def scalar(self, q, step, ours, official):
        """Relative error of a scalar loss, both rounded to float32 first, with an absolute
        floor on the denominator so a loss that happens to be ~0 does not blow up."""
        import numpy as np
        o, r = float(np.float32(ours)), float(np.float32(official))
        if math.isnan(o) or math.isnan(r) or math.isinf(o) or math.isinf(r):
            err = 0.0 if (math.isnan(o) and math.isnan(r)) or o == r else math.inf
        else:
            err = abs(o - r) / max(abs(r), self.floor)
        self._add(q, err, f"step {step}", f"ours {o:.9g} official {r:.9g}")

    def exact(self, q, step, ours, official, rtol):
        """A float64 quantity both sides compute in double (the actor LR): own tolerance."""
        o, r = float(ours), float(official)
        err = abs(o - r) / max(abs(r), 1e-30) if math.isfinite(o) and math.isfinite(r) else math.inf
        self._add(q, err, f"step {step}", f"ours {o:.17g} official {r:.17g}", rtol)

    def tensor(self, q, name, ours, official, init, ref_move=0.0, rtol=None):
        """||ours - official|| / max(||official - init||, ref_move, 1e-6 ||official||, 1e-30).

        Measured against how far the OFFICIAL run moved the tensor, not against its size:
        in K=20 steps (lr 3e-4) a tensor moves ~1e-2 of its norm, so ||d||/||official||
        would pass even a 1% error in the updates. The 1e-6||official|| term only matters
        when the official tensor did not move at all.
        target_q_funcs passes ref_move = ||official - init|| of the q_funcs tensor it
        averages: the target moves only ~tau*K/2 (5% at K=20) of what Q moves, i.e. ~1e-3
        of its norm, which is the size of the float32 rounding of K Polyak averages
        themselves (a float64 replay of a correct run gave 2e-4 against its own movement).
        A wrong tau, a missing or misplaced Polyak update still shows up as >= ~1e-3."""
        import numpy as np
        o = ours.astype(np.float64)
        r = official.astype(np.float64)
        i = init.astype(np.float64)
        moved = float(np.linalg.norm(r - i))
        if not (np.all(np.isfinite(o)) and np.all(np.isfinite(r))):
            err = 0.0 if np.array_equal(o, r, equal_nan=True) else math.inf
        else:
            den = max(moved, ref_move, 1e-6 * float(np.linalg.norm(r)), 1e-30)
            err = float(np.linalg.norm(o - r) / den)
        self._add(q, err, name, f"moved {moved:.3g}" + (f", Q moved {ref_move:.3g}" if ref_move else ""),
                  rtol)

    def _add(self, q, err, where, detail, rtol=None):
        rtol = self.rtol if rtol is None else rtol
        if err != err:  # NaN
            err = math.inf
        row = self._row(q)
        row[3] += 1
        row[4] = rtol
        if err > row[1] or row[2] == "-":
            row[1], row[2] = err, where
        if err > rtol:
            self.failures.append(f"{q} at {where}: rel err {err:.3g} > {rtol:g} ({detail})")

    def print_table(self):
        w = max([len(r[0]) for r in self.rows] + [8])
        print(f"  {'quantity':<{w}}  {'n':>5}  {'worst rel err':>13}  {'tol':>7}  where")
        for q, worst, where, n, tol in self.rows:
            flag = "" if worst <= tol else "   <-- FAIL"
            print(f"  {q:<{w}}  {n:>5}  {worst:>13.3e}  {tol:>7.0e}  {where}{flag}")


# --------------------------------------------------------------------------- the check
def import_official(official):
    path = os.path.join(official, "algo", "OTDF.py")
    # Loaded by file path (not `import algo.OTDF`) so no other package named `algo` can shadow
    # it. OTDF.py itself only needs torch and numpy; algo/utils.py (gym, d4rl) is not needed.
    spec = importlib.util.spec_from_file_location("official_otdf_algo_OTDF", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def official_config(f, official, rep):
    import yaml
    robot, shift = attr(f, "robot", str), attr(f, "shift", str)
    name = robot if shift == "kinematic" else f"{robot}_{shift}"
    path = os.path.join(official, "config", "otdf", name + ".yaml")
    if not os.path.isfile(path):
        fail(f"no official config for robot={robot!r} shift={shift!r}: {path}")
    with open(path, "r", encoding="utf-8") as fh:
        config = yaml.safe_load(fh)
    algo = attr(f, "algo", str)
    weight = bool(attr(f, "weight", int))
    noreg = bool(attr(f, "noreg", int))
    proportion = attr(f, "proportion", float)
    reg_weight = attr(f, "reg_weight", float)
    if noreg != (reg_weight == 0.0) and algo != "iql-star":
        fail(f"trace: noreg={int(noreg)} but reg_weight={reg_weight} (noreg must be 1 iff reg_weight == 0)")
    if algo == "iql-star":
        # IQL*: source + target, no filter, no weights, no constraint (docs/algorithms.md).
        # Expressed in the official OTDF class as proportion 1, --weight off, --noreg.
        for n, v, want in [("proportion", proportion, 1.0), ("weight", weight, False),
                           ("noreg", noreg, True)]:
            if v != want:
                rep.notes.append(f"iql-star: trace {n}={v} is not in effect; replayed as {want}")
        proportion, weight, noreg = 1.0, False, True
    elif algo != "otdf":
        fail(f"trace algo {algo!r}: only otdf and iql-star are expressible in the official OTDF code")
    # Exactly the update train_otdf.py does after loading the yaml.
    config.update({
        "state_dim": attr(f, "state_dim", int),
        "action_dim": attr(f, "action_dim", int),
        "max_action": attr(f, "max_action", float),
        "weight": weight,
        "proportion": float(proportion),
        "noreg": noreg,
        "reg_weight": reg_weight,
    })
    return config, path, algo


def compare_hyper(f, config, agent, rep):
    """Warn for every trace attribute that differs from what the official run uses; the
    official value is used regardless (a difference then shows up numerically)."""
    off = {
        "gamma": config["gamma"], "tau": config["tau"], "lam": config["lam"],
        "temp": config["temp"], "actor_lr": config["actor_lr"], "critic_lr": config["critic_lr"],
        "exp_adv_max": 100.0,  # update_policy: torch.exp(self.temp * adv).clamp(max=100.0)
        "max_step": config["max_step"], "batch_size": config["batch_size"],
        "hidden_sizes": config["hidden_sizes"],
        "vae_lr": agent.vae_policy_optimizer.param_groups[0]["lr"],
        "vae_hidden": agent.vae_policy.encoder_shared[0].out_features,
        "latent_dim": agent.vae_policy.latent_dim,
        "samples": 10,  # update_policy: dataset_prob(..., num_samples=10)
    }
    if not config["noreg"]:
        off["vae_steps"] = OFFICIAL_VAE_STEPS
    for k, v in off.items():
        t = attr(f, k, float, required=False)
        if t is None:
            print(f"WARNING: trace attribute '{k}' missing (official {v})")
        elif float(t) != float(v):
            print(f"WARNING: trace {k} = {t:g} but the official run uses {float(v):g} "
                  f"(replaying with the official value)")
    aw = attr(f, "actor_weighting", str, required=False)
    if aw is not None and aw != "batch_mean":
        print(f"WARNING: trace actor_weighting = {aw!r}; the official update_policy is "
              f"mean(exp_adv (N,1) * bc (N,)) = batch_mean")


def run_pretrain(f, agent, feeder, rep, B, S, A, L, P):
    import numpy as np
    import torch
    states = dset(f, "pretrain/states", (P, B, S), np.float32)
    actions = dset(f, "pretrain/actions", (P, B, A), np.float32)
    noise = dset(f, "pretrain/noise", (P, B, L), np.float32)
    loss = dset(f, "pretrain/loss", (P,))
    after = group_params(f, "pretrain/params_after/vae_policy")
    init = snapshot(agent.vae_policy)

    class PretrainBuffer:
        t = 0

        def sample(self, batch_size):
            if batch_size != B:
                fail(f"train_vae samples batches of {batch_size}, trace has {B}")
            if self.t > 0:
                feeder.assert_consumed()
            if self.t == P:
                raise _StopPretrain()
            t, self.t = self.t, self.t + 1
            feeder.where = f"pretrain step {t}"
            feeder.expect("randn_like", torch.from_numpy(noise[t]))
            return (torch.from_numpy(states[t]), torch.from_numpy(actions[t]),
                    torch.zeros(B, S), torch.zeros(B, 1), torch.ones(B, 1))

    class NullWriter:
        def add_scalar(self, *a, **kw):
            pass

    losses = []
    buf = PretrainBuffer()
    with feeder.patched(), observe_backward(losses):
        try:
            agent.train_vae(buf, B, NullWriter())
        except _StopPretrain:
            pass
        feeder.assert_consumed()
    if buf.t != P or len(losses) != P:
        fail(f"pretraining replayed {buf.t} batches / {len(losses)} losses, expected {P}")
    for t in range(P):
        rep.scalar("pretrain vae_loss", t, loss[t], losses[t])
    got = snapshot(agent.vae_policy)
    if set(after) != set(got):
        fail(f"pretrain/params_after/vae_policy names differ: {sorted(set(after) ^ set(got))}")
    # Pre-training (Adam lr 1e-3, 750-wide layers) amplifies rounding fast: a float64 replay of
    # a correct run reached 6e-6 at P=20, 9e-5 at P=50 and 2e-2 at P=100 on these parameters
    # (losses 3e-7, 6e-6, 2e-3). Hence a separate, looser tolerance for them, and traces
    # should keep P <= ~50; the per-step losses stay at --rtol and catch semantic errors.
    for k in got:
        rep.tensor("pretrain vae params", f"vae_policy/{k}", after[k], got[k], init[k],
                   rtol=max(rep.rtol, rep.pretrain_rtol))


def official_topk(cost32, k):
    """Exactly OTDF.train's normalisation and filtering, in float32 as the official buffer
    hands the cost over (torch.FloatTensor(self.cost[ind]))."""
    import torch
    c = cost32
    c = (c - torch.max(c)) / (torch.max(c) - torch.min(c))
    _, idx = torch.topk(c, k)
    return c, idx


def match_kept(t, cn, idx_off, kept, src_rows):
    """Map the official top-k order onto our batch rows. Returns perm (k,) with
    perm[i] = our batch row holding the source row the official code puts at row i."""
    import numpy as np
    B = cn.shape[0]
    k = idx_off.shape[0]
    if kept.shape != (k,):
        fail(f"step {t}: kept_index has {kept.shape[0]} rows, official keeps k = {k}")
    if kept.min() < 0 or kept.max() >= B or len(set(kept.tolist())) != k:
        fail(f"step {t}: kept_index must be {k} distinct indices in [0,{B}): {kept.tolist()}")
    pos = {int(j): r for r, j in enumerate(kept)}
    off = [int(j) for j in idx_off]
    only_off = [j for j in off if j not in pos]
    only_ours = sorted(set(pos) - set(off))
    # A different set is acceptable only for exact ties between IDENTICAL source rows
    # (the same transition sampled twice): then the official batch is the same data.
    subst = {}
    for j in only_off:
        twin = [m for m in only_ours if m not in subst.values() and cn[m] == cn[j]
                and all(np.array_equal(x[m], x[j]) for x in src_rows)]
        if not twin:
            kth = float(cn[off[-1]])
            fail(f"step {t}: filtered source set differs from the official top-k: official "
                 f"keeps {sorted(only_off)} (normalised cost "
                 f"{[float(cn[j]) for j in sorted(only_off)]}), ours keeps {only_ours} "
                 f"({[float(cn[j]) for j in only_ours]}); official k-th value {kth:.9g}")
        subst[j] = twin[0]
    return np.array([pos[subst.get(j, j)] for j in off], dtype=np.int64)


def load_optimizers(f, agent, S):
    """The Adam state after S steps (trace_from > 0) into the official optimizers, and the official
    cosine schedule stepped S times on its own (so the replayed LR is the official one)."""
    import warnings
    import torch
    n = attr(f, "optimizer_steps", int)
    if n != S:
        fail(f"trace: optimizer_steps {n} != trace_from {S}: the official optimizers step once per train()")
    for opt, module in ((agent.policy_optimizer, "policy"), (agent.q_optimizer, "q_funcs"),
                        (agent.v_optimizer, "v_func")):
        m = group_params(f, f"init_optimizer/exp_avg/{module}")
        v = group_params(f, f"init_optimizer/exp_avg_sq/{module}")
        named = dict(getattr(agent, module).named_parameters())
        if set(m) != set(named) or set(v) != set(named):
            fail(f"init_optimizer/*/{module}: names differ from the official parameters: "
                 f"{sorted((set(m) | set(v)) ^ set(named))}")
        for k, p in named.items():
            for what, a in (("exp_avg", m[k]), ("exp_avg_sq", v[k])):
                if tuple(a.shape) != tuple(p.shape):
                    fail(f"init_optimizer/{what}/{module}/{k}: shape {a.shape}, official {tuple(p.shape)}")
            opt.state[p] = {"step": torch.tensor(float(S)), "exp_avg": torch.from_numpy(m[k].copy()),
                            "exp_avg_sq": torch.from_numpy(v[k].copy())}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "lr_scheduler.step() before optimizer.step()"
        for _ in range(S):
            agent.policy_lr_schedule.step()
    agent.total_it = S


def run_training(f, agent, feeder, rep, config, algo, B, S, A, L, M, K, args):
    import numpy as np
    import torch
    constraint = not config["noreg"]
    k = int(B * config["proportion"])  # OTDF.train: int(batch_size * proportion)
    N = k + B
    g = {}
    for side in ("src", "tar"):
        g[f"{side}_state"] = dset(f, f"steps/{side}_state", (K, B, S), np.float32)
        g[f"{side}_action"] = dset(f, f"steps/{side}_action", (K, B, A), np.float32)
        g[f"{side}_next_state"] = dset(f, f"steps/{side}_next_state", (K, B, S), np.float32)
        g[f"{side}_reward"] = dset(f, f"steps/{side}_reward", (K, B), np.float32)
        g[f"{side}_not_done"] = dset(f, f"steps/{side}_not_done", (K, B), np.float32)
    if algo == "iql-star":
        if "steps/src_cost" in f:
            rep.notes.append("iql-star trace has steps/src_cost; ignored")
        cost = None
    else:
        cost = dset(f, "steps/src_cost", (K, B))
    kept = dset(f, "steps/kept_index")
    if kept.ndim != 2 or kept.shape[0] != K:
        fail(f"trace: steps/kept_index has shape {kept.shape}, expected ({K}, {k})")
    kept = kept.astype(np.int64)
    if constraint:
        pol_noise = dset(f, "steps/policy_noise", (K, N, A), np.float32)
        vae_noise = dset(f, "steps/vae_noise", (K, N, M, L), np.float32)
    else:
        for n in ("steps/policy_noise", "steps/vae_noise"):
            if n in f:
                rep.notes.append(f"{n} present without the constraint; the official code "
                                 f"draws no such noise (ignored)")
    ours = {q: dset(f, f"steps/{q}", (K,)) for q in ("v_loss", "q_loss", "actor_loss", "mean_log_prob")}
    ours_lr = dset(f, "steps/actor_lr", (K,)) if "steps/actor_lr" in f else None

    rec = {"v": [], "q": [], "pi": [], "logp": [], "lr": [], "state": [], "clipped": 0, "terminals": 0,
           "logstd_clamped": 0, "logstd_entries": 0}
    orig_v, orig_q, orig_pi = agent.update_v_function, agent.update_q_functions, agent.update_policy
    orig_dp = agent.vae_policy.dataset_prob
    orig_policy_forward = agent.policy.forward

    def policy_forward_wrap(x, *a, **kw):  # Policy.forward: the constraint's sample (bc_loss bypasses it)
        with torch.no_grad():
            raw = agent.policy.network(x).chunk(2, dim=1)[1]
            rec["logstd_clamped"] += int(((raw < -20) | (raw > 2)).sum().item())
            rec["logstd_entries"] += raw.numel()
        return orig_policy_forward(x, *a, **kw)

    def v_wrap(state_batch, action_batch, *a, **kw):
        rec["state"].append(state_batch.detach().clone())
        loss, adv = orig_v(state_batch, action_batch, *a, **kw)
        rec["v"].append(float(loss.item()))
        return loss, adv

    def q_wrap(*a, **kw):
        loss = orig_q(*a, **kw)
        rec["q"].append(float(loss.item()))
        return loss

    def pi_wrap(advantage_batch, *a, **kw):
        rec["lr"].append(float(agent.policy_optimizer.param_groups[0]["lr"]))
        rec["clipped"] += int((torch.exp(agent.temp * advantage_batch.detach()) > 100.0).sum().item())
        loss = orig_pi(advantage_batch, *a, **kw)
        rec["pi"].append(float(loss.item()))
        return loss

    def dp_wrap(*a, **kw):
        w = orig_dp(*a, **kw)
        rec["logp"].append(float(w.detach().mean().item()))
        return w

    agent.update_v_function, agent.update_q_functions = v_wrap, q_wrap
    agent.update_policy, agent.vae_policy.dataset_prob = pi_wrap, dp_wrap
    agent.policy.forward = policy_forward_wrap

    class SrcBuffer:
        def __init__(self):
            self.batch = None

        def sample(self, batch_size):
            assert batch_size == B
            return self.batch

    class TarBuffer(SrcBuffer):
        pass

    src, tar = SrcBuffer(), TarBuffer()
    vae_before = snapshot(agent.vae_policy)
    with feeder.patched():
        for t in range(K):
            feeder.where = f"training step {t}"
            T = lambda a: torch.from_numpy(np.ascontiguousarray(a))
            if cost is None:
                c32 = -torch.arange(B, dtype=torch.float32)  # topk keeps 0..B-1 in order
            else:
                c32 = torch.from_numpy(cost[t].astype(np.float32))
            cn, idx_off = official_topk(c32, k)
            rows = [g["src_state"][t], g["src_action"][t], g["src_next_state"][t],
                    g["src_reward"][t], g["src_not_done"][t]]
            perm_src = match_kept(t, cn.numpy(), idx_off.numpy(), kept[t], rows)
            perm = np.concatenate([perm_src, k + np.arange(B)])
            src.batch = (T(g["src_state"][t]), T(g["src_action"][t]), T(g["src_next_state"][t]),
                         T(g["src_reward"][t][:, None]), T(g["src_not_done"][t][:, None]), c32)
            tar.batch = (T(g["tar_state"][t]), T(g["tar_action"][t]), T(g["tar_next_state"][t]),
                         T(g["tar_reward"][t][:, None]), T(g["tar_not_done"][t][:, None]))
            if constraint:
                feeder.expect("standard_normal", T(pol_noise[t][perm]))
                feeder.expect("randn_like", T(vae_noise[t][perm]))
            rec["terminals"] += int((g["src_not_done"][t][idx_off.numpy()] == 0).sum()
                                    + (g["tar_not_done"][t] == 0).sum())
            agent.train(src, tar, config["batch_size"], None)
            feeder.assert_consumed()
            # Harness self-check: the official code must have built the batch we expected.
            want = np.concatenate([g["src_state"][t][idx_off.numpy()], g["tar_state"][t]])
            if not np.array_equal(rec["state"][-1].numpy(), want):
                fail(f"step {t}: internal error: official batch is not the expected one")
    agent.update_v_function, agent.update_q_functions = orig_v, orig_q
    agent.update_policy, agent.vae_policy.dataset_prob = orig_pi, orig_dp
    agent.policy.forward = orig_policy_forward

    if len(rec["v"]) != K or len(rec["q"]) != K or len(rec["pi"]) != K:
        fail("internal error: wrong number of recorded losses")
    if len(rec["logp"]) != (K if constraint else 0):
        fail(f"dataset_prob called {len(rec['logp'])} times in {K} steps")
    for t in range(K):
        rep.scalar("v_loss", t, ours["v_loss"][t], rec["v"][t])
        rep.scalar("q_loss", t, ours["q_loss"][t], rec["q"][t])
        rep.scalar("actor_loss", t, ours["actor_loss"][t], rec["pi"][t])
        if constraint:
            rep.scalar("mean_log_prob", t, ours["mean_log_prob"][t], rec["logp"][t])
        elif not math.isnan(float(ours["mean_log_prob"][t])):
            fail(f"step {t}: mean_log_prob = {ours['mean_log_prob'][t]} but the run has no "
                 f"constraint (expected NaN)")
        if ours_lr is not None:
            # A wrong cosine horizon changes the LR by only ~(pi t / 2H)^2 in a short trace
            # (3.6e-7 at t=20 for T_max=5e4), far below what the parameters can show, but
            # both sides compute the LR in double: compare it at 1e-10.
            rep.exact("actor_lr (optional)", t, ours_lr[t], rec["lr"][t], LR_RTOL)
    print(f"coverage: {rec['terminals']} rows with not_done = 0, {rec['clipped']} of {K * N} "
          f"exp-advantages clipped at 100 and {rec['logstd_clamped']} of {rec['logstd_entries']} "
          f"policy log-stds clamped to [-20, 2] in the {K} replayed batches")
    if args.expect_terminals and rec["terminals"] == 0:
        fail("--expect-terminals: no replayed batch holds a row with not_done = 0")
    if args.expect_clip and rec["clipped"] == 0:
        fail("--expect-clip: the official clamp(max=100) cut no exp-advantage in the replay")

    vae_after = snapshot(agent.vae_policy)
    for n in vae_before:
        if not np.array_equal(vae_before[n], vae_after[n]):
            fail(f"internal error: official training changed vae_policy/{n}")


def check(args, rep):
    import numpy as np
    import torch
    import h5py
    torch.set_num_threads(1)
    otdf_mod = import_official(args.official)
    with h5py.File(args.trace, "r") as f:
        fmt = attr(f, "format", str)
        if fmt != "otdf-trace-1":
            fail(f"trace format {fmt!r}, expected 'otdf-trace-1'")
        config, ypath, algo = official_config(f, args.official, rep)
        B, S, A = attr(f, "batch_size", int), attr(f, "state_dim", int), attr(f, "action_dim", int)
        L, M = attr(f, "latent_dim", int), attr(f, "samples", int)
        K, P = attr(f, "trace_steps", int), attr(f, "pretrain_steps_traced", int)
        start = attr(f, "trace_from", int, required=False) or 0
        vae_steps = attr(f, "vae_steps", int)
        if start < 0 or (start > 0 and P != 0):
            fail(f"trace: trace_from {start} with {P} pre-training steps (a trace from S > 0 has none)")
        print(f"trace {args.trace}: algo={algo} robot={attr(f, 'robot', str)} "
              f"shift={attr(f, 'shift', str)} from step {start}, K={K} P={P} vae_steps={vae_steps} "
              f"weight={int(config['weight'])} proportion={config['proportion']} "
              f"noreg={int(config['noreg'])} reg_weight={config['reg_weight']}")
        print(f"official config: {ypath}")
        if B != config["batch_size"]:
            fail(f"trace batch_size {B} but the official run samples {config['batch_size']}; "
                 f"cannot replay")
        if K <= 0:
            fail("trace_steps must be > 0")

        agent = otdf_mod.OTDF(config, torch.device("cpu"))
        compare_hyper(f, config, agent, rep)
        if L != agent.vae_policy.latent_dim:
            fail(f"trace latent_dim {L}, official 2*action_dim = {agent.vae_policy.latent_dim}")

        init = {}
        for net in NETS:
            if f"init/{net}" not in f and net == "vae_policy" and config["noreg"]:
                rep.notes.append("init/vae_policy absent (no constraint): official VAE left random")
                continue
            init[net] = group_params(f, f"init/{net}")
            load_net(getattr(agent, net), init[net], f"init/{net}")
        for n in init["q_funcs"] if start == 0 else []:
            if not np.array_equal(init["q_funcs"][n], init["target_q_funcs"][n]):
                fail(f"init/target_q_funcs/{n} != init/q_funcs/{n}: the official target is a "
                     f"deep copy of Q at construction")

        feeder = NoiseFeeder()
        constraint = not config["noreg"]
        if P > 0:
            if not constraint:
                fail(f"trace has {P} pre-training steps but no constraint: the official code "
                     f"pre-trains the VAE only without --noreg")
            if P > vae_steps:
                fail(f"pretrain_steps_traced {P} > vae_steps {vae_steps}")
            run_pretrain(f, agent, feeder, rep, B, S, A, L, P)
        if constraint:
            ti = group_params(f, "train_init/vae_policy")
            if P > 0 and P == vae_steps:
                after = group_params(f, "pretrain/params_after/vae_policy")
                for n in ti:
                    if not np.array_equal(ti[n], after[n]):
                        fail(f"trace inconsistent: P == vae_steps but train_init/vae_policy/{n} "
                             f"!= pretrain/params_after/vae_policy/{n}")
            load_net(agent.vae_policy, ti, "train_init/vae_policy")
        elif "train_init" in f:
            rep.notes.append("train_init present without the constraint (ignored)")

        if start > 0:
            load_optimizers(f, agent, start)
        run_training(f, agent, feeder, rep, config, algo, B, S, A, L, M, K, args)

        final = {net: snapshot(getattr(agent, net)) for net in TRAINED_NETS}
        for net in TRAINED_NETS:
            fin = group_params(f, f"final/{net}")
            got = final[net]
            if set(fin) != set(got):
                fail(f"final/{net} names differ: {sorted(set(fin) ^ set(got))}")
            for n in got:
                ref = 0.0
                if net == "target_q_funcs":
                    ref = float(np.linalg.norm(final["q_funcs"][n].astype(np.float64)
                                               - init["q_funcs"][n].astype(np.float64)))
                rep.tensor(f"final {net}", f"{net}/{n}", fin[n], got[n], init[net][n], ref,
                           max(args.param_rtol, args.rtol))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("trace")
    ap.add_argument("--official", default=DEFAULT_OFFICIAL)
    ap.add_argument("--rtol", type=float, default=1e-4)
    ap.add_argument("--loss-floor", type=float, default=1e-6,
                    help="absolute floor of the loss relative-error denominator")
    ap.add_argument("--param-rtol", type=float, default=1e-3,
                    help="tolerance of the trained parameters after step K, relative to how far the "
                         "official run moved them. Losses agree to ~1e-5 over K=20 steps and the "
                         "parameters after 1-5 steps to ~1.6e-5; later, a few hidden units whose ReLU "
                         "pre-activation lies within float32 round-off of 0 for some batch row take the "
                         "other branch in one of the two programs, and Adam (whose step does not scale "
                         "with the gradient) carries that into their weights: measured 1.5-3.4e-4 at "
                         "K=10-20 (5 hidden units hold 85%% of the difference), while the wrong forms "
                         "give 1e-2 and more")
    ap.add_argument("--pretrain-rtol", type=float, default=1e-3,
                    help="tolerance of the VAE parameters after pre-training (at least --rtol)")
    ap.add_argument("--skip-missing", action="store_true")
    ap.add_argument("--expect-terminals", action="store_true",
                    help="fail unless a replayed batch holds a row with not_done = 0")
    ap.add_argument("--expect-clip", action="store_true",
                    help="fail unless the official clamp(max=100) cuts an exp-advantage in the replay")
    ap.add_argument("--expect-fail", action="store_true")
    args = ap.parse_args()
    args.official = os.path.normpath(args.official)
    if not os.path.isfile(os.path.join(args.official, "algo", "OTDF.py")):
        if args.skip_missing:
            print(f"SKIP: official OTDF code not found at {args.official}")
            return 0
        print(f"ERROR: official OTDF code not found at {args.official}", file=sys.stderr)
        return 2
    status, msg = 0, ""
    rep = Report(args.rtol, args.loss_floor, args.pretrain_rtol)
    try:
        check(args, rep)
        status = 1 if rep.failures else 0
    except CheckFailure as e:
        status, msg = 1, str(e)
    except Exception:
        import traceback
        traceback.print_exc()
        print("ERROR: checker crashed", file=sys.stderr)
        return 2
    if rep.rows:
        print("summary (relative errors)%s:" % (" up to the failure" if msg else ""))
        rep.print_table()
    for n in rep.notes:
        print("note:", n)
    if status == 0:
        print(f"PASS {args.trace}: losses within rtol {args.rtol:g}, parameters within "
              f"{max(args.param_rtol, args.rtol):g}"
              + ("  (but --expect-fail was given)" if args.expect_fail else ""))
    else:
        lines = [msg] if msg else rep.failures
        print(f"FAIL {args.trace}: " + lines[0])
        for l in lines[1:20]:
            print("  - " + l)
        if len(lines) > 20:
            print(f"  ... and {len(lines) - 20} more")
        if args.expect_fail:
            print("(failure expected: --expect-fail)")
    if args.expect_fail:
        return 0 if status == 1 else 1
    return status


if __name__ == "__main__":
    sys.exit(main())

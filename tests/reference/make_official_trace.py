#!/usr/bin/python3
"""Test tool: write an `otdf-trace-1` HDF5 trace produced by the OFFICIAL OTDF code itself
(random networks, rows of a real target dataset, random OT scores, recorded noise), so that
check_official.py can be tested without the C++ program.

Deliberately wrong variants (the attributes still look official, the checker must FAIL):
  --actor-weighting per_sample : policy loss mean(exp_adv.squeeze(1) * bc) instead of the
                                 official mean(exp_adv * bc) (= mean(exp_adv) * mean(bc))
  --max-step H (H != yaml)     : actor CosineAnnealingLR with T_max = H
  --double                     : run the official code in float64 (a correct run with
                                 different rounding; the checker must PASS)
Our batch order is made different from the official top-k order (kept rows sorted by
index) so the checker's permutation is exercised.
"""
import argparse
import contextlib
import importlib.util
import os
import sys

import h5py
import numpy as np
import torch
import yaml

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DATA = os.path.join(REPO, "..", "shared", "data", "otdf-target", "halfcheetah_kinematic_medium.hdf5")
NETS = ["policy", "q_funcs", "target_q_funcs", "v_func", "vae_policy"]


class Stop(Exception):
    pass


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--official", default=os.path.join(REPO, "..", "shared", "reference", "official-otdf"))
    ap.add_argument("--data", default=DATA)
    ap.add_argument("--algo", choices=["otdf", "iql-star"], default="otdf")
    ap.add_argument("--weight", type=int, choices=[0, 1], default=1)
    ap.add_argument("--reg-weight", type=float, default=0.1)
    ap.add_argument("--proportion", type=float, default=0.8)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--pretrain", type=int, default=50, help="traced pre-training steps P")
    ap.add_argument("--vae-steps", type=int, default=None, help="total pre-training steps (>= P)")
    ap.add_argument("--actor-weighting", choices=["batch_mean", "per_sample"], default="batch_mean")
    ap.add_argument("--max-step", type=float, default=None)
    ap.add_argument("--double", action="store_true")
    ap.add_argument("--write-lr", action="store_true", help="also write the optional steps/actor_lr")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(a.seed)
    rng = np.random.default_rng(a.seed)
    dt = torch.float64 if a.double else torch.float32

    spec = importlib.util.spec_from_file_location("official_OTDF", os.path.join(a.official, "algo", "OTDF.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    with open(os.path.join(a.official, "config", "otdf", "halfcheetah.yaml")) as fh:
        config = yaml.safe_load(fh)
    yaml_max_step = config["max_step"]

    with h5py.File(a.data, "r") as d:
        obs, act, nobs = d["observations"][()], d["actions"][()], d["next_observations"][()]
        rew, nd = d["rewards"][()].reshape(-1), 1.0 - d["terminals"][()].reshape(-1)
    n_rows, S, A = obs.shape[0], obs.shape[1], act.shape[1]
    L, M, B = 2 * A, 10, config["batch_size"]
    iql = a.algo == "iql-star"
    noreg = iql or a.reg_weight == 0
    prop = 1.0 if iql else a.proportion
    config.update({"state_dim": S, "action_dim": A, "max_action": 1.0, "weight": bool(a.weight) and not iql,
                   "proportion": prop, "noreg": noreg, "reg_weight": a.reg_weight})
    if a.max_step is not None:
        config["max_step"] = a.max_step  # wrong horizon (attribute below stays the yaml value)
    ag = mod.OTDF(config, torch.device("cpu"))
    sd = lambda m: {k: v.detach().float().numpy().copy() for k, v in m.state_dict().items()}
    init = {n: sd(getattr(ag, n)) for n in NETS}
    if a.double:
        for n in NETS:
            getattr(ag, n).double()  # keeps the Parameter objects the optimizers hold

    # --- noise injection: queued tensors returned in call order
    queue = []
    T = lambda x: torch.as_tensor(np.ascontiguousarray(x)).to(dt)

    def take(shape):
        t = queue.pop(0)
        assert tuple(t.shape) == tuple(shape), (t.shape, shape)
        return t
    import torch.distributions.normal as tdn
    torch.randn_like = lambda x, *u, **v: take(x.shape)
    tdn._standard_normal = lambda shape, dtype=None, device=None: take(shape)

    out = {"attrs": {}, "ds": {}}
    P = 0 if noreg else a.pretrain
    V = P if a.vae_steps is None else a.vae_steps
    V = 0 if noreg else V
    # --- pre-training through the official train_vae
    if V > 0:
        pre = {"states": [], "actions": [], "noise": [], "loss": []}

        class Buf:
            t = 0

            def sample(self, bs):
                if self.t == P:
                    out["after"] = sd(ag.vae_policy)
                if self.t == V:
                    raise Stop()
                i = rng.integers(0, n_rows, bs)
                z = rng.standard_normal((bs, L)).astype(np.float32)
                if self.t < P:
                    pre["states"].append(obs[i]); pre["actions"].append(act[i]); pre["noise"].append(z)
                queue.append(T(z))
                self.t += 1
                return T(obs[i]), T(act[i]), T(nobs[i]), T(rew[i, None]), T(nd[i, None])
        orig_bw = torch.Tensor.backward

        def bw(self, *u, **v):
            if len(pre["loss"]) < P:
                pre["loss"].append(float(self.item()))
            return orig_bw(self, *u, **v)
        torch.Tensor.backward = bw

        class W:
            def add_scalar(self, *u, **v):
                pass
        try:
            ag.train_vae(Buf(), B, W())
        except Stop:
            pass
        torch.Tensor.backward = orig_bw
        if P > 0:
            for k, v in pre.items():
                out["ds"]["pretrain/" + k] = np.array(v, dtype=np.float64 if k == "loss" else np.float32)
            for k, v in out["after"].items():
                out["ds"]["pretrain/params_after/vae_policy/" + k] = v
    if not noreg:
        for k, v in sd(ag.vae_policy).items():
            out["ds"]["train_init/vae_policy/" + k] = v

    # --- training through the official train()
    rec = {"v_loss": [], "q_loss": [], "actor_loss": [], "mean_log_prob": [], "actor_lr": []}
    ov, oq, op, odp = ag.update_v_function, ag.update_q_functions, ag.update_policy, ag.vae_policy.dataset_prob

    def v_w(*u, **v):
        l, adv = ov(*u, **v); rec["v_loss"].append(l.item()); return l, adv

    def q_w(*u, **v):
        l = oq(*u, **v); rec["q_loss"].append(l.item()); return l

    def p_w(adv, s, act_b):
        rec["actor_lr"].append(ag.policy_optimizer.param_groups[0]["lr"])
        l = op(adv, s, act_b)
        if a.actor_weighting == "per_sample":  # WRONG on purpose: per-sample AWR weighting
            e = torch.exp(ag.temp * adv.detach()).clamp(max=100.0)
            bc = ag.policy.bc_loss(s, act_b)
            l = l - torch.mean(e * bc) + torch.mean(e.squeeze(1) * bc)
        rec["actor_loss"].append(l.item())
        return l

    def dp_w(*u, **v):
        w = odp(*u, **v); rec["mean_log_prob"].append(w.detach().mean().item()); return w
    ag.update_v_function, ag.update_q_functions, ag.update_policy, ag.vae_policy.dataset_prob = v_w, q_w, p_w, dp_w

    K = a.steps
    k = int(B * prop)
    st = {n: [] for n in ["src_state", "src_action", "src_next_state", "src_reward", "src_not_done", "src_cost",
                          "tar_state", "tar_action", "tar_next_state", "tar_reward", "tar_not_done",
                          "kept_index", "policy_noise", "vae_noise"]}

    class Src:
        def sample(self, bs):
            return self.b
    src, tar = Src(), Src()
    for t in range(K):
        i, j = rng.integers(0, n_rows, B), rng.integers(0, n_rows, B)
        cost = -rng.uniform(0.0, 1.0, B) * 1e-3  # "raw OT scores" (higher = closer)
        c32 = torch.tensor(-np.arange(B), dtype=torch.float32) if iql else torch.tensor(cost, dtype=torch.float32)
        cn = (c32 - c32.max()) / (c32.max() - c32.min())
        idx = torch.topk(cn, k)[1].numpy()
        ours = np.sort(idx)  # our batch order differs from the official top-k order
        st["kept_index"].append(ours)
        for side, r in (("src", i), ("tar", j)):
            st[side + "_state"].append(obs[r]); st[side + "_action"].append(act[r])
            st[side + "_next_state"].append(nobs[r]); st[side + "_reward"].append(rew[r])
            st[side + "_not_done"].append(nd[r])
        st["src_cost"].append(cost)
        src.b = (T(obs[i]), T(act[i]), T(nobs[i]), T(rew[i, None]), T(nd[i, None]), c32)
        tar.b = (T(obs[j]), T(act[j]), T(nobs[j]), T(rew[j, None]), T(nd[j, None]))
        if not noreg:
            pn = rng.standard_normal((k + B, A)).astype(np.float32)   # in OUR row order
            vn = rng.standard_normal((k + B, M, L)).astype(np.float32)
            st["policy_noise"].append(pn); st["vae_noise"].append(vn)
            where = {int(x): r for r, x in enumerate(ours)}
            order = [where[int(x)] for x in idx] + list(range(k, k + B))  # official row -> our row
            queue.extend([T(pn[order]), T(vn[order])])
        ag.train(src, tar, B, None)
        assert not queue
        if noreg:
            rec["mean_log_prob"].append(float("nan"))
    for n, v in st.items():
        if v and not (iql and n == "src_cost"):
            out["ds"]["steps/" + n] = np.array(v, dtype=np.int64 if n == "kept_index" else
                                               np.float64 if n == "src_cost" else np.float32)
    for n, v in rec.items():
        if n != "actor_lr" or a.write_lr:
            out["ds"]["steps/" + n] = np.array(v, dtype=np.float64)

    with h5py.File(a.out, "w") as f:
        at = dict(format="otdf-trace-1", algo=a.algo, robot="halfcheetah", shift="kinematic",
                  actor_weighting="batch_mean")
        for n, v in at.items():
            f.attrs[n] = v
        ints = dict(state_dim=S, action_dim=A, latent_dim=L, batch_size=B, trace_steps=K,
                    pretrain_steps_traced=P, vae_steps=V if not noreg else 0, samples=M,
                    weight=int(config["weight"]), noreg=int(noreg), hidden_sizes=config["hidden_sizes"],
                    vae_hidden=750)
        for n, v in ints.items():
            f.attrs[n] = np.int64(v)
        fl = dict(max_action=1.0, proportion=prop, reg_weight=a.reg_weight, gamma=config["gamma"],
                  tau=config["tau"], lam=config["lam"], temp=config["temp"], actor_lr=config["actor_lr"],
                  critic_lr=config["critic_lr"], vae_lr=1e-3, max_step=yaml_max_step,
                  exp_adv_max=100.0)
        for n, v in fl.items():
            f.attrs[n] = np.float64(v)
        for n in NETS:
            for p, v in init[n].items():
                f["init/%s/%s" % (n, p)] = v
        for n, v in out["ds"].items():
            f[n] = v
        for n in NETS[:4]:
            for p, v in sd(getattr(ag, n)).items():
                f["final/%s/%s" % (n, p)] = v
    print("wrote", a.out)


if __name__ == "__main__":
    main()

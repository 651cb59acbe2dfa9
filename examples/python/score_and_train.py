#!/usr/bin/python3
"""Score real target data, train briefly, evaluate: the OTDF pipeline from Python.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/score_and_train.py \\
        --target ../shared/data/otdf-target/halfcheetah_kinematic_medium.hdf5 --out /tmp/otdf-py

1. The target dataset: a real OTDF target file (robot and shift from its name).
2. A source dataset made with otdf's own source-domain environment: episodes of a noisy
   zero-mean random policy (a stand-in for D4RL's source data, which is not shipped here).
3. otdf.score: the OT deviation of every source transition (official OTDF defaults, so the
   source is read as d4rl.qlearning_dataset makes it: time-limit rows and the last row dropped).
4. otdf.train: a short OTDF run on source + target with the same trainer as `otdf train`.
5. otdf.load_policy + otdf.evaluate: raw and normalized returns in the target domain.
Prints a JSON summary on stdout; progress on stderr.
"""
import argparse
import json
import os
import sys

import numpy as np

import otdf

ROBOTS = ("halfcheetah", "hopper", "walker2d", "ant")
SHIFTS = ("kinematic", "morph", "gravity")


def task_of(path):
    """robot and shift from an OTDF target file name (e.g. hopper_gravity_0.5_medium.hdf5)."""
    parts = os.path.basename(path).split("_")
    if len(parts) < 2 or parts[0] not in ROBOTS or parts[1] not in SHIFTS:
        raise SystemExit(f"{path}: not an OTDF target file name (ROBOT_SHIFT_..., e.g. halfcheetah_kinematic_medium)")
    return parts[0], parts[1]


def random_source(robot, rows, seed, horizon):
    """`rows` transitions of Gaussian actions (std 0.5, clipped) in the source domain."""
    env = otdf.make_env(robot, "none", max_episode_steps=horizon)
    rng = np.random.default_rng(seed)
    cols = {k: [] for k in ("observations", "actions", "next_observations", "rewards", "terminals", "timeouts")}
    obs, _ = env.reset(seed=seed)
    for _ in range(rows):
        act = np.clip(rng.normal(0.0, 0.5, env.action_space.shape), -1, 1).astype(np.float32)
        nxt, reward, terminated, truncated, _ = env.step(act)
        for key, value in zip(cols, (obs, act, nxt, reward, terminated, truncated)):
            cols[key].append(value)
        obs = env.reset()[0] if terminated or truncated else nxt
    data = {k: np.asarray(v, dtype=np.float32) for k, v in cols.items()}
    data["terminals"], data["timeouts"] = data["terminals"].astype(bool), data["timeouts"].astype(bool)
    return data


def main():
    shared = os.environ.get("OTDF_SHARED", os.path.join(os.path.dirname(__file__), "..", "..", "..", "shared"))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target", default=os.path.join(shared, "data", "otdf-target", "halfcheetah_kinematic_medium.hdf5"))
    ap.add_argument("--out", required=True, help="working directory (created): source.hdf5, run/")
    ap.add_argument("--source-rows", type=int, default=20000)
    ap.add_argument("--steps", type=int, default=2000, help="training steps")
    ap.add_argument("--eval-episodes", type=int, default=5)
    ap.add_argument("--horizon", type=int, default=1000, help="episode length (source data and evaluation)")
    ap.add_argument("--small-nets", action="store_true", help="32-unit networks (smoke tests)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=0)
    args = ap.parse_args()

    robot, shift = task_of(args.target)
    os.makedirs(args.out, exist_ok=True)
    target = otdf.load_d4rl(args.target)
    source = random_source(robot, args.source_rows, args.seed, args.horizon)
    source_file = os.path.join(args.out, "source.hdf5")
    otdf.save_d4rl(source_file, source)

    scores = otdf.score(source, target, threads=args.threads, quiet=False)
    kept = scores >= np.quantile(scores, 0.2)  # what the top-80 % filter keeps, over the whole set
    print(f"scores: {len(scores)} source rows, mean {scores.mean():.4f}, kept-mean {scores[kept].mean():.4f}",
          file=sys.stderr)

    config = dict(robot=robot, shift=shift, source=source_file, target=os.path.abspath(args.target),
                  steps=args.steps, eval_freq=max(1, args.steps // 2), eval_episodes=args.eval_episodes,
                  eval_horizon=args.horizon, vae_steps=min(1000, args.steps), seed=args.seed, threads=args.threads)
    if args.small_nets:
        config.update(hidden_sizes=32, vae_hidden=32, batch_size=32)
    summary = otdf.train(config, out=os.path.join(args.out, "run"), resume=True)

    policy = otdf.load_policy(os.path.join(args.out, "run"))
    env = otdf.make_env(robot, shift, max_episode_steps=args.horizon)
    result = otdf.evaluate(policy, env, episodes=args.eval_episodes, seed=args.seed + 1000, threads=args.threads)
    json.dump({"robot": robot, "shift": shift, "source_rows": len(source["rewards"]), "scored_rows": len(scores),
               "target_rows": len(target["rewards"]),
               "score_mean": float(scores.mean()), "score_min": float(scores.min()), "score_max": float(scores.max()),
               "train_steps": summary["steps"], "train_final_target_score": summary["final_target_score"],
               "eval_mean_return": result["mean_return"], "eval_std_return": result["std_return"],
               "eval_mean_normalized": result["mean_normalized"]}, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()

"""otdf.train runs the trainer of `otdf train`; otdf.load_policy gives the run's actor, whose
evaluation reproduces the run's own logged evaluation; Ctrl-C stops a run resumably."""
import csv
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import otdf
from conftest import TINY  # noqa: E402  (after the skip)


def last_row(run):
    with open(os.path.join(run, "progress.csv")) as f:
        return list(csv.DictReader(f))[-1]


def test_train_writes_a_finished_run(tiny_run):
    run, summary = tiny_run
    assert summary["finished"] is True and summary["steps"] == 40 and summary["algo"] == "otdf"
    for name in ("config.yaml", "progress.csv", "scores.hdf5", "summary.json"):
        assert (run / name).exists(), name
    assert float(last_row(run)["step"]) == 40


def test_policy_reproduces_the_logged_evaluation(tiny_run):
    """otdf eval's protocol: the eval env's reset streams start at seed + 100."""
    run, summary = tiny_run
    policy = otdf.load_policy(run)
    assert policy.info["step"] == 40 and policy.info["robot"] == "halfcheetah"
    obs = np.random.default_rng(0).normal(size=(4, 17))
    act = policy(obs)
    assert act.shape == (4, 6) and np.all(np.abs(act) <= 1)
    np.testing.assert_allclose(policy(obs[1]), act[1], rtol=1e-5, atol=1e-7)  # float GEMMs of another batch size
    row = last_row(run)
    for shift, key in (("kinematic", "target_return"), ("none", "source_return")):
        env = otdf.make_env("halfcheetah", shift, max_episode_steps=TINY["eval_horizon"])
        r = otdf.evaluate(policy, env, episodes=TINY["eval_episodes"], seed=TINY["seed"] + 100, threads=1)
        assert r["mean_return"] == float(row[key]), shift
    assert summary["final_target_score"] == pytest.approx(
        otdf.evaluate(policy, otdf.make_env("halfcheetah", "kinematic", TINY["eval_horizon"]),
                      TINY["eval_episodes"], TINY["seed"] + 100, threads=1)["mean_normalized"], rel=1e-12)


def test_resume_of_a_finished_run_and_config_errors(tiny_run, data_dir, tmp_path):
    run, summary = tiny_run
    again = otdf.train(dict(TINY, source=str(data_dir / "source.hdf5"), target=str(data_dir / "target.hdf5")),
                       out=run, resume=True, quiet=True)
    assert again == summary
    with pytest.raises(ValueError, match="exists \\(use resume to continue it\\)"):
        otdf.train(dict(TINY), out=run)
    with pytest.raises(ValueError, match="config dict: unknown key 'stepz'"):
        otdf.train(dict(TINY, stepz=3), out=tmp_path / "r")
    with pytest.raises(ValueError, match="not a run directory"):
        otdf.load_policy(tmp_path)


def test_yaml_config_with_overrides(data_dir, tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("".join(f"{k}: {v}\n" for k, v in TINY.items()) + f"source: {data_dir / 'source.hdf5'}\n"
                   f"target: {data_dir / 'target.hdf5'}\n")
    s = otdf.train(cfg, out=tmp_path / "run", quiet=True, steps=20, algo="iql-star")
    assert s["steps"] == 20 and s["algo"] == "iql-star" and s["finished"]


def test_foreign_scores_need_accept_foreign_scores(data_dir, tmp_path):
    """A .npy of scores has no provenance: refused naming the keyword (the message named the
    program's flag, and no keyword could set it); accepted with accept_foreign_scores=True."""
    scores = tmp_path / "scores.npy"
    np.save(scores, otdf.score(otdf.load_d4rl(data_dir / "source.hdf5"), otdf.load_d4rl(data_dir / "target.hdf5")))
    cfg = dict(TINY, source=str(data_dir / "source.hdf5"), target=str(data_dir / "target.hdf5"), scores=str(scores))
    with pytest.raises(ValueError, match=r"is a \.npy.*pass accept_foreign_scores=True to use it anyway"):
        otdf.train(cfg, out=tmp_path / "refused", quiet=True)
    assert not (tmp_path / "refused").exists()
    s = otdf.train(cfg, out=tmp_path / "run", quiet=True, accept_foreign_scores=True)
    assert s["finished"] and s["steps"] == TINY["steps"] and s["scores_file"] == str(scores)


def test_config_strings_outside_the_bmp(data_dir, tmp_path):
    """A config string with a character beyond U+FFFF (JSON writes it as a surrogate pair,
    which YAML refuses) reaches the trainer intact."""
    source = tmp_path / "sr\U0001F600c.hdf5"
    shutil.copyfile(data_dir / "source.hdf5", source)
    s = otdf.train(dict(TINY, steps=20, source=str(source), target=str(data_dir / "target.hdf5")),
                   out=tmp_path / "run", quiet=True)
    assert s["finished"] and s["source_file"].endswith("sr\U0001F600c.hdf5")


def test_ctrl_c_interrupts_and_resume_finishes(data_dir, tmp_path):
    """SIGINT once the step-50 checkpoint exists: KeyboardInterrupt, the run is kept, and
    resume=True (same config) finishes it."""
    run = tmp_path / "long"
    cfg = dict(TINY, steps=LONG_STEPS, eval_freq=50, source=str(data_dir / "source.hdf5"),
               target=str(data_dir / "target.hdf5"))
    code = f"import otdf; otdf.train({cfg!r}, out={str(run)!r}, quiet=True)"
    p = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while len(list((run / "checkpoints").glob("*.ckpt"))) < 2 and time.time() < deadline and p.poll() is None:
        time.sleep(0.02)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode != 0 and "KeyboardInterrupt" in err, err
    interrupted_at = int(float(last_row(run)["step"]))
    assert 50 <= interrupted_at < LONG_STEPS
    s = otdf.train(cfg, out=run, resume=True, quiet=True)
    assert s["finished"] and s["steps"] == LONG_STEPS


LONG_STEPS = 400  # the resume runs the rest: about 2 s

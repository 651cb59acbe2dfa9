"""otdf.sinkhorn / otdf.emd against POT (ot.sinkhorn, ot.emd) and otdf.score against an
independent numpy + POT implementation of the OTDF score and against the otdf program."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import otdf

# POT imports every array backend it finds (torch alone takes seconds to import); these tests
# use numpy arrays only.
for _backend in ("torch", "jax", "cupy", "tensorflow"):
    sys.modules.setdefault(_backend, None)
import ot  # POT (python3-pot, scripts/install-deps.sh)


def problem(n=30, m=20, seed=0):
    rng = np.random.default_rng(seed)
    a, b = rng.uniform(0.5, 1.5, n), rng.uniform(0.5, 1.5, m)
    return a / a.sum(), b / b.sum(), rng.uniform(0, 1, (n, m))


def test_sinkhorn_matches_pot_plan_and_log():
    a, b, M = problem()
    P, log = otdf.sinkhorn(a, b, M, 0.05, numItermax=5000, stopThr=1e-12, log=True)
    Q = ot.sinkhorn(a, b, M, 0.05, numItermax=5000, stopThr=1e-12)
    assert P.shape == (30, 20) and P.dtype == np.float64
    np.testing.assert_allclose(P, Q, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(P.sum(1), a, rtol=1e-9)
    # POT's log contract: the scalings rebuild the plan with K = exp(-M / reg).
    assert set(log) >= {"err", "niter", "u", "v", "log_u", "log_v"}
    np.testing.assert_allclose(log["u"][:, None] * np.exp(-M / 0.05) * log["v"][None, :], P, rtol=1e-9)
    assert log["err"][-1] < 1e-12 and 0 < log["niter"] <= 5000


@pytest.mark.filterwarnings("ignore:divide by zero:RuntimeWarning")  # POT's 1 / a on the zero weight
def test_sinkhorn_zero_weights_and_uniform_default():
    a, b, M = problem(12, 9, 1)
    a[3] = 0.0
    a /= a.sum()
    P = otdf.sinkhorn(a, b, M, 0.1, numItermax=3000, stopThr=1e-12)
    np.testing.assert_allclose(P, ot.sinkhorn(a, b, M, 0.1, numItermax=3000, stopThr=1e-12), rtol=1e-7, atol=1e-13)
    assert np.all(P[3] == 0)
    np.testing.assert_allclose(otdf.sinkhorn([], [], M, 0.1, numItermax=3000, stopThr=1e-12),
                               ot.sinkhorn([], [], M, 0.1, numItermax=3000, stopThr=1e-12), rtol=1e-7)


def test_sinkhorn_bad_input():
    a, b, M = problem()
    with pytest.raises(ValueError, match="Dimension mismatch"):
        otdf.sinkhorn(a[:-1], b, M, 0.1)
    with pytest.raises(ValueError, match="reg"):
        otdf.sinkhorn(a, b, M, 0.0)
    with pytest.raises(ValueError, match="method"):
        otdf.sinkhorn(a, b, M, 0.1, method="greenkhorn")
    with pytest.warns(UserWarning, match="did not converge"):
        otdf.sinkhorn(a, b, M, 0.001, numItermax=2)
    bad = M.copy()
    bad[2, 3] = np.nan
    with pytest.raises(ValueError, match=r"M\[2, 3\] is not finite"):
        otdf.sinkhorn(a, b, bad, 0.1)


def test_sinkhorn_refuses_weights_without_mass_bad_weights_and_empty_costs():
    """As otdf.emd: ValueError naming a or b, never a crash (a vector without positive weight
    and an empty M crashed the solver) nor a negative / NaN weight read as zero."""
    _, _, M = problem(4, 3, 0)
    third = [1 / 3] * 3
    with pytest.raises(ValueError, match="^sinkhorn: b has no positive weight"):
        otdf.sinkhorn([0.25] * 4, [0, 0, 0.0], M, 0.1)
    with pytest.raises(ValueError, match="^sinkhorn: a has no positive weight"):
        otdf.sinkhorn([0, 0, 0, 0.0], third, M, 0.1)
    with pytest.raises(ValueError, match=r"^sinkhorn: a\[0\] = -0.25 \(weights must be finite and non-negative\)"):
        otdf.sinkhorn([-0.25, 0.5, 0.5, 0.25], third, M, 0.1)
    with pytest.raises(ValueError, match=r"^sinkhorn: b\[1\] = nan"):
        otdf.sinkhorn([0.25] * 4, [0.5, np.nan, 0.5], M, 0.1)
    with pytest.raises(ValueError, match=r"^sinkhorn: b\[2\] = inf"):
        otdf.sinkhorn([0.25] * 4, [0, 0, np.inf], M, 0.1)
    with pytest.raises(ValueError, match=r"M is empty \(0x3\)"):
        otdf.sinkhorn([], [], np.zeros((0, 3)), 0.1)
    with pytest.raises(ValueError, match=r"M is empty \(0x3\)"):
        otdf.emd([], [], np.zeros((0, 3)))
    with pytest.raises(ValueError, match=r"^sinkhorn: cost matrix M is empty \(3x0\)"):
        otdf._core._sinkhorn(np.full(3, 1 / 3), np.zeros(0), np.zeros((3, 0)), 0.1, 10, 1e-9, 0)
    with pytest.raises(ValueError, match=r"^numItermax must be in \[-2147483648, 2147483647\], got 1099511627776"):
        otdf.sinkhorn([], [], M, 0.1, numItermax=2**40)


def test_emd_matches_pot():
    a, b, M = problem(40, 25, 2)
    P, log = otdf.emd(a, b, M, log=True)
    Q, qlog = ot.emd(a, b, M, log=True)
    np.testing.assert_allclose(P, Q, atol=1e-12)  # random costs: the optimal plan is unique
    assert log["cost"] == pytest.approx(qlog["cost"], rel=1e-12)
    assert log["result_code"] == 1 and log["warning"] is None
    # Dual optimality: u_i + v_j <= M_ij, equality on the support, objective = cost.
    assert np.all(log["u"][:, None] + log["v"][None, :] <= M + 1e-12)
    assert a @ log["u"] + b @ log["v"] == pytest.approx(log["cost"], rel=1e-10)
    with pytest.raises(ValueError, match="same sum"):
        otdf.emd(a, 2 * b, M)


def cosine(x, y):
    return 1.0 - (x @ y.T) / (np.linalg.norm(x, axis=1)[:, None] * np.linalg.norm(y, axis=1)[None, :])


def test_score_matches_independent_otdf_score():
    """-sum_j P_ij C_ij with P the entropic plan of the max-scaled cosine cost, eps = 0.05 x
    mean scaled cost, uniform marginals, per chunk: converged, so iteration order does not matter."""
    rng = np.random.default_rng(4)
    xs, xt = rng.normal(size=(70, 5)), rng.normal(size=(40, 5)) + 0.3
    s = otdf.score(xs, xt, chunk=30, max_iterations=20000, threshold=1e-13, kernel_precision="double")
    ref = []
    for r0 in range(0, 70, 30):
        c = cosine(xs[r0:r0 + 30], xt)
        ct = c / c.max()
        p = ot.sinkhorn([], [], ct, 0.05 * ct.mean(), method="sinkhorn_log", numItermax=20000, stopThr=1e-14)
        ref.append(-(p * c).sum(1))
    assert s.dtype == np.float64 and s.shape == (70,)
    np.testing.assert_allclose(s, np.concatenate(ref), rtol=1e-7)


def test_score_mappings_like_dicts_and_paths_refused(data_dir, tmp_path):
    """numpy.load of an .npz and an h5py.File are mappings of the D4RL keys, read like dicts;
    a path is refused with what to pass instead (it was "could not convert string to float")."""
    src, tar = otdf.load_d4rl(data_dir / "source.hdf5"), otdf.load_d4rl(data_dir / "target.hdf5")
    expected = otdf.score(src, tar)
    np.savez(tmp_path / "source.npz", **{k: src[k] for k in ("observations", "actions", "next_observations", "terminals",
                                                             "timeouts")})
    with np.load(tmp_path / "source.npz") as npz:
        assert np.array_equal(otdf.score(npz, tar), expected)
    import h5py
    with h5py.File(data_dir / "target.hdf5", "r") as f:
        assert np.array_equal(otdf.score(src, f), expected)
    for path in (str(data_dir / "source.hdf5"), data_dir / "source.hdf5"):
        with pytest.raises(TypeError, match="^source is a path: pass otdf.load_d4rl"):
            otdf.score(path, tar)


def test_score_dicts_features_and_layouts(data_dir):
    src, tar = otdf.load_d4rl(data_dir / "source.hdf5"), otdf.load_d4rl(data_dir / "target.hdf5")
    feats = lambda d: np.concatenate([d["observations"], d["actions"], d["next_observations"]], 1).astype(np.float64)
    from_dicts, log = otdf.score(src, tar, next_obs="stored", log=True)
    assert np.array_equal(from_dicts, otdf.score(feats(src), feats(tar)))
    # A Fortran-ordered or float32 matrix is converted, with the same result.
    assert np.array_equal(from_dicts, otdf.score(np.asfortranarray(feats(src)), feats(tar)))
    assert [c["rows"] for c in log["chunks"]] == [600] and log["settings"]["cost_fn"] == "cosine"
    shifted = otdf.score(src, tar, next_obs="shifted")
    assert shifted.shape == (599,)
    # The default is the official code's loaders: the source as d4rl.qlearning_dataset makes it
    # (time-limit rows and the last row dropped), the target shifted.
    official = otdf.score(src, tar)
    assert np.array_equal(official, otdf.score(src, tar, next_obs="official"))
    assert official.shape == (599 - int(src["timeouts"][:-1].sum()),) and src["timeouts"][:-1].any()
    # Rows out of episode order would pair states of different episodes under s' = obs[i+1].
    order = np.random.default_rng(0).permutation(600)
    shuffled = {k: v[order] for k, v in src.items()}
    for reading in ("official", "qlearning", "shifted"):
        with pytest.raises(ValueError, match=r"^source: next_observations\[i\] is not observations\[i\+1\] in \d+ of"
                                             r".*pass next_obs=\"stored\""):
            otdf.score(shuffled, tar, next_obs=reading)
    # without terminals every row but the last counts as inside an episode; a flag column of
    # another length is refused (it was read past its end)
    no_flags = {k: shuffled[k] for k in ("observations", "actions", "next_observations")}
    with pytest.raises(ValueError, match=r"^source: next_observations\[i\] is not observations"):
        otdf.score(no_flags, tar, next_obs="shifted")
    for key in ("terminals", "timeouts"):
        short = dict(src, **{key: src[key][:-5]})
        with pytest.raises(ValueError, match=rf"^source: '{key}' has 595 rows, 'observations' has 600$"):
            otdf.score(short, tar, next_obs="shifted")
    assert otdf.score(shuffled, tar, next_obs="stored").shape == (600,)
    # A dict without terminals cannot be converted; the message says what reads it as it is.
    with pytest.raises(ValueError, match=r"^source: missing key 'terminals' .*next_obs='stored'"):
        otdf.score({k: src[k] for k in ("observations", "actions", "next_observations")}, tar)


def test_uotdf_score_matches_independent_unbalanced_sinkhorn():
    """UOTDF's score, recomputed in numpy: z-score source and target together (population std
    + 1e-6), keep the first half of the columns, Euclidean cost scaled by its max, KL-relaxed
    Sinkhorn (Chizat et al.: u = (a / Kv)^tau_a, v = (b / K^T u)^tau_b, tau = lambda / (lambda +
    eps), lambda 0.05 / 0.5, eps 0.01) run to convergence; score = row marginal / its mean."""
    rng = np.random.default_rng(6)
    xs, xt = rng.normal(size=(60, 6)), 0.7 * rng.normal(size=(25, 6)) + 0.4
    s = otdf.score(xs, xt, rule="uotdf", chunk=0, max_iterations=20000, threshold=1e-13, mask_dims=0)
    both = np.vstack([xs, xt])
    mean, sd = both.mean(0), both.std(0) + 1e-6
    zs, zt = ((xs - mean) / sd)[:, :3], ((xt - mean) / sd)[:, :3]
    c = np.sqrt(((zs[:, None, :] - zt[None, :, :]) ** 2).sum(-1))
    eps = 0.01
    k = np.exp(-(c / c.max()) / eps)
    a, b = np.full(60, 1 / 60), np.full(25, 1 / 25)
    tau_a, tau_b = 0.05 / (0.05 + eps), 0.5 / (0.5 + eps)
    u, v = np.ones(60), np.ones(25)
    for _ in range(20000):
        v_old = v
        v = (b / (k.T @ u)) ** tau_b
        u = (a / (k @ v)) ** tau_a
        if np.abs(v - v_old).max() < 1e-15 * v.max():
            break
    marginal = u * (k @ v)
    assert s.shape == (60,) and np.isfinite(s).all()
    np.testing.assert_allclose(s, marginal / marginal.mean(), rtol=1e-8)
    assert s.std() > 0.1  # the scores discriminate (the check above is not between constants)


def test_uotdf_taus_follow_an_absolute_epsilon():
    """UOTDF's KL weights (0.05, 0.5) stay: tau = lambda / (lambda + epsilon) for the epsilon given."""
    x = np.random.default_rng(1).normal(size=(30, 4))
    _, log = otdf.score(x, x[:20], rule="uotdf", epsilon=0.05, mask_dims=0, log=True)
    assert log["settings"]["tau_a"] == pytest.approx(0.05 / 0.10, rel=1e-15)
    assert log["settings"]["tau_b"] == pytest.approx(0.5 / 0.55, rel=1e-15)
    _, log = otdf.score(x, x[:20], rule="uotdf", epsilon=0.05, tau_a=0.9, tau_b=0.95, mask_dims=0, log=True)
    assert (log["settings"]["tau_a"], log["settings"]["tau_b"]) == (0.9, 0.95)
    with pytest.raises(ValueError, match="only through an absolute epsilon"):
        otdf.score(x, x[:20], rule="uotdf", epsilon=0.05, relative_epsilon=True, mask_dims=0)


def test_score_errors_name_keywords():
    x = np.random.default_rng(0).normal(size=(10, 4))
    with pytest.raises(ValueError, match="^tau_a/tau_b below 1 need solver unbalanced"):
        otdf.score(x, x, tau_a=0.5)
    with pytest.raises(ValueError, match="^max_iterations must be >= 1"):
        otdf.score(x, x, max_iterations=0)
    with pytest.raises(ValueError, match="^cost must be cosine, sqeuclidean or euclidean, got 'l1'"):
        otdf.score(x, x, cost="l1")
    with pytest.raises(ValueError, match="columns"):
        otdf.score(x, x[:, :3])
    with pytest.raises(ValueError, match="missing key 'actions'"):
        otdf.score({"observations": x.astype(np.float32)}, x)
    # Out of the C type's range: ValueError naming the keyword (was TypeError with the signature).
    with pytest.raises(ValueError, match=r"^max_iterations must be in \[-2147483648, 2147483647\], got 1099511627776"):
        otdf.score(x, x, max_iterations=2**40)
    with pytest.raises(ValueError, match="^threads must be in"):
        otdf.score(x, x, threads=2**31)
    with pytest.raises(TypeError, match="^chunk must be an integer, got float"):
        otdf.score(x, x, chunk=1.5)


def dataset(n, obs, act, seed):
    rng = np.random.default_rng(seed)
    return {"observations": rng.normal(size=(n, obs)).astype(np.float32),
            "actions": rng.normal(size=(n, act)).astype(np.float32),
            "next_observations": rng.normal(size=(n, obs)).astype(np.float32)}


def test_score_refuses_dicts_of_other_dims():
    """(obs 3, act 2) against (obs 2, act 4): the same 8 feature columns, but not the same
    robot; refused with `otdf score`'s words (it was scored)."""
    with pytest.raises(ValueError, match=r"^source has \(obs 3, act 2\) dims but target has \(obs 2, act 4\)$"):
        otdf.score(dataset(20, 3, 2, 0), dataset(10, 2, 4, 1), next_obs="stored")


def test_mask_dims_only_with_rule_uotdf():
    """mask_dims has no meaning for rule otdf (it was accepted and ignored)."""
    x = np.random.default_rng(2).normal(size=(20, 6))
    with pytest.raises(ValueError, match=r"^mask_dims applies to rule='uotdf' only$"):
        otdf.score(x, x, mask_dims=2)
    with pytest.raises(ValueError, match="^mask_dims must be >= 0"):
        otdf.score(x, x, rule="uotdf", mask_dims=-1)
    # With two matrices the robot is unknown: UOTDF's mask (the Ant's 13 dims) must be said.
    with pytest.raises(ValueError, match=r"^rule='uotdf' with feature matrices needs mask_dims \(13 for the Ant"):
        otdf.score(x, x, rule="uotdf")
    assert not np.array_equal(otdf.score(x, x[:10], rule="uotdf", mask_dims=0),
                              otdf.score(x, x[:10], rule="uotdf", mask_dims=2))


SOURCE_DIR = os.environ.get("OTDF_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
SHARED = os.environ.get("OTDF_SHARED", os.environ.get("OTDF_SHARED_DEFAULT", os.path.join(SOURCE_DIR, "..", "shared")))
ANT = os.path.join(SHARED, "data", "otdf-target", "ant_kinematic_medium.hdf5")


@pytest.fixture(scope="module")
def ant_subsets():
    """400 source and 300 target rows of a real Ant file (obs 111, act 8)."""
    if not os.path.exists(ANT):
        pytest.skip(f"no real Ant data ({ANT})")
    a = otdf.load_d4rl(ANT)
    keys = ("observations", "actions", "next_observations", "rewards", "terminals")
    return {k: a[k][:400] for k in keys}, {k: a[k][1000:1300] for k in keys}


def features(d):
    return np.concatenate([d["observations"], d["actions"], d["next_observations"]], 1).astype(np.float64)


def test_uotdf_ant_mask_from_a_dict_beside_a_matrix(ant_subsets):
    """UOTDF keeps the Ant's first 13 feature dims: a source matrix takes the mask from the
    target dict (it got half the columns, scores unlike `otdf score`'s)."""
    src, tar = ant_subsets
    from_dicts = otdf.score(src, tar, rule="uotdf", next_obs="stored")
    assert np.array_equal(otdf.score(features(src), tar, rule="uotdf", next_obs="stored"), from_dicts)
    assert np.array_equal(otdf.score(src, features(tar), rule="uotdf", next_obs="stored"), from_dicts)
    assert np.array_equal(otdf.score(features(src), features(tar), rule="uotdf", mask_dims=13), from_dicts)
    assert not np.array_equal(otdf.score(features(src), features(tar), rule="uotdf", mask_dims=0), from_dicts)


def test_uotdf_ant_equals_the_program(ant_subsets, otdf_bin, tmp_path):
    src, tar = ant_subsets
    for name, d in (("s", src), ("t", tar)):
        otdf.save_d4rl(tmp_path / f"{name}.hdf5", d)
    subprocess.run([otdf_bin, "score", "--source", str(tmp_path / "s.hdf5"), "--target", str(tmp_path / "t.hdf5"),
                    "--out", str(tmp_path / "scores.hdf5"), "--rule", "uotdf", "--next-obs", "stored", "--quiet"],
                   check=True)
    import h5py
    with h5py.File(tmp_path / "scores.hdf5", "r") as f:
        cli = f["cost"][()]
    assert np.array_equal(otdf.score(features(src), tar, rule="uotdf", next_obs="stored"), cli)


@pytest.mark.parametrize("args,kw", [([], {}), (["--rule", "uotdf"], {"rule": "uotdf"}),
                                     (["--rule", "uotdf", "--epsilon", "0.05"], {"rule": "uotdf", "epsilon": 0.05}),
                                     (["--solver", "exact", "--chunk", "0"], {"solver": "exact", "chunk": 0}),
                                     # the official loaders: a d4rl.qlearning_dataset source, a shifted target
                                     (["--next-obs", "official"], {"next_obs": "official"}),
                                     (["--next-obs", "qlearning"], {"next_obs": "qlearning"})])
def test_score_equals_the_program(data_dir, otdf_bin, tmp_path, args, kw):
    """The same dispatch and defaults as `otdf score`: bit-identical scores."""
    out = tmp_path / "scores.hdf5"
    subprocess.run([otdf_bin, "score", "--source", str(data_dir / "source.hdf5"), "--target",
                    str(data_dir / "target.hdf5"), "--out", str(out), "--quiet", *args], check=True)
    import h5py
    with h5py.File(out, "r") as f:
        cli = f["cost"][()]
    py = otdf.score(otdf.load_d4rl(data_dir / "source.hdf5"), otdf.load_d4rl(data_dir / "target.hdf5"), **kw)
    assert np.array_equal(py, cli)


def test_score_releases_the_gil(main_thread_stall):
    """While otdf.score solves in a thread, the main thread keeps running Python code: its
    longest stall is a small part of the solve (it would be all of it with the GIL held)."""
    rng = np.random.default_rng(5)
    xs, xt = rng.normal(size=(1000, 8)), rng.normal(size=(800, 8))
    # Iterations doubled until the solve takes long enough to tell.
    duration, stall = main_thread_stall(
        (lambda it=it: otdf.score(xs, xt, max_iterations=it, threshold=0.0, threads=1))
        for it in (300, 600, 1200, 2400, 4800, 9600))
    assert duration > 0.2, duration
    assert stall < 0.5 * duration, (stall, duration)


CTRL_C = """
import sys, time
import numpy as np
import otdf
rng = np.random.default_rng(0)
xt = rng.normal(size=(800, 8))
kw = dict(chunk=1000, threshold=0.0, threads=1)
for iterations in (500, 1000, 2000, 4000, 8000, 16000):  # one chunk of at least 0.1 s
    t = time.perf_counter()
    otdf.score(rng.normal(size=(1000, 8)), xt, max_iterations=iterations, **kw)
    one = time.perf_counter() - t
    if one > 0.1:
        break
print(one, flush=True)
otdf.score(rng.normal(size=(40 * 1000, 8)), xt, max_iterations=iterations, **kw)
print("finished", flush=True)
"""


def test_ctrl_c_interrupts_score():
    """SIGINT during a 40-chunk solve: KeyboardInterrupt after the chunk in progress, not
    after all of them (Python only sees the signal once it runs again)."""
    p = subprocess.Popen([sys.executable, "-c", CTRL_C], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    one = float(p.stdout.readline())
    time.sleep(1.5 * one)  # inside the second chunk
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=300)
    waited = time.perf_counter() - sent
    assert p.returncode != 0 and "KeyboardInterrupt" in err and "finished" not in out, err
    assert waited < 10 * one, (waited, one)  # the rest of the solve: about 38 x one

"""otdf.load_d4rl / otdf.save_d4rl: D4RL dicts of numpy arrays, read back by h5py."""

import numpy as np
import pytest

import otdf

import h5py


def test_round_trip_and_d4rl_layout(tmp_path):
    rng = np.random.default_rng(0)
    n = 50
    d = {"observations": rng.normal(size=(n, 3)).astype(np.float32), "actions": rng.normal(size=(n, 2)),
         "next_observations": rng.normal(size=(n, 3)).astype(np.float32), "rewards": rng.normal(size=n),
         "terminals": rng.uniform(size=n) < 0.1, "timeouts": np.zeros(n, bool),
         "infos/qpos": rng.normal(size=(n, 4)), "infos/step": np.arange(n), "metadata/policy": "random"}
    otdf.save_d4rl(tmp_path / "d.hdf5", d)
    back = otdf.load_d4rl(tmp_path / "d.hdf5")
    for k in ("observations", "actions", "next_observations", "rewards"):
        assert back[k].dtype == np.float32
        np.testing.assert_array_equal(back[k], np.asarray(d[k], np.float32))
    assert back["terminals"].dtype == bool and np.array_equal(back["terminals"], d["terminals"])
    np.testing.assert_array_equal(back["infos/qpos"], d["infos/qpos"])
    assert back["infos/step"].dtype == np.int64 and back["metadata/policy"] == "random"
    with h5py.File(tmp_path / "d.hdf5", "r") as f:  # what d4rl's get_dataset reads
        assert f["rewards"].shape == (n,) and f["terminals"].dtype == bool
        np.testing.assert_array_equal(f["observations"][()], d["observations"])


def test_errors_name_the_key(tmp_path):
    with pytest.raises(ValueError, match="missing key 'actions'"):
        otdf.save_d4rl(tmp_path / "x.hdf5", {"observations": np.zeros((3, 2), np.float32)})
    with pytest.raises(ValueError, match="'rewards' has 2 rows"):
        otdf.save_d4rl(tmp_path / "x.hdf5", {"observations": np.zeros((3, 2)), "actions": np.zeros((3, 1)),
                                             "next_observations": np.zeros((3, 2)), "rewards": np.zeros(2),
                                             "terminals": np.zeros(3)})
    assert not (tmp_path / "x.hdf5").exists()
    with pytest.raises(ValueError, match="missing dataset 'actions'"):
        with h5py.File(tmp_path / "bad.hdf5", "w") as f:
            f["observations"] = np.zeros((3, 2), np.float32)
            f["rewards"] = np.zeros(3, np.float32)
            f["terminals"] = np.zeros(3, bool)
        otdf.load_d4rl(tmp_path / "bad.hdf5")
    with pytest.raises(OSError):
        otdf.load_d4rl(tmp_path / "missing.hdf5")


def minimal(n=4, **more):
    return {"observations": np.zeros((n, 2), np.float32), "actions": np.zeros((n, 1), np.float32),
            "next_observations": np.zeros((n, 2), np.float32), "rewards": np.zeros(n, np.float32),
            "terminals": np.zeros(n, bool), **more}


def test_integer_extras_exact_or_refused(tmp_path):
    """Integer extras pass through doubles on the way to the file: up to 2^53 they round-trip
    exactly; beyond it saving is refused naming the key (2^53 + 1 came back as 2^53, a uint64
    above INT64_MAX as INT64_MIN), and so is loading such a file (never a cast out of range)."""
    big = 2**53
    otdf.save_d4rl(tmp_path / "ok.hdf5", minimal(e=np.array([big, -big, 7]), u=np.array([big], np.uint64)))
    back = otdf.load_d4rl(tmp_path / "ok.hdf5")
    assert back["e"].dtype == np.int64 and back["e"].tolist() == [big, -big, 7] and back["u"].tolist() == [big]
    for value, dtype in ((big + 1, np.int64), (-big - 1, np.int64), (2**63 + 5, np.uint64)):
        with pytest.raises(ValueError, match=f"key 'e' element 1 is the integer {value}, beyond 2\\^53"):
            otdf.save_d4rl(tmp_path / "bad.hdf5", minimal(e=np.array([0, value], dtype)))
    assert not (tmp_path / "bad.hdf5").exists()
    with h5py.File(tmp_path / "h5py.hdf5", "w") as f:
        for k, v in minimal().items():
            f[k] = v
        f["infos/u"] = np.array([1, 2**63 + 5], np.uint64)
    with pytest.raises(ValueError, match="dataset 'infos/u' element 1 is the integer .*, beyond 2\\^53"):
        otdf.load_d4rl(tmp_path / "h5py.hdf5")


def test_rewards_and_flags_shapes_and_values(tmp_path):
    """(N,) or (N, 1) only (a (2, 2) array for N = 4 was flattened), flags 0/1 only (0.5 was
    saved as True), as the program's loaders require."""
    otdf.save_d4rl(tmp_path / "col.hdf5", minimal(rewards=np.arange(4.0)[:, None], terminals=np.array([[0], [1], [0], [1]])))
    back = otdf.load_d4rl(tmp_path / "col.hdf5")
    assert back["rewards"].tolist() == [0, 1, 2, 3] and back["terminals"].tolist() == [False, True, False, True]
    with pytest.raises(ValueError, match=r"'rewards' must have shape \(N,\) or \(N, 1\), got \(2, 2\)"):
        otdf.save_d4rl(tmp_path / "x.hdf5", minimal(rewards=np.zeros((2, 2))))
    with pytest.raises(ValueError, match=r"'timeouts' must have shape \(N,\) or \(N, 1\), got \(4, 1, 1\)"):
        otdf.save_d4rl(tmp_path / "x.hdf5", minimal(timeouts=np.zeros((4, 1, 1), bool)))
    with pytest.raises(ValueError, match="'terminals' must hold 0/1 flags, row 0 holds 0.5"):
        otdf.save_d4rl(tmp_path / "x.hdf5", minimal(terminals=np.full(4, 0.5)))
    with pytest.raises(ValueError, match="'timeouts' must hold 0/1 flags, row 2 holds -1.0"):
        otdf.save_d4rl(tmp_path / "x.hdf5", minimal(timeouts=np.array([0, 1, -1, 0])))
    assert not (tmp_path / "x.hdf5").exists()


def test_load_releases_the_gil(tmp_path, main_thread_stall):
    """While otdf.load_d4rl reads in a thread, the main thread keeps running Python code: its
    longest stall is a small part of the read. Tiny HDF5 chunks make the read slow (HDF5's
    per-chunk work, outside Python) on a small file."""
    def load(n):  # a call reading an n-row file
        path = tmp_path / f"{n}.hdf5"
        with h5py.File(path, "w") as f:
            for k, v in minimal(n).items():
                f.create_dataset(k, data=v, chunks=(4,) + v.shape[1:])
        return lambda: otdf.load_d4rl(path)
    duration, stall = main_thread_stall(load(n) for n in (25_000, 50_000, 100_000, 200_000, 400_000))
    assert duration > 0.2, duration
    assert stall < 0.5 * duration, (stall, duration)

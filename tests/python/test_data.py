"""otdf.load_d4rl / otdf.save_d4rl: D4RL dicts of numpy arrays, read back by h5py."""
import numpy as np
import pytest

otdf = pytest.importorskip("otdf", reason="the otdf Python module is not built")

h5py = pytest.importorskip("h5py")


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

#!/usr/bin/env python3
"""The hostile-input corpus of tests/cli/test_hostile.sh (docs/reliability.md).

    gen_corpus.py base DIR      datasets (DIR/data), configs (DIR/config), small text files
    gen_corpus.py derived DIR   score-file and checkpoint variants, derived from real outputs
                                the test made with `otdf` first: DIR/real/scores.hdf5 (otdf
                                score of data/src.hdf5 against data/tar.hdf5) and
                                DIR/real/run (a finished tiny run, hidden width 16) and
                                DIR/real/run8 (the same run with hidden width 8)

Every dataset has the shapes of HalfCheetah (obs 17, act 6) unless its name says otherwise,
so one file serves `score`, `train` and `replay`. Bad values sit in row BAD_ROW so a test can
check that the message names the row. Sizes are tiny (a few hundred rows): the whole suite
runs in a few minutes.
"""
import os
import shutil
import struct
import sys
import zlib

import h5py
import numpy as np

DIMS = {"halfcheetah": (17, 6), "hopper": (11, 3), "walker2d": (17, 6), "ant": (111, 8), "ant27": (27, 8)}  # ant27: Gym v4 Ant without contact forces
SRC_ROWS, TAR_ROWS = 300, 200
BAD_ROW = 7
FLOAT_KEYS = ["observations", "actions", "rewards", "next_observations"]


def arrays(rows, seed, robot="halfcheetah"):
    obs_dim, act_dim = DIMS[robot]
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(rows, obs_dim)).astype(np.float32)
    return {
        "observations": obs,
        "actions": rng.uniform(-1, 1, size=(rows, act_dim)).astype(np.float32),
        "rewards": rng.normal(size=rows).astype(np.float32),
        "next_observations": (obs + 0.1 * rng.normal(size=obs.shape)).astype(np.float32),
        "terminals": np.zeros(rows, dtype=bool),
    }


def write(path, a, attrs=None):
    with h5py.File(path, "w") as f:
        for k, v in a.items():
            f[k] = v
        for k, v in (attrs or {}).items():
            f.attrs[k] = v


def base(d):
    data, cfg = os.path.join(d, "data"), os.path.join(d, "config")
    os.makedirs(data, exist_ok=True)
    os.makedirs(cfg, exist_ok=True)
    p = lambda name: os.path.join(data, name)  # noqa: E731

    write(p("src.hdf5"), arrays(SRC_ROWS, 1))
    write(p("tar.hdf5"), arrays(TAR_ROWS, 2))
    write(p("other_src.hdf5"), arrays(SRC_ROWS, 3))  # same shape, other content (other hash)
    # The files above are random transitions (the cases read them with next_obs stored); these
    # are episodes (next_observations[i] = observations[i+1]), for the default reading.
    for name, rows, seed in (("src_ep.hdf5", SRC_ROWS, 1), ("tar_ep.hdf5", TAR_ROWS, 2)):
        a = arrays(rows, seed)
        a["next_observations"][:-1] = a["observations"][1:]
        write(p(name), a)
    for robot in ["hopper", "walker2d", "ant", "ant27"]:
        write(p(f"{robot}.hdf5"), arrays(SRC_ROWS, 4, robot))

    # missing keys (next_observations is optional: the qlearning conversion)
    for key in ["observations", "actions", "rewards", "terminals"]:
        a = arrays(SRC_ROWS, 1)
        del a[key]
        write(p(f"missing_{key}.hdf5"), a)

    # wrong rank
    a = arrays(SRC_ROWS, 1); a["observations"] = a["observations"][:, :, None]
    write(p("rank3_observations.hdf5"), a)
    a = arrays(SRC_ROWS, 1); a["actions"] = a["actions"].reshape(-1)
    write(p("rank1_actions.hdf5"), a)
    a = arrays(SRC_ROWS, 1); a["rewards"] = np.stack([a["rewards"], a["rewards"]], axis=1)
    write(p("rank2_rewards.hdf5"), a)
    a = arrays(SRC_ROWS, 1); a["terminals"] = np.zeros((SRC_ROWS, 2), dtype=bool)
    write(p("rank2_terminals.hdf5"), a)
    a = arrays(SRC_ROWS, 1); a["observations"] = np.float32(1.0)
    write(p("rank0_observations.hdf5"), a)

    # row-count mismatch between arrays
    for key, delta in [("actions", -1), ("rewards", +1), ("next_observations", -5), ("terminals", -1)]:
        a = arrays(SRC_ROWS, 1)
        if delta < 0:
            a[key] = a[key][:delta]
        else:
            a[key] = np.concatenate([a[key], a[key][:delta]])
        write(p(f"rows_{key}.hdf5"), a)
    a = arrays(SRC_ROWS, 1); a["timeouts"] = np.zeros(SRC_ROWS - 3, dtype=bool)
    write(p("rows_timeouts.hdf5"), a)

    # zero rows
    a = {k: v[:0] for k, v in arrays(SRC_ROWS, 1).items()}
    write(p("zero_rows.hdf5"), a)

    # NaN / +Inf / -Inf in each float array, row BAD_ROW
    for key in FLOAT_KEYS:
        for tag, val in [("nan", np.nan), ("inf", np.inf), ("ninf", -np.inf)]:
            a = arrays(SRC_ROWS, 1)
            if a[key].ndim == 2:
                a[key][BAD_ROW, 1] = val
            else:
                a[key][BAD_ROW] = val
            write(p(f"{tag}_{key}.hdf5"), a)

    # huge (finite) values: 1e30 in a few observation rows; float32 max in actions
    a = arrays(SRC_ROWS, 1); a["observations"][BAD_ROW:BAD_ROW + 5] = 1e30
    a["next_observations"][BAD_ROW:BAD_ROW + 5] = 1e30
    write(p("huge_observations.hdf5"), a)
    a = arrays(SRC_ROWS, 1); a["rewards"][BAD_ROW] = np.finfo(np.float32).max
    write(p("huge_rewards.hdf5"), a)

    # dtypes: integer observations (exact small integers: a valid numeric file), string
    # observations (not numeric), terminals that are not 0/1 flags
    a = arrays(SRC_ROWS, 1); a["observations"] = np.rint(a["observations"] * 10).astype(np.int32)
    a["next_observations"] = np.rint(a["next_observations"] * 10).astype(np.int64)
    write(p("int_observations.hdf5"), a)
    a = arrays(SRC_ROWS, 1)
    a["observations"] = np.array([b"x" * 8] * SRC_ROWS * 17, dtype="S8").reshape(SRC_ROWS, 17)
    write(p("string_observations.hdf5"), a)
    a = arrays(SRC_ROWS, 1); a["terminals"] = np.zeros(SRC_ROWS, dtype=np.float32); a["terminals"][BAD_ROW] = 0.5
    write(p("flags_terminals.hdf5"), a)

    # widths: next_observations narrower than observations
    a = arrays(SRC_ROWS, 1); a["next_observations"] = a["next_observations"][:, :16]
    write(p("width_next_observations.hdf5"), a)

    # zero-norm rows: s, a and s' all zero in row BAD_ROW (the cosine cost is undefined there)
    a = arrays(SRC_ROWS, 1)
    for key in ["observations", "actions", "next_observations"]:
        a[key][BAD_ROW] = 0
    write(p("zero_norm_row.hdf5"), a)

    # extra keys (kept verbatim: a valid file) and 'duplicate' keys: HDF5 cannot hold two
    # links of one name, so the duplicate is a group of the name holding the real dataset,
    # and a second copy of the data under infos/
    a = arrays(SRC_ROWS, 1)
    with h5py.File(p("extra_keys.hdf5"), "w") as f:
        for k, v in a.items():
            f[k] = v
        f["infos/observations"] = a["observations"]
        f["infos/qpos"] = np.zeros((SRC_ROWS, 9))
        f["metadata/note"] = np.bytes_(b"extra")
        f["foo"] = np.arange(5)
        f.attrs["observations"] = "an attribute with a dataset's name"
    with h5py.File(p("group_observations.hdf5"), "w") as f:
        for k, v in a.items():
            if k == "observations":
                f[k + "/observations"] = v
            else:
                f[k] = v

    # not HDF5 at all
    with open(p("text.hdf5"), "w") as f:
        f.write("observations,actions\n1,2\n")
    open(p("empty.hdf5"), "w").close()
    raw = open(p("src.hdf5"), "rb").read()
    with open(p("truncated.hdf5"), "wb") as f:
        f.write(raw[: len(raw) // 2])
    with open(p("truncated_header.hdf5"), "wb") as f:
        f.write(raw[:100])
    rng = np.random.default_rng(9)
    with open(p("garbage.hdf5"), "wb") as f:
        f.write(rng.integers(0, 256, size=4096, dtype=np.uint8).tobytes())
    os.makedirs(p("dir.hdf5"), exist_ok=True)

    # a plain text file (for `score --out notes.txt`)
    with open(p("notes.txt"), "w") as f:
        f.write("my notes: do not overwrite\n")

    # ---- configs -------------------------------------------------------------------------
    tiny = ("hidden_sizes: 16\nbatch_size: 16\nvae_steps: 20\nvae_hidden: 16\neval_episodes: 2\n"
            "eval_horizon: 25\nsteps: 60\neval_freq: 20\nnext_obs: stored\n")
    configs = {
        "tiny.yaml": tiny,
        "tiny8.yaml": tiny.replace("hidden_sizes: 16", "hidden_sizes: 8"),
        "unknown_key.yaml": tiny + "hiden_sizes: 32\n",
        "type_batch_size.yaml": tiny.replace("batch_size: 16", "batch_size: sixteen"),
        "type_gamma.yaml": tiny + "gamma: high\n",
        "type_weight.yaml": tiny + "weight: maybe\n",
        "type_steps_float.yaml": tiny.replace("steps: 60\n", "steps: 60.5\n"),
        "type_steps_list.yaml": tiny.replace("steps: 60\n", "steps: [60, 70]\n"),
        "type_robot_map.yaml": tiny + "robot: {name: halfcheetah}\n",
        "dup_batch_size.yaml": tiny + "batch_size: 32\n",
        "dup_steps.yaml": tiny + "steps: 90\n",
        "neg_batch_size.yaml": tiny.replace("batch_size: 16", "batch_size: -16"),
        "neg_steps.yaml": tiny.replace("steps: 60\n", "steps: -5\n"),
        "zero_eval_freq.yaml": tiny.replace("eval_freq: 20", "eval_freq: 0"),
        "range_gamma.yaml": tiny + "gamma: 1.5\n",
        "range_proportion.yaml": tiny + "proportion: 0\n",
        "range_tau.yaml": tiny + "tau: -0.1\n",
        "nan_actor_lr.yaml": tiny + "actor_lr: .nan\n",
        "inf_critic_lr.yaml": tiny + "critic_lr: .inf\n",
        "seed_neg.yaml": tiny + "seed: -1\n",
        "seed_2p64.yaml": tiny + "seed: 18446744073709551616\n",
        "steps_beyond_int64.yaml": tiny.replace("steps: 60\n", "steps: 99999999999999999999\n"),
        "steps_1e30.yaml": tiny.replace("steps: 60\n", "steps: 1e30\n"),
        "batch_overflow.yaml": tiny.replace("batch_size: 16", "batch_size: 99999999999999999999"),
        "robot_invalid.yaml": tiny + "robot: cheetah\n",
        "shift_invalid.yaml": tiny + "shift: sideways\n",
        "algo_invalid.yaml": tiny + "algo: ppo\n",
        "empty.yaml": "",
        "list.yaml": "- hidden_sizes\n- 16\n",
        "scalar.yaml": "just a string\n",
        "bad_yaml.yaml": "hidden_sizes: [16\nbatch_size: 16\n",
        "tabs.yaml": "hidden_sizes:\t16\n\tbatch_size: 16\n",
    }
    for name, text in configs.items():
        with open(os.path.join(cfg, name), "w") as f:
            f.write(text)
    with open(os.path.join(cfg, "garbage.yaml"), "wb") as f:
        f.write(np.random.default_rng(11).integers(0, 256, size=2048, dtype=np.uint8).tobytes())
    with open(os.path.join(cfg, "nul.yaml"), "wb") as f:
        f.write(b"hidden_sizes: 16\x00\x00\nbatch_size: 16\n")
    os.makedirs(os.path.join(cfg, "dir.yaml"), exist_ok=True)


# ---- derived: score files and checkpoints ------------------------------------------------
def derived(d):
    real = os.path.join(d, "real")
    sdir, cdir = os.path.join(d, "scores"), os.path.join(d, "ckpt")
    os.makedirs(sdir, exist_ok=True)
    os.makedirs(cdir, exist_ok=True)
    good = os.path.join(real, "scores.hdf5")
    s = lambda name: os.path.join(sdir, name)  # noqa: E731

    def copy_and(name, fn):
        shutil.copyfile(good, s(name))
        with h5py.File(s(name), "r+") as f:
            fn(f)

    # non-finite cost rewritten in place: the attributes (row count, hashes) still match
    def set_cost(val):
        def fn(f):
            f["cost"][BAD_ROW] = val
        return fn
    copy_and("nan_cost.hdf5", set_cost(np.nan))
    copy_and("inf_cost.hdf5", set_cost(np.inf))
    copy_and("ninf_cost.hdf5", set_cost(-np.inf))

    def drop_attr(key):
        def fn(f):
            del f.attrs[key]
        return fn
    copy_and("missing_source_hash.hdf5", drop_attr("source_hash"))
    copy_and("missing_source_rows.hdf5", drop_attr("source_rows"))

    def short_cost(keep_attr):
        def fn(f):
            c = f["cost"][()]
            del f["cost"]
            f["cost"] = c[:-1]
            if not keep_attr:
                f.attrs["source_rows"] = len(c) - 1
        return fn
    copy_and("rows_cost_vs_attr.hdf5", short_cost(True))   # cost N-1 rows, source_rows N
    copy_and("rows_fewer.hdf5", short_cost(False))          # consistent file for N-1 rows

    def rank2(f):
        c = f["cost"][()]
        del f["cost"]
        f["cost"] = np.stack([c, c], axis=1)
    copy_and("rank2_cost.hdf5", rank2)

    def hash_changed(f):
        h = f.attrs["source_hash"]
        h = h.decode() if isinstance(h, bytes) else str(h)
        f.attrs["source_hash"] = ("0" if h[0] != "0" else "1") + h[1:]
    copy_and("other_hash.hdf5", hash_changed)

    def string_cost(f):
        del f["cost"]
        f["cost"] = np.array([b"x"] * SRC_ROWS, dtype="S1")
    copy_and("string_cost.hdf5", string_cost)

    with h5py.File(s("cost_only.hdf5"), "w") as f:  # a foreign file with only a 'cost' array
        f["cost"] = np.random.default_rng(5).normal(size=SRC_ROWS)
    raw = open(good, "rb").read()
    with open(s("truncated.hdf5"), "wb") as f:
        f.write(raw[: len(raw) // 2])

    # checkpoints of the real run (newest first by name)
    ck = sorted(os.listdir(os.path.join(real, "run", "checkpoints")))
    newest = os.path.join(real, "run", "checkpoints", ck[-1])
    raw = bytearray(open(newest, "rb").read())
    header = 8 + 4 + 4 + 8 + 8 + 4
    body_bytes = struct.unpack_from("<Q", raw, 24)[0]
    assert len(raw) == header + body_bytes, (len(raw), body_bytes)
    assert zlib.crc32(bytes(raw[header:])) == struct.unpack_from("<I", raw, 32)[0], "checkpoint CRC layout changed"
    c = lambda name: os.path.join(cdir, name)  # noqa: E731
    open(c("truncated_body.ckpt"), "wb").write(raw[: header + body_bytes // 2])
    open(c("truncated_header.ckpt"), "wb").write(raw[:20])
    open(c("empty.ckpt"), "wb").close()
    bad = bytearray(raw); bad[0:8] = b"NOTACKPT"
    open(c("bad_magic.ckpt"), "wb").write(bad)
    bad = bytearray(raw); bad[32] ^= 0xFF  # a byte of the stored CRC
    open(c("flipped_crc.ckpt"), "wb").write(bad)
    bad = bytearray(raw); bad[header + body_bytes // 2] ^= 0x01  # a body byte: CRC mismatch
    open(c("flipped_body.ckpt"), "wb").write(bad)
    bad = bytearray(raw); struct.pack_into("<I", bad, 8, 99)  # unsupported version
    open(c("bad_version.ckpt"), "wb").write(bad)
    open(c("trailing.ckpt"), "wb").write(raw + b"\0\0\0\0")
    ck8 = sorted(os.listdir(os.path.join(real, "run8", "checkpoints")))
    shutil.copyfile(os.path.join(real, "run8", "checkpoints", ck8[-1]), c("wrong_shapes.ckpt"))
    # NaN in the first float32 tensor of the actor, body CRC recomputed: a valid container
    bad = bytearray(raw); pos = header; done = False
    for _ in range(struct.unpack_from("<Q", raw, 16)[0]):
        (n,) = struct.unpack_from("<I", bad, pos); name = bytes(bad[pos + 4:pos + 4 + n]).decode(); pos += 4 + n
        dtype, ndim = bad[pos], bad[pos + 1]; pos += 2 + 8 * ndim
        (nbytes,) = struct.unpack_from("<Q", bad, pos); pos += 8
        if not done and dtype == 1 and "actor" in name and nbytes >= 4:
            struct.pack_into("<f", bad, pos, float("nan")); done = True
        pos += nbytes
    assert done and pos == len(bad), "no float32 actor tensor found"
    struct.pack_into("<I", bad, 32, zlib.crc32(bytes(bad[header:])))
    open(c("nan_params.ckpt"), "wb").write(bad)
    with open(c("name.txt"), "w") as f:
        f.write(ck[-1] + "\n")
    with open(c("older.txt"), "w") as f:  # the run keeps the newest and the newest older one that loads
        f.write(ck[-2] + "\n")


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] not in ("base", "derived"):
        raise SystemExit(__doc__)
    {"base": base, "derived": derived}[sys.argv[1]](sys.argv[2])

#!/usr/bin/env bash
# `otdf collect` contract: every recipe's shapes, keys, metadata, timeouts and terminals on
# short runs (small SAC), replay of the collected data in its env at float round-off, shifted
# envs, exit codes, no partial output, and resume after kill -9 giving the same file content
# as an uninterrupted run.
set -uo pipefail
bin=${OTDF_BIN:?}/otdf
py=/usr/bin/python3
src_dir=${OTDF_SOURCE_DIR:?}
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
small=(--sac-steps 2500 --sac-hidden 32 --threads 1 --seed 3 --quiet)

# 1. every recipe on hopper (terminations) sharing one SAC run
for r in random medium medium-replay expert medium-expert; do
  expect_exit 0 "hopper $r" "$bin" collect --env hopper --recipe $r --size 1500 --out "$work/hopper-$r.hdf5" \
    --work "$work/w" "${small[@]}"
done
check "one SAC run serves all recipes" test "$(ls "$work/w" | wc -l)" = 1
check "the SAC learning curve: a labelled reference line, nothing clipped when rendered" \
  env PYTHONPATH="$(dirname "${BASH_SOURCE[0]}")" $py - "$work"/w/*/curve.svg <<'PY'
import sys, svg_png
root = svg_png.parse(sys.argv[1])
ref = [t.text for t in root.iter(svg_png.NS + "text") if t.get("class") == "reference"]
assert len(ref) == 1 and ref[0].startswith("D4RL medium level"), ref
svg_png.check_nothing_clipped(sys.argv[1])
PY
check "the run has checkpoints, a learning curve (csv + svg) and replay segments" \
  bash -c "ls '$work'/w/*/policies/*.ckpt >/dev/null && test -s '$work'/w/*/curve.csv && grep -q '<svg' '$work'/w/*/curve.svg && ls '$work'/w/*/replay/*.ckpt >/dev/null"
# halfcheetah random: 1000-step episodes end in timeouts
expect_exit 0 "halfcheetah random" "$bin" collect --env halfcheetah --recipe random --size 2500 --out "$work/hc-random.hdf5" --seed 1 --quiet
# the same collection as a NumPy archive: the extension picks the format, the arrays are the same
expect_exit 0 "halfcheetah random as .npz" "$bin" collect --env halfcheetah --recipe random --size 2500 --out "$work/hc-random.npz" --seed 1 --quiet
check "the .npz holds the HDF5 file's arrays (numpy.load)" $py - "$work/hc-random.hdf5" "$work/hc-random.npz" <<'PY'
import sys, h5py, numpy as np
h, z = h5py.File(sys.argv[1], "r"), np.load(sys.argv[2])
for k in ("observations", "actions", "next_observations", "rewards", "terminals", "timeouts"):
    assert np.array_equal(np.asarray(h[k]), z[k]), k
# every other array too, with the HDF5 file's dtype (float32 log-probs, int64 seed)
keys = []
h.visititems(lambda k, v: keys.append(k) if isinstance(v, h5py.Dataset) else None)
assert sorted(keys) == sorted(z.files), (keys, z.files)
for k in keys:
    if h[k].dtype.kind in "SO":
        assert str(z[k]) == h[k][()].decode(), k
        continue
    assert z[k].dtype == h[k].dtype, (k, z[k].dtype, h[k].dtype)
    assert np.array_equal(z[k], h[k][()]), k
PY
expect_exit 0 "collect replaces its own .npz" "$bin" collect --env halfcheetah --recipe random --size 50 --out "$work/hc-random.npz" --seed 1 --quiet
echo "not a dataset" > "$work/foreign.npz"
expect_exit 2 "collect refuses to replace a foreign .npz" "$bin" collect --env halfcheetah --recipe random --size 50 --out "$work/foreign.npz" --seed 1 --quiet
check "... which is untouched" grep -q "not a dataset" "$work/foreign.npz"
# a D4RL-style HDF5 that collect did not write (a downloaded dataset) is kept too
$py "$src_dir/tests/cli/make_toy_data.py" "$work/downloaded.hdf5" 40 1
cp "$work/downloaded.hdf5" "$work/downloaded.orig"
expect_exit 2 "collect refuses to replace a dataset it did not write" "$bin" collect --env halfcheetah --recipe random --size 50 --out "$work/downloaded.hdf5" --seed 1 --quiet
check "... naming --force" grep -q "not a dataset made by otdf collect.*--force" "$work/err.txt"
check "... and leaves it as it was" cmp -s "$work/downloaded.hdf5" "$work/downloaded.orig"
expect_exit 0 "collect writes an HDF5" "$bin" collect --env halfcheetah --recipe random --size 40 --out "$work/own.hdf5" --seed 1 --quiet
expect_exit 0 "collect replaces its own HDF5" "$bin" collect --env halfcheetah --recipe random --size 50 --out "$work/own.hdf5" --seed 1 --quiet
check "... and prints one JSON line" $py -c "import json; r = json.loads(open('$work/out.txt').read()); assert r['rows'] == 50 and r['out'].endswith('own.hdf5'), r"
# SAC progress to a log file, the run shorter than one 1000-step episode: no "nan" return
# before an episode has ended, one line at the end (not one per step after it)
expect_exit 0 "SAC shorter than an episode, progress to a log file" "$bin" collect --env halfcheetah --recipe medium \
  --size 100 --sac-steps 300 --sac-hidden 16 --threads 1 --seed 2 --out "$work/short.hdf5" --work "$work/ws"
check "SAC progress: no 'nan', at most 3 lines" bash -c \
  "! grep -qiw nan '$work/err.txt' && test \$(grep -c '^sac: ' '$work/err.txt') -le 3"
official=${OTDF_SHARED:-${OTDF_SHARED_DEFAULT:-}}/data/otdf-target/halfcheetah_gravity_0.5_medium.hdf5
if [ -f "$official" ]; then
  check "metadata/ keys and types as in the official target file" $py - "$official" "$work/hopper-medium.hdf5" <<'PY'
import sys, h5py
ref, ours = h5py.File(sys.argv[1], "r")["metadata"], h5py.File(sys.argv[2], "r")["metadata"]
for k, v in ref.items():
    assert k in ours, k
    assert ours[k].dtype.kind == v.dtype.kind or {ours[k].dtype.kind, v.dtype.kind} <= {"S", "O"}, (k, ours[k].dtype, v.dtype)
    assert ours[k].shape == v.shape, (k, ours[k].shape, v.shape)
PY
else
  echo "SKIP: official target files (../shared/data/otdf-target) not found; metadata compared with D4RL's layout only"
fi

check "layout, metadata, exact sizes, episodes, timeouts and terminals" $py - "$work" <<'PY'
import sys, h5py, numpy as np
w = sys.argv[1]
dims = {"hopper": (11, 3, 6, 6), "halfcheetah": (17, 6, 9, 9)}
def load(name):
    return h5py.File(f"{w}/{name}.hdf5", "r")
def episodes(f):
    end = f["terminals"][()] | f["timeouts"][()]
    starts = np.r_[0, np.nonzero(end)[0][:-1] + 1]
    return list(zip(starts, np.nonzero(end)[0]))
for name, env, n in [(f"hopper-{r}", "hopper", 1500) for r in
                     ["random", "medium", "medium-replay", "expert", "medium-expert"]] + [("hc-random", "halfcheetah", 2500)]:
    f = load(name); o, a, nq, nv = dims[env]; recipe = name.split("-", 1)[1]
    shapes = {"observations": (n, o), "actions": (n, a), "rewards": (n,), "next_observations": (n, o),
              "terminals": (n,), "timeouts": (n,), "infos/qpos": (n, nq), "infos/qvel": (n, nv),
              "infos/action_log_probs": (n,)}
    for k, s in shapes.items():
        assert f[k].shape == s, (name, k, f[k].shape, s)
    assert f["terminals"].dtype == bool and f["timeouts"].dtype == bool, name
    assert f["observations"].dtype == np.float32 and f["infos/qpos"].dtype == np.float64
    at = f.attrs
    assert at["env"] == env and at["shift"] == "none" and at["recipe"] == recipe, (name, dict(at))
    assert at["library_version"].startswith("otdf ") and "seed" in at
    # D4RL's metadata/ group (as the official target files have it), integers as int64
    assert f["metadata/algorithm"][()].decode() == at["algorithm"], name
    assert f["metadata/seed"].dtype == np.int64 and f["metadata/seed"].shape == (), name
    assert f["metadata/seed"][()] == at["seed"] == (1 if name == "hc-random" else 3), name
    for k in ["seed", "sac_steps", "policy_step", "episodes"]:
        assert np.asarray(at[k]).dtype == np.int64, (name, k, np.asarray(at[k]).dtype)
    for k in ["policy_return", "data_return", "medium_level"]:
        assert np.asarray(at[k]).dtype == np.float64, (name, k)
    assert all(k in at for k in ["build_isa", "build_eigen_simd", "build_arithmetic", "build_compiler", "host_cpu", "host_cpu_features"]), (name, dict(at))
    for k in ["policy_return", "policy_return_normalized", "policy_step", "data_return", "data_return_normalized"]:
        assert k in at, (name, k)
    t, to = f["terminals"][()], f["timeouts"][()]
    assert not np.any(t & to), name
    assert to[-1] or t[-1], f"{name}: the last (cut) episode must end in a timeout or terminal"
    obs, nxt = f["observations"][()], f["next_observations"][()]
    for s, e in episodes(f):
        assert e - s + 1 <= 1000, (name, s, e)
        # timeouts only at the time limit or where the row budget cut the episode
        if to[e] and e != n - 1 and recipe not in ("medium-expert", "medium-replay"):
            assert e - s + 1 == 1000, (name, s, e)
        assert np.array_equal(nxt[s:e], obs[s + 1:e + 1]), name
    # the robot's initial state (Gym reset noise around qpos0) starts every episode
    qpos = f["infos/qpos"][()]
    starts = [s for s, _ in episodes(f)]
    if env == "hopper":
        assert np.all(np.abs(qpos[starts, 1] - 1.25) <= 5e-3 + 1e-9), name
    assert np.allclose(qpos[:, 1:], obs[:, :nq - 1], atol=1e-6), name  # obs = qpos[1:], qvel
    lp = f["infos/action_log_probs"][()]
    assert np.all(np.isfinite(lp)), name
    if recipe == "random":
        assert np.allclose(lp, -a * np.log(2.0)), name
        assert np.all(np.abs(f["actions"][()]) <= 1), name
hop_t = load("hopper-random")["terminals"][()]
assert hop_t.sum() > 5, "random hopper falls"
hc = load("hc-random")
assert list(np.nonzero(hc["timeouts"][()])[0]) == [999, 1999, 2499] and not hc["terminals"][()].any()
# medium-replay: whole episodes of the SAC run's buffer up to its medium policy, drawn
# uniformly (D4RL's mix): uniform-action episodes of the first 1250 steps and policy episodes
mr = load("hopper-medium-replay")
uniform = np.isclose(mr["infos/action_log_probs"][()], -3 * np.log(2.0))
assert uniform.any() and not uniform.all(), uniform.mean()
assert mr.attrs["policy_step"] >= 1500
# statistics count complete episodes only, not the one cut at the row budget
hc = load("hc-random")
r = hc["rewards"][()]
assert hc.attrs["episodes"] == 2, hc.attrs["episodes"]
assert abs(hc.attrs["data_return"] - (r[:1000].sum() + r[1000:2000].sum()) / 2) < 1e-3, hc.attrs["data_return"]
assert abs(hc.attrs["data_return"] - hc.attrs["policy_return"]) < 1e-3  # the same episodes
# medium-expert: medium up to its last complete episode within the first half, then expert
m, me, ex = load("hopper-medium"), load("hopper-medium-expert"), load("hopper-expert")
ends = np.nonzero(m["terminals"][:750] | m["timeouts"][:750])[0]
k = ends[-1] + 1
assert np.array_equal(me["observations"][:k], m["observations"][:k])
assert np.array_equal(me["observations"][k:], ex["observations"][:1500 - k])
assert list(me.attrs["policy_step"]) == [m.attrs["policy_step"], ex.attrs["policy_step"]]
assert ex.attrs["policy_step"] >= 2500  # the final policy
PY

# 2. replay of collected data in the env it came from: float round-off
for f in hopper-medium hopper-medium-replay hc-random; do
  env=${f%%-*}; [ "$env" = hc ] && env=halfcheetah
  "$bin" replay --env $env --data "$work/$f.hdf5" --json > "$work/replay.json"
  check "replay of $f at float round-off" $py -c "
import json; r = json.load(open('$work/replay.json'))
# float32 observations: the same bounds as the official-data replay tests (max: contacts amplify)
assert r['state_err_median'] <= 2e-6 and r['state_err_p90'] <= 1e-5 and r['state_err_max'] < 1e-3, r
assert r['reward_err_median'] <= 1e-5 and r['terminal_mismatches'] == 0 and r['used'] > 0.9 * r['rows'], r"
done

# 3. shifted env: target-domain data replays in its own env, not in the source env
expect_exit 0 "halfcheetah morph random" "$bin" collect --env halfcheetah --shift morph --recipe random --size 800 --out "$work/hc-morph.hdf5" --quiet
"$bin" replay --env halfcheetah --shift morph --data "$work/hc-morph.hdf5" --json > "$work/r_own.json"
"$bin" replay --env halfcheetah --data "$work/hc-morph.hdf5" --json > "$work/r_src.json"
check "morph data: round-off in morph, not in the source env" $py -c "
import json, h5py; a = json.load(open('$work/r_own.json')); b = json.load(open('$work/r_src.json'))
assert a['state_err_median'] <= 2e-6 and a['state_err_p90'] <= 1e-5 and b['state_err_median'] >= 1e4 * a['state_err_median'], (a, b)
assert h5py.File('$work/hc-morph.hdf5').attrs['shift'] == 'morph'"

# 4. usage errors (2), runtime errors (1), never a partial output
expect_exit 2 "unknown env" "$bin" collect --env cartpole --recipe random --size 10 --out "$work/x.hdf5"
expect_exit 2 "unknown recipe" "$bin" collect --env hopper --recipe best --size 10 --out "$work/x.hdf5"
expect_exit 2 "unknown shift" "$bin" collect --env hopper --shift wind --recipe random --size 10 --out "$work/x.hdf5"
expect_exit 2 "missing --size" "$bin" collect --env hopper --recipe random --out "$work/x.hdf5"
expect_exit 2 "--size 0" "$bin" collect --env hopper --recipe random --size 0 --out "$work/x.hdf5"
expect_exit 2 "a seed the file cannot record exactly (above 2^53)" "$bin" collect --env hopper --recipe random --size 10 --out "$work/x.hdf5" --seed 9007199254740993
check_err "... naming --seed" "--seed"
expect_exit 0 "the seed 2^53" "$bin" collect --env hopper --recipe random --size 10 --out "$work/seed53.hdf5" --seed 9007199254740992 --quiet
check "... recorded exactly" $py -c "import h5py; f=h5py.File('$work/seed53.hdf5'); assert f['metadata/seed'][()] == 9007199254740992 == f.attrs['seed'], f['metadata/seed'][()]"
expect_exit 2 "--sac-steps past any recipe (INT64_MAX overflowed a reserve)" "$bin" collect --env hopper --recipe medium --size 10 --out "$work/x.hdf5" --sac-steps 9223372036854775807
check_err "... naming --sac-steps" "--sac-steps"
expect_exit 1 "missing output directory" "$bin" collect --env hopper --recipe random --size 10 --out "$work/no/x.hdf5"
expect_exit 1 "medium-replay larger than the buffer up to the medium policy" "$bin" collect --env hopper \
  --recipe medium-replay --size 100000 --out "$work/x.hdf5" --work "$work/w" "${small[@]}"
check "no partial output" bash -c "! ls '$work'/x.hdf5* 2>/dev/null"
check_err "... refused before any SAC training, naming both flags" "medium-replay --size 100000 needs at least as many SAC steps (--sac-steps 2500"

# 5. kill -9 during SAC training, resume, compare with an uninterrupted run
loud=(--env halfcheetah --recipe medium --size 1200 --sac-steps 6000 --sac-hidden 64 --threads 1 --seed 5)
resume=("${loud[@]}" --quiet)
"$bin" collect "${resume[@]}" --out "$work/full.hdf5" --work "$work/wa" > /dev/null
"$bin" collect "${resume[@]}" --out "$work/resumed.hdf5" --work "$work/wb" > /dev/null 2>&1 &
pid=$!
killed=0
for _ in $(seq 1 600); do
  if [ "$(ls "$work"/wb/*/policies 2>/dev/null | wc -l)" -ge 3 ]; then kill -9 $pid 2>/dev/null && killed=1; break; fi
  sleep 0.05
done
wait $pid 2>/dev/null
check "the run was killed mid-training (kill -9)" test $killed = 1
check "no output after the kill" test ! -e "$work/resumed.hdf5"
"$bin" collect "${loud[@]}" --out "$work/resumed.hdf5" --work "$work/wb" > /dev/null 2> "$work/resume_err.txt"
check "the second call resumed the run" grep -q "resumed" "$work/resume_err.txt"
check "resumed output == uninterrupted output" $py - "$work/full.hdf5" "$work/resumed.hdf5" <<'PY'
import sys, h5py, numpy as np
a, b = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "r")
keys = []
a.visititems(lambda k, v: keys.append(k) if isinstance(v, h5py.Dataset) else None)
assert len(keys) == 11, keys
for k in keys:
    assert np.array_equal(a[k][()], b[k][()]), k
assert dict(a.attrs).keys() == dict(b.attrs).keys()
for k in a.attrs:
    assert np.array_equal(a.attrs[k], b.attrs[k]), k
PY
check "resumed learning curve == uninterrupted one" bash -c \
  "diff <(cut -d, -f1-4 '$work'/wa/*/curve.csv) <(cut -d, -f1-4 '$work'/wb/*/curve.csv)"

exit $fail

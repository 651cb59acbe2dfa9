#!/usr/bin/env bash
# `otdf score` contract: defaults reproduce the official scoring (checked against an
# independent numpy + POT implementation), exit codes, error messages, no partial output.
set -uo pipefail
bin=${OTDF_BIN:?}/otdf
src_dir=${OTDF_SOURCE_DIR:?}
py=/usr/bin/python3
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

$py "$src_dir/tests/cli/make_toy_data.py" "$work/src.hdf5" 2300 1
$py "$src_dir/tests/cli/make_toy_data.py" "$work/tar.hdf5" 400 2

# 1. defaults == official semantics (chunks of 1000 -> 3 chunks, the last one smaller); the
# double kernel to 1e-10, the default float kernel to 1e-6
expect_exit 0 "score runs" "$bin" score --next-obs stored --source "$work/src.hdf5" --target "$work/tar.hdf5" --out "$work/scores.hdf5" --chunk 1000 --kernel-precision double
expect_exit 0 "score runs with the default float kernel" "$bin" score --next-obs stored --source "$work/src.hdf5" --target "$work/tar.hdf5" --out "$work/scores_f.hdf5" --chunk 1000 --quiet
$py "$src_dir/tests/cli/reference_scores.py" "$work/src.hdf5" "$work/tar.hdf5" 1000 "$work/ref.npy" 2> /dev/null
check "scores match the numpy+POT reference to 1e-10 relative" $py - "$work/scores.hdf5" "$work/ref.npy" <<'PY'
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r"); ref = np.load(sys.argv[2]); c = f["cost"][()]
assert c.dtype == np.float64 and c.shape == ref.shape, (c.dtype, c.shape, ref.shape)
assert np.max(np.abs(c - ref) / np.abs(ref)) < 1e-10, np.max(np.abs(c - ref) / np.abs(ref))
assert f.attrs["source_rows"] == 2300 and f.attrs["target_rows"] == 400
assert list(f["chunks/rows"][()]) == [1000, 1000, 300]
assert list(f["chunks/iterations"][()]) == [100, 100, 100]
for key in ["cost_fn", "solver", "scale", "epsilon", "max_iterations", "threshold", "tau_a", "tau_b", "chunk",
            "next_obs", "source_hash", "target_hash", "otdf_version", "build_info"]:
    assert key in f.attrs, key
assert "build_isa=" in f.attrs["build_info"] and "host_cpu=" in f.attrs["build_info"], f.attrs["build_info"]
text = lambda x: x.decode() if isinstance(x, bytes) else str(x)
assert text(f.attrs["kernel_precision"]) == "double", f.attrs["kernel_precision"]
PY
check "default float kernel: scores within 1e-6 relative of the reference, recorded as float" $py - "$work/scores_f.hdf5" "$work/ref.npy" <<'PY'
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r"); ref = np.load(sys.argv[2]); c = f["cost"][()]
text = lambda x: x.decode() if isinstance(x, bytes) else str(x)
assert text(f.attrs["kernel_precision"]) == "float", f.attrs["kernel_precision"]
d = np.max(np.abs(c - ref) / np.abs(ref))
assert 0 < d < 1e-6, d  # > 0: the float kernel really ran
PY

# 2. every solver and cost runs; exact and unbalanced produce finite scores
for solver in exact unbalanced; do
  expect_exit 0 "--solver $solver" "$bin" score --next-obs stored --source "$work/src.hdf5" --target "$work/tar.hdf5" --out "$work/s_$solver.hdf5" --solver $solver --chunk 1200 --quiet
done
for cost in sqeuclidean euclidean; do
  expect_exit 0 "--cost $cost" "$bin" score --next-obs stored --source "$work/src.hdf5" --target "$work/tar.hdf5" --out "$work/s_$cost.hdf5" --cost $cost --quiet
done
expect_exit 0 "--rule uotdf" "$bin" score --next-obs stored --source "$work/src.hdf5" --target "$work/tar.hdf5" --out "$work/s_uotdf.hdf5" --rule uotdf --quiet
check "uotdf scores average 1" $py -c "import h5py,numpy as np; c=h5py.File('$work/s_uotdf.hdf5')['cost'][()]; assert abs(c.mean()-1)<1e-9 and np.all(np.isfinite(c))"
check "uotdf taus from the KL weights at epsilon 0.01" $py -c "import h5py; a=h5py.File('$work/s_uotdf.hdf5').attrs; assert abs(a['tau_a']-0.05/0.06)<1e-15 and abs(a['tau_b']-0.5/0.51)<1e-15, dict(a)"
# another epsilon keeps UOTDF's KL weights: the taus follow it (they stayed at epsilon 0.01's)
expect_exit 0 "--rule uotdf --epsilon 0.05" "$bin" score --next-obs stored --source "$work/src.hdf5" --target "$work/tar.hdf5" --out "$work/s_uotdf_eps.hdf5" --rule uotdf --epsilon 0.05 --quiet
check "... taus lambda / (lambda + 0.05)" $py -c "import h5py; a=h5py.File('$work/s_uotdf_eps.hdf5').attrs; assert abs(a['tau_a']-0.5)<1e-15 and abs(a['tau_b']-0.5/0.55)<1e-15, dict(a)"
check "... the epsilon attribute reads back as the value given (not 6 fixed decimals)" $py -c "import h5py; a=h5py.File('$work/s_uotdf_eps.hdf5').attrs; e=a['epsilon']; e=e.decode() if isinstance(e, bytes) else e; assert e == '0.05', e"
expect_exit 0 "... unless both taus are given" "$bin" score --next-obs stored --source "$work/src.hdf5" --target "$work/tar.hdf5" --out "$work/s_uotdf_tau.hdf5" --rule uotdf --epsilon 0.05 --tau-a 0.9 --tau-b 0.95 --quiet
check "... which stay" $py -c "import h5py; a=h5py.File('$work/s_uotdf_tau.hdf5').attrs; assert a['tau_a']==0.9 and a['tau_b']==0.95, dict(a)"
expect_exit 2 "--rule uotdf with a relative epsilon and no taus is refused" "$bin" score --next-obs stored --source "$work/src.hdf5" --target "$work/tar.hdf5" --out "$work/s_uotdf_rel.hdf5" --rule uotdf --epsilon 0.05 --relative-epsilon --quiet
check_err "... saying why" "only through an absolute epsilon"
check "... writing nothing" test ! -e "$work/s_uotdf_rel.hdf5"
# The readings that take s' = observations[i+1] need rows in episode order: the toy data (random
# transitions) rewritten as episodes, the source's ended by time limit at rows 499, 999, 1499.
cp "$work/src.hdf5" "$work/src_to.hdf5"; $py "$src_dir/tests/cli/tiny_runs.py" episodes "$work/src_to.hdf5" 499 999 1499
cp "$work/tar.hdf5" "$work/tar_ep.hdf5"; $py "$src_dir/tests/cli/tiny_runs.py" episodes "$work/tar_ep.hdf5"
expect_exit 0 "--next-obs shifted drops the last row" "$bin" score --source "$work/src_to.hdf5" --target "$work/tar_ep.hdf5" --out "$work/s_shift.hdf5" --next-obs shifted --quiet
check "shifted has N-1 rows" $py -c "import h5py; assert h5py.File('$work/s_shift.hdf5')['cost'].shape == (2299,)"
for reading in official qlearning shifted; do
  expect_exit 1 "--next-obs $reading on rows that are not episodes is refused" "$bin" score --source "$work/src.hdf5" --target "$work/tar_ep.hdf5" --out "$work/refused.hdf5" --next-obs $reading --quiet
  check_err "... naming the file, the rows and the way out" "'$work/src.hdf5': next_observations\[i\] is not observations\[i+1\] in [0-9]* of 2299 rows inside episodes (first at row 0).*use next_obs: stored (otdf score --next-obs stored)"
  check "... writing nothing" test ! -e "$work/refused.hdf5"
done
# --next-obs official: the official code's loaders, the source through d4rl.qlearning_dataset
# (time-limit rows and the last row dropped, s' = observations[i+1], even with
# next_observations in the file), the target as utils.call_tar_dataset (s' = observations[i+1],
# last row dropped). The same scores as those files converted by numpy and scored as stored.
$py - "$work/src_to.hdf5" "$work/tar_ep.hdf5" "$work/src_q.hdf5" "$work/tar_s.hdf5" <<'PY'
import sys, h5py, numpy as np
src_to, tar, src_q, tar_s = sys.argv[1:]
def write(path, obs, act, rew, term, nxt):
    with h5py.File(path, "w") as g:
        g["observations"], g["actions"], g["rewards"], g["terminals"], g["next_observations"] = obs, act, rew, term, nxt
with h5py.File(src_to) as f:
    o, a, r, d, t = (f[k][()] for k in ("observations", "actions", "rewards", "terminals", "timeouts"))
    keep = [i for i in range(len(o) - 1) if not t[i]]  # d4rl.qlearning_dataset
    write(src_q, o[keep], a[keep], r[keep], d[keep], o[[i + 1 for i in keep]])
with h5py.File(tar) as f:
    o, a, r, d = (f[k][()] for k in ("observations", "actions", "rewards", "terminals"))
    write(tar_s, o[:-1], a[:-1], r[:-1], d[:-1], o[1:])  # utils.call_tar_dataset
PY
expect_exit 0 "--next-obs official" "$bin" score --source "$work/src_to.hdf5" --target "$work/tar_ep.hdf5" --out "$work/s_official.hdf5" --next-obs official --kernel-precision double --quiet
expect_exit 0 "... the default" "$bin" score --source "$work/src_to.hdf5" --target "$work/tar_ep.hdf5" --out "$work/s_default.hdf5" --kernel-precision double --quiet
expect_exit 1 "the default with a target out of episode order is refused" "$bin" score --source "$work/src_to.hdf5" --target "$work/tar.hdf5" --out "$work/refused.hdf5" --quiet
check_err "... naming the target" "'$work/tar.hdf5': next_observations\[i\] is not observations\[i+1\] in [0-9]* of 399 rows"
check "... writing nothing" test ! -e "$work/refused.hdf5"
check "... gives the same file but for its write time" $py -c "
import h5py, numpy as np
a, b = h5py.File('$work/s_official.hdf5'), h5py.File('$work/s_default.hdf5')
assert np.array_equal(a['cost'][()], b['cost'][()]) and a.attrs['next_obs'] == b.attrs['next_obs']"
expect_exit 0 "... against the files converted by numpy" "$bin" score --next-obs stored --source "$work/src_q.hdf5" --target "$work/tar_s.hdf5" --out "$work/s_numpy.hdf5" --kernel-precision double --quiet
check "... the same rows and scores, recorded as official" $py -c "
import h5py, numpy as np
a, b = h5py.File('$work/s_official.hdf5'), h5py.File('$work/s_numpy.hdf5')
assert a['cost'].shape == (2296,) and a.attrs['target_rows'] == 399, (a['cost'].shape, a.attrs['target_rows'])
assert np.array_equal(a['cost'][()], b['cost'][()])
n = a.attrs['next_obs']; assert (n.decode() if isinstance(n, bytes) else n) == 'official', n"
expect_exit 2 "an unknown --next-obs is refused" "$bin" score --source "$work/src.hdf5" --target "$work/tar.hdf5" --out "$work/x.hdf5" --next-obs future --quiet

# 2b. --scale median: stored chunk costs, epsilon and scores against numpy's median (a smaller
# source, two chunks: the POT reference is the slow part)
$py "$src_dir/tests/cli/make_toy_data.py" "$work/src600.hdf5" 600 4
expect_exit 0 "--scale median" "$bin" score --next-obs stored --source "$work/src600.hdf5" --target "$work/tar.hdf5" --out "$work/s_median.hdf5" --scale median --chunk 300 --kernel-precision double --quiet
$py "$src_dir/tests/cli/reference_scores.py" "$work/src600.hdf5" "$work/tar.hdf5" 300 "$work/ref_median.npy" median 2> /dev/null
check "--scale median: epsilons and scores match numpy's median scaling" $py - "$work/s_median.hdf5" "$work/ref_median.npy" "$work/ref_median.eps.npy" <<'PY'
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r"); ref = np.load(sys.argv[2]); eps = np.load(sys.argv[3])
assert f.attrs["scale"] == "median", f.attrs["scale"]
e = f["chunks/epsilon"][()]
assert e.shape == eps.shape and np.max(np.abs(e - eps) / eps) < 1e-12, (e, eps)
c = f["cost"][()]
assert np.max(np.abs(c - ref) / np.abs(ref)) < 1e-10, np.max(np.abs(c - ref) / np.abs(ref))
PY

# 3. usage errors exit 2, runtime errors exit 1, nothing written
expect_exit 2 "unknown flag" "$bin" score --next-obs stored --source "$work/src.hdf5" --target "$work/tar.hdf5" --out "$work/bad.hdf5" --bogus
expect_exit 2 "bad --cost value" "$bin" score --next-obs stored --source "$work/src.hdf5" --target "$work/tar.hdf5" --out "$work/bad.hdf5" --cost manhattan
expect_exit 2 "missing --out" "$bin" score --next-obs stored --source "$work/src.hdf5" --target "$work/tar.hdf5"
expect_exit 2 "negative epsilon" "$bin" score --next-obs stored --source "$work/src.hdf5" --target "$work/tar.hdf5" --out "$work/bad.hdf5" --epsilon -1
expect_exit 2 "tau below 1 with the balanced solver" "$bin" score --next-obs stored --source "$work/src.hdf5" --target "$work/tar.hdf5" --out "$work/bad.hdf5" --tau-a 0.5
expect_exit 2 "bad --scale" "$bin" score --next-obs stored --source "$work/src.hdf5" --target "$work/tar.hdf5" --out "$work/bad.hdf5" --scale huge
$py "$src_dir/tests/cli/make_toy_data.py" "$work/nan.hdf5" 50 3 nan
expect_exit 1 "NaN in the source" "$bin" score --next-obs stored --source "$work/nan.hdf5" --target "$work/tar.hdf5" --out "$work/bad.hdf5"
check "NaN error names key and row" grep -q "'observations'.*row 3" "$work/err.txt"
$py "$src_dir/tests/cli/make_toy_data.py" "$work/nokey.hdf5" 50 3 nokey
expect_exit 1 "missing key" "$bin" score --next-obs stored --source "$work/nokey.hdf5" --target "$work/tar.hdf5" --out "$work/bad.hdf5"
check "missing key named" grep -q "missing dataset 'actions'" "$work/err.txt"
$py "$src_dir/tests/cli/make_toy_data.py" "$work/dims.hdf5" 50 3 dims
expect_exit 1 "dims mismatch" "$bin" score --next-obs stored --source "$work/dims.hdf5" --target "$work/tar.hdf5" --out "$work/bad.hdf5"
check_err "... naming both files and their dims" "source '.*dims.hdf5' has (obs 4, act 2) dims but target '.*tar.hdf5' has (obs 3, act 2)"
check "no partial output file" test ! -e "$work/bad.hdf5"
check "no temp files left" bash -c "! ls '$work' | grep -q tmp"
expect_exit 0 "otdf --help" "$bin" --help
expect_exit 0 "otdf score --help" "$bin" score --help
check "help documents every flag" bash -c "for f in --source --target --out --cost --solver --scale --epsilon --relative-epsilon --max-iterations --threshold --tau-a --tau-b --chunk --threads --next-obs --rule; do grep -q -- \"\$f\" '$work/out.txt' || exit 1; done"
exit $fail

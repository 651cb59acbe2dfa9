#!/usr/bin/env bash
# Interop with NumPy, PyTorch and the official OTDF artefacts (issue 14 parts 2 and 3):
# .npz datasets and .npz/.npy score files in and out (cross-checked with numpy), foreign score
# files (official make_otdf_cost.py layout, .npy) refused without --accept-foreign-scores and
# accepted with it, an official config/otdf/*.yaml driving a run, `otdf export` loaded into the
# official PyTorch classes (actions equal to otdf's to float32 round-off), and --json of score,
# train, eval, plot and export parsed as one JSON document each.
set -uo pipefail
bin=${OTDF_BIN:?}/otdf
src_dir=${OTDF_SOURCE_DIR:?}
py=/usr/bin/python3
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
skip_without_command train
shared=${OTDF_SHARED:-${OTDF_SHARED_DEFAULT:-}}
official=$shared/reference/official-otdf
tiny="$src_dir/tests/cli/tiny_runs.py"
$py "$tiny" dataset "$work/src.hdf5" halfcheetah 400 1
$py "$tiny" dataset "$work/tar.hdf5" halfcheetah 200 2
$py "$tiny" dataset "$work/other.hdf5" halfcheetah 400 3
$py "$tiny" config "$work/tiny.yaml"
$py - "$work" <<'PY'
import sys, h5py, numpy as np
w = sys.argv[1]
for name in ["src", "tar"]:
    with h5py.File(f"{w}/{name}.hdf5") as f:
        np.savez(f"{w}/{name}.npz", **{k: f[k][:] for k in f})
PY
json_ok() { $py -c 'import json, sys; json.load(open(sys.argv[1]))' "$1"; }

# 1. .npz datasets in, .npz / .npy scores out: the same scores as from HDF5
score=("$bin" score --max-iterations 20 --chunk 200 --threads 1 --quiet --next-obs stored)  # random rows, not episodes
expect_exit 0 "score HDF5 -> HDF5" "${score[@]}" --source "$work/src.hdf5" --target "$work/tar.hdf5" --out "$work/s.hdf5"
expect_exit 0 "score .npz datasets -> .npz, --json" "${score[@]}" --source "$work/src.npz" --target "$work/tar.npz" --out "$work/s.npz" --json
cp "$work/out.txt" "$work/score.json"
check "score --json: stdout is one JSON document, stderr has the progress line" json_ok "$work/score.json"
check "score: the 'wrote' line stays on stderr" grep -q "wrote 400 scores" "$work/err.txt"
expect_exit 0 "score -> .npy" "${score[@]}" --source "$work/src.hdf5" --target "$work/tar.hdf5" --out "$work/s.npy"
check "score -> .npy says the file lacks the provenance" grep -q -- "--accept-foreign-scores" "$work/err.txt"
check "numpy: .npz / .npy scores equal the HDF5 ones bit for bit; JSON and provenance agree" $py - "$work" <<'PY'
import sys, json, h5py, numpy as np
w = sys.argv[1]
with h5py.File(f"{w}/s.hdf5") as f:
    ref, src_hash = f["cost"][:], f.attrs["source_hash"]
z = np.load(f"{w}/s.npz")
assert np.array_equal(z["cost"], ref) and z["cost"].dtype == np.float64
assert str(z["source_hash"]) == (src_hash.decode() if isinstance(src_hash, bytes) else src_hash)
assert int(z["source_rows"]) == 400 and int(z["target_rows"]) == 200
assert np.array_equal(np.load(f"{w}/s.npy"), ref)
j = json.load(open(f"{w}/score.json"))
assert j["rows"] == 400 and j["format"] == "npz" and len(j["chunks"]) == 2, j
assert abs(j["score_mean"] - ref.mean()) < 1e-12 and j["settings"]["cost_fn"] == "cosine"
# an official make_otdf_cost.py file: one gzip'ed float64 'cost', nothing else
with h5py.File(f"{w}/official_cost.hdf5", "w") as f:
    f.create_dataset("cost", data=np.array(ref.tolist()), compression="gzip")
with h5py.File(f"{w}/official_short.hdf5", "w") as f:
    f.create_dataset("cost", data=ref[:-1], compression="gzip")
np.save(f"{w}/nan.npy", np.where(np.arange(400) == 7, np.nan, ref))
PY

# 2. foreign score files: refused without the flag, accepted with a warning with it
run=("$bin" train --env halfcheetah --shift kinematic --config "$work/tiny.yaml" --steps 20 --threads 1 --quiet)
train=("${run[@]}" --source "$work/src.hdf5" --target "$work/tar.hdf5")
for f in official_cost.hdf5 s.npy; do
  expect_exit 1 "train --scores $f without the flag is refused" "${train[@]}" --scores "$work/$f" --out "$work/r_$f"
  check "... naming --accept-foreign-scores" grep -q "pass --accept-foreign-scores to use it anyway" "$work/err.txt"
  check "... and leaving no run directory" test ! -e "$work/r_$f"
done
expect_exit 0 "train --scores (official layout) --accept-foreign-scores" "${train[@]}" --scores "$work/official_cost.hdf5" \
  --accept-foreign-scores --out "$work/foreign"
check "... warns that only the row count was checked" grep -q "only its row count (400) could be checked" "$work/err.txt"
expect_exit 0 "train --scores .npy --accept-foreign-scores" "${train[@]}" --scores "$work/s.npy" --accept-foreign-scores --out "$work/npy_run"
check "official-layout and .npy scores train identically (same values)" cmp -s \
  "$work/foreign/checkpoints/step-000000000020.ckpt" "$work/npy_run/checkpoints/step-000000000020.ckpt"
expect_exit 1 "a foreign file with another row count is refused even with the flag" "${train[@]}" \
  --scores "$work/official_short.hdf5" --accept-foreign-scores --out "$work/short"
check "... naming both counts" grep -q "has 399 scores but the source dataset has 400 transitions" "$work/err.txt"
expect_exit 1 "a foreign file with a NaN is refused" "${train[@]}" --scores "$work/nan.npy" --accept-foreign-scores --out "$work/nan"
check "... naming the row" grep -q "'cost' row 7 is NaN" "$work/err.txt"
# UOTDF's own solver writes raw plan marginals (about 1/n each); its training divides them by
# their mean, and so does otdf for a foreign file under --algo uotdf (before: no row passed the
# threshold 1 and nothing said so)
$py -c "import numpy as np; r=np.random.default_rng(3).uniform(0.2, 1.8, 400); np.save('$work/raw_marginals.npy', r / r.sum())"
$py -c "import numpy as np; r=np.load('$work/raw_marginals.npy'); np.save('$work/mean_one.npy', r / r.mean())"
expect_exit 0 "uotdf: raw UOTDF marginals (foreign) train" "${train[@]}" --algo uotdf --scores "$work/raw_marginals.npy" \
  --accept-foreign-scores --out "$work/uotdf_raw"
check "... divided by their mean, saying so" grep -q "divided by its mean 0.0025" "$work/err.txt"
check "... so source rows pass the threshold" $py -c "import csv; r=list(csv.DictReader(open('$work/uotdf_raw/progress.csv'))); assert all(float(x['source_kept']) > 0 for x in r[1:]), r"
expect_exit 0 "uotdf: the same scores already normalized" "${train[@]}" --algo uotdf --scores "$work/mean_one.npy" \
  --accept-foreign-scores --out "$work/uotdf_one"
check "... train identically (the division by the mean is idempotent up to rounding)" $py -c "
import csv
a = list(csv.DictReader(open('$work/uotdf_raw/progress.csv'))); b = list(csv.DictReader(open('$work/uotdf_one/progress.csv')))
assert [x['source_kept'] for x in a] == [x['source_kept'] for x in b], (a, b)"
expect_exit 0 "train --scores .npz (with provenance) needs no flag; --json" "${train[@]}" --scores "$work/s.npz" --out "$work/npz_run" --json
cp "$work/out.txt" "$work/train.json"
check "train --json: one JSON document equal to summary.json" $py - "$work/train.json" "$work/npz_run/summary.json" <<'PY'
import json, sys
j, s = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
assert j.pop("already_finished") is False
assert j == s, (j, s)
assert s["finished"] and s["steps"] == 20
PY
expect_exit 1 "an .npz score file of other source data is refused" "${run[@]}" --source "$work/other.hdf5" --target "$work/tar.hdf5" \
  --scores "$work/s.npz" --out "$work/other_run"
check "... by its content hash" grep -q "was computed for other source data (content hash" "$work/err.txt"
expect_exit 0 "train from .npz datasets (the .npz scores match their content hash)" "${run[@]}" --source "$work/src.npz" \
  --target "$work/tar.npz" --scores "$work/s.npz" --out "$work/npz_data"
check "... identical to the same run from HDF5" cmp -s "$work/npz_data/checkpoints/step-000000000020.ckpt" \
  "$work/npz_run/checkpoints/step-000000000020.ckpt"

# 3. --json of eval and plot
expect_exit 0 "eval --json" "$bin" eval --run "$work/npz_run" --episodes 1 --threads 1 --json
check "eval --json parses, with the target score" $py -c 'import json,sys; j=json.load(open(sys.argv[1])); assert "target_score" in j and j["step"] == 20' "$work/out.txt"
expect_exit 0 "plot --json" "$bin" plot "$work/npz_run" "$work/foreign" --out "$work/p.svg" --json
check "plot --json parses: one curve per configuration with its final values" $py - "$work/out.txt" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
assert j["column"] == "target_score" and j["curves"], j
for c in j["curves"]:
    assert c["x"][-1] == 20 and len(c["x"]) == len(c["y"]) and c["runs"][0]["final_step"] == 20
PY

# 4. export: the official PyTorch classes load it and act like otdf's actor
for fmt in npz hdf5; do
  expect_exit 0 "export --format $fmt --json" "$bin" export "$work/npz_run" --format $fmt --json
  check "export --json parses ($fmt)" json_ok "$work/out.txt"
done
check "export has the official key names and shapes" $py - "$work/npz_run/export.npz" <<'PY'
import sys, numpy as np
z = np.load(sys.argv[1])
want = {"policy/network.network.0.weight": (16, 17), "policy/network.network.4.weight": (12, 16),
        "q_funcs/network1.network.0.weight": (16, 23), "q_funcs/network2.network.4.bias": (1,),
        "target_q_funcs/network1.network.2.weight": (16, 16), "v_func/network.network.4.weight": (1, 16),
        "vae_policy/encoder_shared.0.weight": (16, 23), "vae_policy/mean.weight": (12, 16),
        "vae_policy/log_std.bias": (12,), "vae_policy/decoder.4.weight": (6, 16)}
for k, s in want.items():
    assert z[k].shape == s and z[k].dtype == np.float32, (k, z[k].shape)
PY
expect_exit 2 "export --out with the other format's extension is refused" "$bin" export "$work/npz_run" --format hdf5 --out "$work/x.npz"
# A run with normalize_states: the normalization is folded into the first layers, so the
# official classes (raw states in) still compute otdf's actions and values.
printf 'normalize_states: true\n' | cat "$work/tiny.yaml" - > "$work/tiny_norm.yaml"
cp "$work/tar.hdf5" "$work/tar_norm.hdf5"  # its own copy, changed below
expect_exit 0 "train with normalize_states" "$bin" train --env halfcheetah --shift kinematic --config "$work/tiny_norm.yaml" \
  --steps 20 --threads 1 --quiet --source "$work/src.hdf5" --target "$work/tar_norm.hdf5" --scores "$work/s.npz" --out "$work/norm_run"
expect_exit 0 "export it (npz and hdf5)" bash -c "'$bin' export '$work/norm_run' --quiet && '$bin' export '$work/norm_run' --format hdf5 --quiet"
check "... says the normalization is folded in" $py -c "import numpy as np, sys; assert float(np.load(sys.argv[1])['meta/normalize_states_folded']) == 1" "$work/norm_run/export.npz"
# export never overwrites the run's inputs, not even with --force
cp "$work/tar.hdf5" "$work/tar.before"
expect_exit 2 "export --out the run's own target data --force is refused" "$bin" export "$work/npz_run" --format hdf5 \
  --out "$work/tar.hdf5" --force
check_err "... naming it" "same file as the run's target"
check "... which is unchanged" cmp -s "$work/tar.before" "$work/tar.hdf5"
if [ -f "$official/algo/OTDF.py" ] && $py -c 'import torch' 2> /dev/null; then
  for r in npz_run norm_run; do
  check "official Policy/DoubleQFunc/ValueFunc/VAE_Policy load the export ($r); actions, Q and V match otdf's" $py - "$official" "$work/$r" <<'PY'
import sys, h5py, numpy as np, torch
sys.path.insert(0, sys.argv[1])
from algo.OTDF import Policy, DoubleQFunc, ValueFunc, VAE_Policy
def sd(arrays, module):
    return {k[len(module) + 1:]: torch.from_numpy(np.asarray(v)) for k, v in arrays.items() if k.startswith(module + "/")}
z = dict(np.load(sys.argv[2] + "/export.npz"))
with h5py.File(sys.argv[2] + "/export.hdf5") as f:
    h = {}
    f.visititems(lambda k, v: h.__setitem__(k, v[:]) if isinstance(v, h5py.Dataset) else None)
    meta = dict(f.attrs)
for k, v in h.items():
    assert np.array_equal(v, z[k]), k
sdim, adim, hid = int(z["meta/state_dim"]), int(z["meta/action_dim"]), int(z["meta/hidden_sizes"])
maxa = float(z["meta/max_action"])
assert int(meta["state_dim"]) == sdim and str(z["meta/format"]) == "otdf-export-1"
policy = Policy(sdim, adim, maxa, hidden_size=hid)
policy.load_state_dict(sd(z, "policy"))  # strict: every key and shape must match
DoubleQFunc(sdim, adim, hidden_size=hid).load_state_dict(sd(z, "q_funcs"))
DoubleQFunc(sdim, adim, hidden_size=hid).load_state_dict(sd(z, "target_q_funcs"))
ValueFunc(sdim, adim, hidden_size=hid).load_state_dict(sd(z, "v_func"))
VAE_Policy(sdim, adim, 2 * adim, maxa, 16, "cpu").load_state_dict(sd(z, "vae_policy"))
qf, vf = DoubleQFunc(sdim, adim, hidden_size=hid), ValueFunc(sdim, adim, hidden_size=hid)
qf.load_state_dict(sd(z, "q_funcs"))
vf.load_state_dict(sd(z, "v_func"))
s, a = torch.from_numpy(z["check/states"]), torch.from_numpy(z["check/data_actions"])
with torch.no_grad():
    _, _, mean = policy(s)
    q1, q2 = qf(s, a)
    v = vf(s)
err = np.abs(mean.numpy() - z["check/actions"]).max()
assert z["check/states"].shape == (64, 17) and err < 1e-5, err
for name, x in [("q1", q1), ("q2", q2), ("v", v)]:
    ref = z["check/" + name]
    e = np.abs(x.numpy() - ref).max() / max(1.0, np.abs(ref).max())
    assert ref.shape == (64, 1) and e < 1e-5, (name, e)
print("max |torch - otdf| action difference:", err)
PY
  done
else
  echo "SKIP: official OTDF code ($official) or torch absent: export not loaded into PyTorch"
fi

# eval of a normalize_states run whose data changed since: refused (the normalization is
# computed from them), not a silently different score
$py -c "
import h5py, sys
with h5py.File(sys.argv[1], 'r+') as f: f['observations'][:, 0] += 0.5" "$work/tar_norm.hdf5"
expect_exit 1 "eval of a normalize_states run whose target data changed is refused" "$bin" eval --run "$work/norm_run" --episodes 1 --threads 1
check_err "... naming the file" "otdf eval: the target data '$work/tar_norm.hdf5' is not what the run in"
expect_exit 1 "... and so is its export" "$bin" export "$work/norm_run" --force
# eval and export fall back to the older checkpoint when the newest is damaged (as --resume does)
cp -r "$work/npz_run" "$work/ck_run"
newest=$(ls "$work/ck_run/checkpoints/" | sort | tail -1)
older=$(ls "$work/ck_run/checkpoints/" | sort | tail -2 | head -1)
check "the run keeps two checkpoints" test "$newest" != "$older"
truncate -s 100 "$work/ck_run/checkpoints/$newest"
expect_exit 0 "eval with a truncated newest checkpoint" "$bin" eval --run "$work/ck_run" --episodes 1 --threads 1 --json
check_err "... warns that it skips it" "otdf eval: warning: skipping checkpoint .*$newest"
check "... and evaluates the older one" $py -c "import json, sys; j = json.load(open(sys.argv[1])); assert j['step'] == int(sys.argv[2][5:17]), j" \
  "$work/out.txt" "$older"

# 5. an official config/otdf/*.yaml drives a run: robot and shift from env:, proportion as it runs
if [ -f "$official/config/otdf/halfcheetah.yaml" ]; then
  # (its next_obs is the default, official: the tiny data rewritten as episodes)
  cp "$work/src.hdf5" "$work/src_ep.hdf5"; $py "$tiny" episodes "$work/src_ep.hdf5"
  cp "$work/tar.hdf5" "$work/tar_ep.hdf5"; $py "$tiny" episodes "$work/tar_ep.hdf5"
  expect_exit 0 "train --config official halfcheetah.yaml (no --env/--shift)" "$bin" train --source "$work/src_ep.hdf5" \
    --target "$work/tar_ep.hdf5" --config "$official/config/otdf/halfcheetah.yaml" --steps 2 --vae-steps 2 \
    --eval-episodes 1 --threads 1 --quiet --out "$work/official_run"
  check "... warns that proportion 0.25 is not what runs" grep -q "'proportion: 0.25' is not what the official code runs" "$work/err.txt"
  check "... and runs halfcheetah kinematic with proportion 0.8" $py - "$work/official_run/config.yaml" <<'PY'
import sys, yaml
c = yaml.safe_load(open(sys.argv[1]))
assert (c["robot"], c["shift"], c["proportion"], c["hidden_sizes"], c["batch_size"]) == ("halfcheetah", "kinematic", 0.8, 256, 128), c
PY
  cp "$official/config/otdf/hopper_morph.yaml" "$work/halfcheetah_gravity.yaml"
  expect_exit 2 "an official file whose name contradicts env: is refused" "$bin" train --source "$work/src.hdf5" \
    --target "$work/tar.hdf5" --config "$work/halfcheetah_gravity.yaml" --out "$work/bad_name"
  check "... naming both" grep -q "means hopper morph but the file name says halfcheetah gravity" "$work/err.txt"
else
  echo "SKIP: official config files absent under '$official'"
fi
exit $fail

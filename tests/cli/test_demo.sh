#!/usr/bin/env bash
# `otdf demo` end to end on tiny settings, on the path without shared data (it collects its
# own target, matching and other-dynamics data): writes only under --work; the mixed source
# carries its labels (infos/domain); the printed ROC AUC equals one recomputed here from the
# score file; the kept fractions, the histogram SVG, report.json and the training table agree
# with the runs' summary.json; a re-run reuses everything and prints the same report.
set -uo pipefail
bin=$(realpath "${OTDF_BIN:?}")/otdf
src_dir=${OTDF_SOURCE_DIR:?}
py=/usr/bin/python3
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
skip_without_command demo
$py "$src_dir/tests/cli/tiny_runs.py" config "$work/tiny_runs.yaml"
# without tiny_runs' next_obs: the demo itself reads its shuffled mixed source with stored
grep -v '^next_obs:' "$work/tiny_runs.yaml" > "$work/tiny.yaml"
mkdir "$work/cwd"
tiny=(--shared "$work/no-shared" --sac-steps 300 --source-size 600 --target-size 300 --matching-size 300 --steps 40
      --eval-every 20 --eval-episodes 1 --vae-steps 20 --vae-hidden 16 --filter-batches 300 --threads 1
      --config "$work/tiny.yaml")
(cd "$work/cwd" && OTDF_SHARED= "$bin" demo "${tiny[@]}" > "$work/out1.txt" 2> "$work/err1.txt")
rc=$?
check "demo runs (exit $rc)" test $rc -eq 0
[ $rc -eq 0 ] || tail -30 "$work/err1.txt"
demo=$work/cwd/otdf-demo
check "it wrote only under ./otdf-demo" test "$(ls -A "$work/cwd")" = "otdf-demo"
check "it made its own target and matching data" test -f "$demo/data/halfcheetah_kinematic_medium_target.hdf5" -a \
  -f "$demo/data/halfcheetah_kinematic_expert_matching.hdf5"
check "the mixed source holds 300 target-dynamics and 600 other rows, labelled in infos/domain" $py - "$demo" <<'PY'
import h5py, numpy as np, sys
with h5py.File(sys.argv[1] + "/data/mixed_source.hdf5") as f:
    d = f["infos/domain"][()]; o = f["infos/origin"][()]
    assert f["observations"].shape == (900, 17) and d.shape == (900,), f["observations"].shape
    assert (d == 1).sum() == 300 and (d == 0).sum() == 600, np.bincount(d)
    assert ((o == 0) == (d == 1)).all()  # part 0 = the matching rows
    assert not (d[:300] == 1).all()       # shuffled
PY
check "AUC, kept fractions, report.json and the table agree with the data and the runs" $py - "$demo" "$work/out1.txt" <<'PY'
import h5py, json, os, re, sys
import numpy as np
demo, out = sys.argv[1], open(sys.argv[2]).read()
r = json.load(open(os.path.join(demo, "report.json")))
for k in ["auc", "filter", "mixed_source", "training", "svg", "seconds", "target", "scores"]:
    assert k in r, k
with h5py.File(os.path.join(demo, "data", "mixed_scores.hdf5")) as f:
    s = f["cost"][()]
with h5py.File(os.path.join(demo, "data", "mixed_source.hdf5")) as f:
    d = f["infos/domain"][()]
pos, neg = s[d == 1], s[d == 0]
auc = ((pos[:, None] > neg[None, :]).sum() + 0.5 * (pos[:, None] == neg[None, :]).sum()) / (len(pos) * len(neg))
assert abs(r["auc"] - auc) < 1e-12, (r["auc"], auc)
m = re.search(r"ROC AUC, target-dynamics rows vs other rows: ([0-9.]+)", out)
assert m and abs(float(m.group(1)) - auc) < 6e-4, out
flt = r["filter"]
assert flt["batch"] == 128 and flt["proportion"] == 0.8 and flt["batches"] == 300
assert flt["sampled"]["target_dynamics"] + flt["sampled"]["other_dynamics"] == 128 * 300
assert flt["kept"]["target_dynamics"] + flt["kept"]["other_dynamics"] == 102 * 300
for g in ["target_dynamics", "other_dynamics"]:
    assert abs(flt["kept_fraction_" + g] - flt["kept"][g] / flt["sampled"][g]) < 1e-12
assert f"target-dynamics rows {flt['kept_fraction_target_dynamics']:.3f}" in out, out
runs = r["training"]["runs"]
assert [x["algo"] for x in runs] == ["iql-star", "otdf"], runs
for x in runs:
    sm = json.load(open(os.path.join(x["run_dir"], "summary.json")))
    assert x["steps"] == 40 and sm["steps"] == 40
    assert x["final_target_score"] == sm["final_target_score"] and x["best_target_score"] == sm["best_target_score"]
    line = [l for l in out.splitlines() if l.split()[:2] == [x["algo"], "0"]]
    assert line, out
    cells = line[0].split()
    assert cells[1] == "0" and cells[2] == "40" and abs(float(cells[3]) - sm["final_target_score"]) < 0.006, cells
    assert abs(float(cells[4]) - sm["best_target_score"]) < 0.006, cells
assert "a full run uses the official 750-wide CVAE" in out
for k in ["histogram", "curves"]:
    assert os.path.isfile(r["svg"][k]), r["svg"][k]
PY
check "histogram and curves are valid SVG (two groups in the legend)" $py - "$demo" <<'PY'
import sys, xml.etree.ElementTree as E
t = E.parse(sys.argv[1] + "/score_histogram.svg").getroot()
texts = [e.text or "" for e in t.iter("{http://www.w3.org/2000/svg}text")]
assert any(x.startswith("target dynamics (300 rows)") for x in texts), texts
assert any(x.startswith("other dynamics (600 rows)") for x in texts), texts
E.parse(sys.argv[1] + "/curves.svg")
PY
check "histogram and curves rendered to PNG: nothing clipped at the canvas edge" \
  env PYTHONPATH="$(dirname "${BASH_SOURCE[0]}")" $py -c \
  "import sys, svg_png; [svg_png.check_nothing_clipped(sys.argv[1] + f) for f in ('/score_histogram.svg', '/curves.svg')]" "$demo"
(cd "$work/cwd" && OTDF_SHARED= "$bin" demo "${tiny[@]}" > "$work/out2.txt" 2> "$work/err2.txt")
check "a re-run succeeds and reuses the runs" grep -q "already finished" "$work/err2.txt"
check "both runs and the score file read the data with next_obs stored (the mixed source is shuffled)" $py - "$demo" <<'PY'
import glob, h5py, sys, yaml
runs = glob.glob(sys.argv[1] + "/runs/*/config.yaml")
assert len(runs) == 2 and all(yaml.safe_load(open(r))["next_obs"] == "stored" for r in runs), runs
n = h5py.File(sys.argv[1] + "/data/mixed_scores.hdf5").attrs["next_obs"]
assert (n.decode() if isinstance(n, bytes) else n) == "stored", n
PY
check "... collects and scores nothing again" bash -c "! grep -qE '^\\$ otdf (collect|score)' \"$work/err2.txt\""
check "... and prints the same report (but the time)" bash -c "cmp -s <(grep -v '^report:' \"$work/out1.txt\") <(grep -v '^report:' \"$work/out2.txt\")"

# Bad flags and a bad --config are refused before any work (nothing made under --work).
printf 'hidden_sizes: 16\nno_such_key: 1\n' > "$work/bad.yaml"
bad=("${tiny[@]}")
bad[${#bad[@]}-1]=$work/bad.yaml  # the --config value
expect_exit 2 "a --config with an unknown key is refused" env OTDF_SHARED= "$bin" demo "${bad[@]}" --work "$work/bad-demo"
check_err "... naming the file and the key" "bad.yaml.*no_such_key"
check "... before anything is written under --work" test ! -e "$work/bad-demo"
{ cat "$work/tiny.yaml"; echo "next_obs: official"; } > "$work/official.yaml"
bad[${#bad[@]}-1]=$work/official.yaml
expect_exit 2 "a --config with another next_obs is refused" env OTDF_SHARED= "$bin" demo "${bad[@]}" --work "$work/bad-demo"
check_err "... naming the file and why" "official.yaml.*next_obs 'official': the demo's mixed source is shuffled transitions"
check "... before anything is written under --work" test ! -e "$work/bad-demo"
expect_exit 2 "--eval-episodes beyond train's range is refused at once" env OTDF_SHARED= "$bin" demo "${tiny[@]}" --eval-episodes 100001 --work "$work/bad-demo"
expect_exit 2 "--shifted-size 0 is refused" env OTDF_SHARED= "$bin" demo "${tiny[@]}" --shifted-size 0 --work "$work/bad-demo"
check "... before anything is written under --work" test ! -e "$work/bad-demo"

# SIGTERM while a training step runs: passed on to the child, which checkpoints and exits;
# the demo waits for it (no orphan keeps the run directory locked) and exits 1.
# (in the same --work, whose data are cached; the finished 40-step runs make way for longer ones)
rm -rf "$demo/runs"
long=()
for ((i = 0; i < ${#tiny[@]}; i++)); do  # tiny's flags, with --steps 1000000
  long+=("${tiny[i]}")
  if [ "${tiny[i]}" = --steps ]; then long+=(1000000); i=$((i + 1)); fi
done
long+=(--work "$demo")
OTDF_SHARED= "$bin" demo "${long[@]}" > "$work/out3.txt" 2> "$work/err3.txt" &
pid=$!
for _ in $(seq 600); do [ -f "$demo/runs/iql-star-seed0/progress.csv" ] && break; sleep 0.1; done
sleep 0.5
kill -TERM $pid
wait $pid
rc=$?
check "SIGTERM during training: the demo exits 1 (exit $rc)" test $rc -eq 1
check "... saying how to continue" grep -q "stopped by SIGTERM; run the same command again to continue the demo" "$work/err3.txt"
# ([-]-out: the pattern must not match this check's own command line)
check "... and no train child is left running" bash -c "! pgrep -f -- '[-]-out $demo/runs' > /dev/null"
check "... which checkpointed its step" bash -c "ls '$demo/runs/iql-star-seed0/checkpoints/' | grep -q ."
exit $fail

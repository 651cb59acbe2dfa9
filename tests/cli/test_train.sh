#!/usr/bin/env bash
# `otdf train` / `otdf eval` contract on tiny data and networks: run directory layout,
# summary.json fields, resume after kill -9 bit-identical to an uninterrupted run (parameters
# and progress.csv), refusal of a score file from other data, exit codes.
set -uo pipefail
bin=${OTDF_BIN:?}/otdf
src_dir=${OTDF_SOURCE_DIR:?}
py=/usr/bin/python3
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
skip_without_command train
tiny="$src_dir/tests/cli/tiny_runs.py"
$py "$tiny" dataset "$work/src.hdf5" halfcheetah 600 1
$py "$tiny" dataset "$work/tar.hdf5" halfcheetah 300 2
$py "$tiny" dataset "$work/other.hdf5" halfcheetah 600 3
$py "$tiny" config "$work/tiny.yaml"
common=(--source "$work/src.hdf5" --target "$work/tar.hdf5" --env halfcheetah --shift kinematic --config "$work/tiny.yaml" --threads 1 --quiet)

# 1. a complete run and its files
expect_exit 0 "train runs" "$bin" train "${common[@]}" --out "$work/a" --seed 3
check "run directory layout" test -f "$work/a/config.yaml" -a -f "$work/a/progress.csv" -a -f "$work/a/summary.json" -a -f "$work/a/scores.hdf5" -a -f "$work/a/checkpoints/step-000000000060.ckpt"
check "no temp files left" test -z "$(find "$work" -name '*.tmp*')"
check "progress.csv: rows at steps 0,20,40,60; finite scores" $py - "$work/a/progress.csv" <<'PY'
import csv, sys, math
rows = list(csv.DictReader(open(sys.argv[1])))
assert [int(r["step"]) for r in rows] == [0, 20, 40, 60], [r["step"] for r in rows]
for r in rows:
    for k in ["target_return", "target_score", "source_return", "source_score", "steps_per_s", "wall_s"]:
        assert math.isfinite(float(r[k])), (k, r[k])
for r in rows[1:]:
    for k in ["q_loss", "v_loss", "actor_loss", "actor_extra", "mean_log_prob"]:
        assert math.isfinite(float(r[k])), (k, r[k])
    assert float(r["source_kept"]) == 12.0, r["source_kept"]  # floor(16 * 0.8)
# normalization: target with the OTDF kinematic references, source with D4RL's
for r in rows:
    t = 100 * (float(r["target_return"]) + 280.178953) / (7065.03 + 280.178953)
    s = 100 * (float(r["source_return"]) + 280.178953) / (12135.0 + 280.178953)
    assert abs(t - float(r["target_score"])) < 1e-9 and abs(s - float(r["source_score"])) < 1e-9
PY
check "summary.json fields" $py - "$work/a/summary.json" "$work/a/progress.csv" <<'PY'
import csv, json, sys
s = json.load(open(sys.argv[1])); rows = list(csv.DictReader(open(sys.argv[2])))
for k in ["otdf_version", "run_dir", "algo", "backbone", "robot", "shift", "seed", "steps", "max_step", "finished",
          "final_target_score", "best_target_score", "best_step", "final_source_score", "steps_per_second",
          "wall_time_s", "source_hash", "target_hash", "threads", "eval_episodes"]:
    assert k in s, k
assert s["finished"] and s["steps"] == 60 and s["seed"] == 3 and s["algo"] == "otdf" and s["threads"] == 1
assert s["final_target_score"] == float(rows[-1]["target_score"])
assert s["best_target_score"] == max(float(r["target_score"]) for r in rows)
assert len(s["source_hash"]) == 16 and len(s["target_hash"]) == 16 and s["steps_per_second"] > 0
assert s["build"]["build_isa"].startswith("x86-64") and s["build"]["host_cpu"] and "build_arithmetic" in s["build"], s["build"]
PY
check "config.yaml is resolved (reg_weight 0.1 for HalfCheetah kinematic, absolute paths)" \
  grep -q "^reg_weight: 0.1$" "$work/a/config.yaml"
check "config.yaml keeps the config file's values" grep -q "^hidden_sizes: 16$" "$work/a/config.yaml"
expect_exit 0 "re-running a finished run with --resume does nothing" "$bin" train "${common[@]}" --out "$work/a" --seed 3 --resume
check "... and says so" grep -q "already finished" "$work/out.txt"

# 1b. progress on a stderr that is not a terminal (a log file): labelled, rounded score; the
# eval counter counts episodes; --resume of the finished run with other --threads: no warning
# about an "interrupted run"
noisy=(--source "$work/src.hdf5" --target "$work/tar.hdf5" --env halfcheetah --shift kinematic --config "$work/tiny.yaml" --seed 5)
expect_exit 0 "train with progress to a log file" "$bin" train "${noisy[@]}" --threads 1 --out "$work/loud"
check "progress lines: 'target score' with 2 decimals, eval episodes counted" $py - "$work/err.txt" "$work/loud/config.yaml" <<'PY'
import re, sys
err = open(sys.argv[1]).read().splitlines()
episodes = int(re.search(r"^eval_episodes: (\d+)$", open(sys.argv[2]).read(), re.M).group(1))
train = [l for l in err if l.startswith("train: ")]
assert train and all(re.search(r" target score -?\d+\.\d\d$", l) for l in train if "score" in l), train
assert any("target score" in l for l in train), train
evals = [re.match(r"eval episodes: (\d+)/(\d+) ", l) for l in err if l.startswith("eval")]
assert evals and all(m and int(m.group(2)) == 2 * episodes for m in evals), (episodes, [l for l in err if l.startswith("eval")])
assert {int(m.group(1)) for m in evals} == {episodes, 2 * episodes}, evals
PY
expect_exit 0 "--resume of the finished run with other --threads" "$bin" train "${noisy[@]}" --threads 2 --out "$work/loud" --resume
check "... reports it finished, no 'interrupted run' warning" bash -c \
  "grep -q 'already finished' '$work/out.txt' && ! grep -q interrupted '$work/err.txt'"

# 2. same seed, same threads: bit-identical; another seed differs
expect_exit 0 "second identical run" "$bin" train "${common[@]}" --out "$work/b" --seed 3
check "same seed -> identical checkpoint" cmp -s "$work/a/checkpoints/step-000000000060.ckpt" "$work/b/checkpoints/step-000000000060.ckpt"
strip() { cut -d, -f1-17 "$1"; }  # drop the timing columns wall_s, train_s, steps_per_s
check "same seed -> identical progress.csv (timings aside)" cmp -s <(strip "$work/a/progress.csv") <(strip "$work/b/progress.csv")
expect_exit 0 "other seed" "$bin" train "${common[@]}" --out "$work/c" --seed 4
check "other seed -> other parameters" bash -c "! cmp -s '$work/a/checkpoints/step-000000000060.ckpt' '$work/c/checkpoints/step-000000000060.ckpt'"

# 3. kill -9 mid-run, then --resume: identical to an uninterrupted run
long=(--steps 3000 --eval-every 100 --seed 5)
expect_exit 0 "uninterrupted long run" "$bin" train "${common[@]}" "${long[@]}" --out "$work/full"
"$bin" train "${common[@]}" "${long[@]}" --out "$work/killed" > /dev/null 2>&1 &
pid=$!
# Wait for a checkpoint at step 200 or later (not for step-...200.ckpt itself: only the last two
# are kept, and under load a poll can miss the window in which that one file exists).
latest_checkpoint() { ls "$work/killed/checkpoints" 2> /dev/null | tail -1; }
for _ in $(seq 1 600); do
  [[ "$(latest_checkpoint)" > "step-000000000199.ckpt" ]] && break
  sleep 0.05
done
kill -9 $pid 2> /dev/null; wait $pid 2> /dev/null
check "the run was interrupted before its end" bash -c "! grep -q '\"finished\": true' '$work/killed/summary.json'"
check "the interrupted log has rows" test "$(wc -l < "$work/killed/progress.csv")" -ge 2
expect_exit 0 "resume after kill -9" "$bin" train "${common[@]}" "${long[@]}" --out "$work/killed" --resume
check "resumed -> identical final checkpoint" cmp -s "$work/full/checkpoints/step-000000003000.ckpt" "$work/killed/checkpoints/step-000000003000.ckpt"
check "resumed -> identical progress.csv (timings aside)" cmp -s <(strip "$work/full/progress.csv") <(strip "$work/killed/progress.csv")
check "resumed -> identical summary scores" $py - "$work/full/summary.json" "$work/killed/summary.json" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:])
for k in ["final_target_score", "best_target_score", "best_step", "final_source_score", "steps", "finished"]:
    assert a[k] == b[k], (k, a[k], b[k])
PY
check "only the last two checkpoints are kept" test "$(ls "$work/killed/checkpoints" | wc -l)" = 2
expect_exit 2 "--resume with a changed setting names the key" "$bin" train "${common[@]}" "${long[@]}" --out "$work/killed" --resume --proportion 0.5
check "... the key" grep -q "proportion" "$work/err.txt"
# a resume on data that changed at the same path (a re-collected dataset) is refused
cp "$work/src.hdf5" "$work/src_changing.hdf5"
changing=(--source "$work/src_changing.hdf5" --target "$work/tar.hdf5" --env halfcheetah --shift kinematic --config "$work/tiny.yaml" --threads 1 --quiet "${long[@]}")
"$bin" train "${changing[@]}" --out "$work/changing" > /dev/null 2>&1 &
pid=$!
for _ in $(seq 1 600); do [ -f "$work/changing/summary.json" ] && break; sleep 0.05; done
kill -TERM $pid; wait $pid
cp "$work/other.hdf5" "$work/src_changing.hdf5"
expect_exit 1 "--resume on changed source data" "$bin" train "${changing[@]}" --out "$work/changing" --resume
check "... is refused, naming the file" grep -q "source data '$work/src_changing.hdf5' is not what the run in .* started on" "$work/err.txt"
check "... and the run's scores are those of its data" $py -c "import h5py, json; f = h5py.File('$work/changing/scores.hdf5'); h = f.attrs['source_hash']; h = h.decode() if isinstance(h, bytes) else h; assert h == json.load(open('$work/changing/summary.json'))['source_hash']"

# checkpoints that read but do not fit the agent (another configuration's): refused, not a
# fresh start from a half-loaded agent
expect_exit 0 "a run to damage" "$bin" train "${common[@]}" --out "$work/misfit" --seed 8
sed 's/^hidden_sizes: 16$/hidden_sizes: 24/' "$work/tiny.yaml" > "$work/wide.yaml"
expect_exit 0 "a run with wider networks" "$bin" train --source "$work/src.hdf5" --target "$work/tar.hdf5" --env halfcheetah \
  --shift kinematic --config "$work/wide.yaml" --threads 1 --quiet --out "$work/wide" --seed 8
rm "$work/misfit/checkpoints/"* && cp "$work/wide/checkpoints/"* "$work/misfit/checkpoints/"
head -n 2 "$work/misfit/progress.csv" > "$work/p.csv" && mv "$work/p.csv" "$work/misfit/progress.csv"  # up to step 0
$py -c "import json; p = '$work/misfit/summary.json'; s = json.load(open(p)); s['finished'] = False; json.dump(s, open(p, 'w'))"
expect_exit 1 "--resume with checkpoints of another configuration" "$bin" train "${common[@]}" --out "$work/misfit" --seed 8 --resume
check "... is refused" grep -q "no checkpoint in .* loads into this agent" "$work/err.txt"

# 4. baselines
expect_exit 0 "iql-star runs without scores" "$bin" train "${common[@]}" --out "$work/star" --algo iql-star
check "iql-star keeps every source sample and has no constraint" $py - "$work/star/progress.csv" "$work/star/config.yaml" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert all(float(r["source_kept"]) == 16 for r in rows[1:]), [r["source_kept"] for r in rows]
cfg = open(sys.argv[2]).read()
assert "proportion: 1\n" in cfg and "weight: false" in cfg and "reg_weight: 0\n" in cfg, cfg
PY
check "iql-star computes no scores" test ! -e "$work/star/scores.hdf5"
expect_exit 0 "iql (target only) runs without --source" "$bin" train --target "$work/tar.hdf5" --env halfcheetah --shift kinematic --config "$work/tiny.yaml" --threads 1 --quiet --out "$work/iql" --algo iql
check "iql uses no source rows" $py -c "import csv,sys; r=list(csv.DictReader(open('$work/iql/progress.csv'))); assert all(float(x['source_kept'])==0 for x in r[1:])"
expect_exit 0 "uotdf runs" "$bin" train "${common[@]}" --out "$work/uotdf" --algo uotdf
# q_weighting reaches the rule: each form trains differently from the same start
noconfig=(--source "$work/src.hdf5" --target "$work/tar.hdf5" --env halfcheetah --shift kinematic --threads 1 --quiet)
for q in per_sample kept_rows mean; do
  { cat "$work/tiny.yaml"; echo "q_weighting: $q"; } > "$work/tiny_$q.yaml"
done
for q in per_sample kept_rows; do
  expect_exit 0 "uotdf with q_weighting: $q runs" "$bin" train "${noconfig[@]}" --config "$work/tiny_$q.yaml" --out "$work/uotdf_$q" --algo uotdf
done
check "... and the three forms give three Q losses" $py - "$work" <<'PY'
import csv, sys
q = [list(csv.DictReader(open(f"{sys.argv[1]}/{d}/progress.csv")))[1]["q_loss"] for d in ("uotdf", "uotdf_per_sample", "uotdf_kept_rows")]
assert len(set(q)) == 3, q
PY
expect_exit 2 "q_weighting: mean is refused" "$bin" train "${noconfig[@]}" --config "$work/tiny_mean.yaml" --out "$work/uotdf_bad" --algo uotdf
check_err "... naming the key" "q_weighting"
# next_obs: official reads the data as the official code does: the source through
# d4rl.qlearning_dataset (its time-limit rows and last row dropped), the target shifted
# (both need rows in episode order: the tiny datasets rewritten as episodes)
cp "$work/src.hdf5" "$work/src_to.hdf5"; $py "$tiny" episodes "$work/src_to.hdf5" 199 399
cp "$work/tar.hdf5" "$work/tar_ep.hdf5"; $py "$tiny" episodes "$work/tar_ep.hdf5"
grep -v '^next_obs:' "$work/tiny.yaml" > "$work/tiny_official.yaml"  # the default: official
expect_exit 0 "next_obs: official (the default) runs" "$bin" train --source "$work/src_to.hdf5" --target "$work/tar_ep.hdf5" --env halfcheetah --shift kinematic --threads 1 --quiet --config "$work/tiny_official.yaml" --out "$work/official_loaders"
check "... and records next_obs: official in the run's config" grep -Eq '^next_obs: "?official"?$' "$work/official_loaders/config.yaml"
expect_exit 1 "the default on rows that are not episodes is refused" "$bin" train --source "$work/src.hdf5" --target "$work/tar_ep.hdf5" --env halfcheetah --shift kinematic --threads 1 --quiet --config "$work/tiny_official.yaml" --out "$work/official_refused"
check_err "... naming the file and the way out" "'$work/src.hdf5': next_observations\[i\] is not observations\[i+1\] in .* use next_obs: stored"
check "... and leaves no run directory" test ! -e "$work/official_refused"
"$bin" score --source "$work/src_to.hdf5" --target "$work/tar_ep.hdf5" --out "$work/stored_scores.hdf5" --next-obs stored --quiet
expect_exit 1 "scores of another reading (stored) for a default run are refused" "$bin" train --source "$work/src_to.hdf5" --target "$work/tar_ep.hdf5" --env halfcheetah --shift kinematic --threads 1 --quiet --config "$work/tiny_official.yaml" --scores "$work/stored_scores.hdf5" --out "$work/official_refused"
check_err "... naming both readings and the command" "computed with next_obs 'stored', but the data are read with next_obs 'official' (otdf score --next-obs official)"
check "... scoring 597 source rows against 299 target rows" $py -c "
import h5py; a = h5py.File('$work/official_loaders/scores.hdf5').attrs
assert (a['source_rows'], a['target_rows']) == (597, 299), (a['source_rows'], a['target_rows'])"
check "... and training on them (not the stored form's)" $py -c "
import csv; r = [list(csv.DictReader(open(f'$work/{d}/progress.csv')))[1]['q_loss'] for d in ('a', 'official_loaders')]
assert r[0] != r[1], r"
# SIGTERM while otdf train scores a large source (12 chunks of 10000 x 5000, ~9 s): the stop comes
# between chunks, not after the whole scoring; the run directory stays, without scores
$py "$tiny" dataset "$work/big_src.hdf5" halfcheetah 120000 5
$py "$tiny" dataset "$work/big_tar.hdf5" halfcheetah 5000 6
"$bin" train --config "$work/tiny.yaml" --source "$work/big_src.hdf5" --target "$work/big_tar.hdf5" --env halfcheetah \
  --shift kinematic --threads 1 --quiet --out "$work/scoring_stop" > "$work/scoring_stop.txt" 2>&1 &
pid=$!
for _ in $(seq 1 600); do [ -f "$work/scoring_stop/config.yaml" ] && break; sleep 0.05; done
sleep 1
t0=$(date +%s%N)
kill -TERM $pid; wait $pid; rc=$?
elapsed_ms=$((($(date +%s%N) - t0) / 1000000))
check "SIGTERM during scoring: exit 1" test "$rc" = 1
check "... stopped during scoring" grep -q "stopped by SIGTERM during scoring; nothing new to save" "$work/scoring_stop.txt"
check "... within about a chunk (${elapsed_ms} ms; the 12 chunks take about 9 s)" test "$elapsed_ms" -lt 3000
check "... the run directory is kept, without a partial score file" test -f "$work/scoring_stop/config.yaml" -a ! -e "$work/scoring_stop/scores.hdf5"
for backbone in td3bc cql; do
  expect_exit 0 "OTDF on the $backbone backbone runs" "$bin" train "${common[@]}" --out "$work/$backbone" --backbone $backbone
  # TD3+BC updates its actor every 2nd step: the means are over the steps that computed them
  # (they were nan, and mean_log_prob half its value, when the other steps were counted)
  check "... and logs finite critic, actor and constraint means" $py -c "import csv,math; r=list(csv.DictReader(open('$work/$backbone/progress.csv'))); assert all(math.isfinite(float(x[k])) for x in r[1:] for k in ('q_loss', 'actor_loss', 'actor_extra', 'mean_log_prob')), r"
done

# 5. scores given explicitly; from other data they are refused
expect_exit 0 "train with --scores" "$bin" train "${common[@]}" --out "$work/given" --scores "$work/a/scores.hdf5" --seed 3
check "given scores == computed scores -> same result" cmp -s "$work/a/checkpoints/step-000000000060.ckpt" "$work/given/checkpoints/step-000000000060.ckpt"
"$bin" score --source "$work/other.hdf5" --target "$work/tar.hdf5" --out "$work/other_scores.hdf5" --quiet --next-obs stored
expect_exit 1 "a score file from other source data is refused" "$bin" train "${common[@]}" --out "$work/refused" --scores "$work/other_scores.hdf5"
check "... saying so" grep -q "other source data" "$work/err.txt"
check "... and leaves no run directory" test ! -e "$work/refused"
"$bin" score --source "$work/src.hdf5" --target "$work/other.hdf5" --out "$work/other_target_scores.hdf5" --quiet --next-obs stored
expect_exit 1 "a score file against other target data is refused" "$bin" train "${common[@]}" --out "$work/refused" --scores "$work/other_target_scores.hdf5"
check "... saying so" grep -q "computed against 600 target rows, but the target dataset has" "$work/err.txt"
expect_exit 1 "uotdf scores for algo otdf are refused" "$bin" train "${common[@]}" --out "$work/refused" --scores "$work/uotdf/scores.hdf5"
check "... saying so" grep -q "holds 'uotdf' scores, but 'otdf' scores are needed" "$work/err.txt"
expect_exit 2 "--algo uotdf with --proportion (unused by its filter)" "$bin" train "${common[@]}" --out "$work/refused" --algo uotdf --proportion 0.5
check "... names the key" grep -q "config key 'proportion' (--proportion) is not used by algo uotdf" "$work/err.txt"
expect_exit 2 "--reg-weight inf" "$bin" train "${common[@]}" --out "$work/refused" --reg-weight inf
check "... names the key" grep -q "config key 'reg_weight' must be finite" "$work/err.txt"
expect_exit 2 "--steps 1e12 (checkpoint names hold 12 digits)" "$bin" train "${common[@]}" --out "$work/refused" --steps 1000000000000
check_err "... naming the key and its range" "config key 'steps' must be in \[1, 1e12)"

# 6. eval
expect_exit 0 "eval --json" "$bin" eval --run "$work/a" --episodes 2 --json --quiet
check "eval JSON reproduces the final evaluation" $py - "$work/out.txt" "$work/a/summary.json" <<'PY'
import json, sys
e = json.load(open(sys.argv[1])); s = json.load(open(sys.argv[2]))
assert e["step"] == 60 and e["episodes"] == 2
assert e["target_score"] == s["final_target_score"] and e["source_score"] == s["final_source_score"], (e, s)
PY
expect_exit 0 "eval (text)" "$bin" eval --run "$work/a" --quiet
check "eval prints normalized scores" grep -q "normalized score" "$work/out.txt"
expect_exit 2 "eval of a non-run directory" "$bin" eval --run "$work"
check_err "... saying it is not a run directory" "is not a run directory (no config.yaml)"
expect_exit 2 "eval without --run" "$bin" eval
check_err "... naming the flag" "\-\-run is required"

# 7. exit codes of usage errors
expect_exit 2 "train without --out" "$bin" train "${common[@]}"
expect_exit 2 "train into an existing run without --resume" "$bin" train "${common[@]}" --out "$work/a"
check_err "... saying how to continue it" "resume"
data=(--source "$work/src.hdf5" --target "$work/tar.hdf5" --shift kinematic --config "$work/tiny.yaml" --quiet)
expect_exit 2 "train with a bad --env" "$bin" train "${data[@]}" --env cheetah --out "$work/x"
expect_exit 1 "train with a dataset of the wrong robot" "$bin" train "${data[@]}" --env hopper --out "$work/x"
check "... names the robot" grep -q "hopper" "$work/err.txt"
check "no run directory after failed setups" test ! -e "$work/x"
exit $fail

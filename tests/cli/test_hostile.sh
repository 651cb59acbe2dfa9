#!/usr/bin/env bash
# Hostile-input corpus (issue 13, docs/reliability.md "Hostile-input corpus"): every bad
# dataset / config / checkpoint / score file / flag of tests/cli/hostile/gen_corpus.py run
# through score, train, replay, eval and collect. Each case runs in its own directory holding
# copies of its inputs; the case asserts
#   - the documented exit code (2 usage / bad value / missing input, 1 bad data / runtime),
#   - a message on stderr naming the file / key / row / parameter (a regex per case),
#   - no death by signal (exit >= 128) and no hang (timeout),
#   - no new, removed or changed file anywhere in the case directory (inputs and output
#     paths): a listing + sha256 of the tree before and after, so a stray *.tmp.* file or a
#     half-made run directory is a failure; cases that must write name the paths they may add
#     or change.
# A failing case prints what was expected and what was seen. The summary table counts cases,
# clear errors, crashes, hangs and data lost; the script fails if any case fails.
set -uo pipefail
bin=${OTDF_BIN:?}/otdf
src_dir=${OTDF_SOURCE_DIR:?}
py=/usr/bin/python3
gen="$src_dir/tests/cli/hostile/gen_corpus.py"
# without MuJoCo the program has no train/replay/eval/collect (its --help lists the subcommands)
if ! "$bin" --help 2> /dev/null | grep -Eq '^ +train +'; then
  "$bin" --help > /dev/null 2>&1 || { echo "FAIL - '$bin --help' does not run"; exit 1; }
  echo "SKIP: otdf built without MuJoCo (no train command)"; exit 77
fi
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
t_begin=$SECONDS
CASE_TIMEOUT=${HOSTILE_CASE_TIMEOUT:-30}

# ---- the corpus ------------------------------------------------------------------------
corpus="$work/corpus"
$py "$gen" base "$corpus" || { echo "FAIL - corpus generation (base)"; exit 1; }
mkdir -p "$corpus/real"
tiny_train=(--env halfcheetah --shift kinematic --threads 1 --quiet)
"$bin" score --next-obs stored --source "$corpus/data/src.hdf5" --target "$corpus/data/tar.hdf5" --out "$corpus/real/scores.hdf5" --quiet \
  || { echo "FAIL - real score file"; exit 1; }
for w in "" 8; do
  "$bin" train --source "$corpus/data/src.hdf5" --target "$corpus/data/tar.hdf5" "${tiny_train[@]}" \
    --seed 3 --config "$corpus/config/tiny$w.yaml" --out "$corpus/real/run$w" > /dev/null \
    || { echo "FAIL - real run$w"; exit 1; }
done
$py "$gen" derived "$corpus" || { echo "FAIL - corpus generation (derived)"; exit 1; }
newest_ckpt=$(cat "$corpus/ckpt/name.txt")
older_ckpt=$(cat "$corpus/ckpt/older.txt")
# The SAC run of `collect` for its cases: one tiny run shared by the cases (copied in).
collect_small=(--sac-steps 400 --sac-hidden 16 --threads 1 --quiet --seed 3)
"$bin" collect --env hopper --recipe medium --size 200 --out "$corpus/real/collected.hdf5" --work "$corpus/real/sac" \
  "${collect_small[@]}" > /dev/null || { echo "FAIL - real collect"; exit 1; }

# ---- the case runner --------------------------------------------------------------------
# hcase [options] GROUP/NAME RC [options] -- CMD...   (options before the --, in any order)
#   RC        expected exit code(s): "1", "2", "0|1"
#   -i PATH   copy corpus PATH (file or directory) into the case directory at the same path
#   -e REGEX  stderr must match (grep -E); several -e: all must match
#   -x REGEX  stderr must not match
#   -n REGEX  paths (./x/y, as listed by find) matching REGEX may be added
#   -c REGEX  paths matching REGEX may change or disappear
#   -j        stdout must be exactly one JSON document (or empty when the exit code is not 0)
#   -b SHELL  set-up run in the case directory before the snapshot
#   -p SHELL  post-check run in the case directory; must exit 0
# CMD runs in the case directory; "otdf" as its first word is the program under test.
declare -A n_cases n_ok
total=0; passed=0; crashes=0; hangs=0; lost=0; stray=0; failed_names=()
snap() {  # sorted "type path hash-or-link-target" lines of a tree: one find, one sha256sum
  (cd "$1" && find . -mindepth 1 \( -type f -exec sha256sum {} + \) -o -printf '%y %p %l\n' \
    | awk 'length($1) == 64 && $2 ~ /^\.\// { print "f " $2 " " $1; next } { print }' | sort -k2)
}
tree_diff() {  # BEFORE AFTER -> "added P", "removed P", "changed P" (either list may be empty)
  awk 'FILENAME == ARGV[1] { b[$2] = $0; next } { a[$2] = $0 }
       END { for (p in b) if (!(p in a)) print "removed " p; else if (a[p] != b[p]) print "changed " p
             for (p in a) if (!(p in b)) print "added " p }' "$1" "$2" | sort
}
hcase() {
  local inputs=() must=() mustnot=() new_ok=() chg_ok=() json=0 setup="" post="" re p
  local pos=()
  while [ $# -gt 0 ] && [ "$1" != "--" ]; do  # options and the two positionals, in any order
    case $1 in
      -i) inputs+=("$2"); shift ;; -e) must+=("$2"); shift ;; -x) mustnot+=("$2"); shift ;;
      -n) new_ok+=("$2"); shift ;; -c) chg_ok+=("$2"); shift ;; -b) setup=$2; shift ;; -p) post=$2; shift ;;
      -j) json=1 ;;
      -*) echo "hcase: bad option $1"; exit 3 ;;
      *) pos+=("$1") ;;
    esac
    shift
  done
  [ $# -gt 0 ] && shift  # the --
  [ ${#pos[@]} = 2 ] || { echo "hcase: expected NAME RC before --, got: ${pos[*]}"; exit 3; }
  local name=${pos[0]} want=${pos[1]}
  local group=${name%%/*} dir="$work/cases/${name//\//__}"
  mkdir -p "$dir"
  for p in "${inputs[@]}"; do mkdir -p "$dir/$(dirname "$p")"; cp -a "$corpus/$p" "$dir/$p"; done
  if [ -n "$setup" ]; then (cd "$dir" && eval "$setup") || { echo "FAIL - $name: set-up failed: $setup"; exit 3; }; fi
  snap "$dir" > "$dir.before"
  local cmd=("$@")
  [ "${cmd[0]}" = otdf ] && cmd[0]=$bin
  (cd "$dir" && exec timeout -k 5 "$CASE_TIMEOUT" "${cmd[@]}") > "$dir.out" 2> "$dir.err"
  local rc=$?
  echo $rc > "$dir.rc"  # for post-checks
  snap "$dir" > "$dir.after"
  # the run lock (issue 13.6) holds the PID of the process that took it: rewritten by design
  chg_ok+=('^\./real/run/\.lock$')
  local problems=() seen_lost=0 seen_stray=0
  if [ $rc = 124 ]; then problems+=("hung: no exit within ${CASE_TIMEOUT}s (killed)"); hangs=$((hangs + 1))
  elif [ $rc -ge 128 ]; then problems+=("killed by signal $((rc - 128)) (exit $rc)"); crashes=$((crashes + 1)); fi
  if [[ "|$want|" != *"|$rc|"* ]]; then problems+=("exit code: expected $want, saw $rc"); fi
  for re in "${must[@]}"; do
    grep -Eq -- "$re" "$dir.err" || problems+=("stderr: expected a match of /$re/")
  done
  for re in "${mustnot[@]}"; do
    if grep -Eq -- "$re" "$dir.err"; then problems+=("stderr: expected no match of /$re/: $(grep -E -m1 -- "$re" "$dir.err")"); fi
  done
  if [ $json = 1 ] && { [ $rc = 0 ] || [ -s "$dir.out" ]; }; then
    $py -c 'import json, sys; json.load(open(sys.argv[1]))' "$dir.out" 2> /dev/null \
      || problems+=("stdout: expected exactly one JSON document, saw: $(head -c 300 "$dir.out" | tr '\n' '|')")
  fi
  local change path
  while read -r change path; do
    [ -z "$change" ] && continue
    local ok=0 re
    if [ "$change" = added ]; then
      for re in "${new_ok[@]}"; do [[ "$path" =~ $re ]] && ok=1; done
      [ $ok = 0 ] && { problems+=("files: new $path"); seen_stray=1; }
    else
      for re in "${chg_ok[@]}"; do [[ "$path" =~ $re ]] && ok=1; done
      [ $ok = 0 ] && { problems+=("files: $change $path"); seen_lost=1; }
    fi
  done < <(tree_diff "$dir.before" "$dir.after")
  lost=$((lost + seen_lost)); stray=$((stray + seen_stray))
  if [ -n "$post" ] && [ ${#problems[@]} = 0 ]; then
    (cd "$dir" && eval "$post") > "$dir.post" 2>&1 || problems+=("post-check failed: $post: $(tail -c 400 "$dir.post" | tr '\n' '|')")
  fi
  total=$((total + 1)); n_cases[$group]=$(( ${n_cases[$group]:-0} + 1 ))
  if [ ${#problems[@]} = 0 ]; then
    passed=$((passed + 1)); n_ok[$group]=$(( ${n_ok[$group]:-0} + 1 ))
    echo "ok   - $name (exit $rc)"
  else
    fail=1; failed_names+=("$name")
    echo "FAIL - $name"
    echo "       command: (cd case-dir && ${*})"
    for p in "${problems[@]}"; do echo "       $p"; done
    echo "       stderr (first lines):"; head -n 6 "$dir.err" | cut -c1-300 | sed 's/^/         | /'
  fi
}

snap "$corpus" > "$work/corpus.before"

# common pieces (paths relative to the case directory)
S=data/src.hdf5; T=data/tar.hdf5; CFG=config/tiny.yaml
score_ok=(otdf score --next-obs stored --source $S --target $T --quiet)
train_core=(otdf train --source $S --target $T --env halfcheetah --shift kinematic --quiet --config $CFG)
train_ok=("${train_core[@]}" --threads 1)
ds_inputs=(-i $S -i $T -i $CFG)
no_crash_noise='Segmentation|core dumped|terminate called|Assertion'

# ---- 1. datasets ----------------------------------------------------------------------
# VARIANT | expected stderr regex after the file name (the message names the file too)
ds_errors=(
  "missing_observations|missing dataset 'observations'"
  "missing_actions|missing dataset 'actions'"
  "missing_rewards|missing dataset 'rewards'"
  "missing_terminals|missing dataset 'terminals'"
  "rank3_observations|'observations'.*2-D.*\(300, 17, 1\)"
  "rank0_observations|'observations'.*2-D"
  "rank1_actions|'actions'.*2-D.*\(1800,\)"
  "rank2_rewards|'rewards'.*\(300, 2\)"
  "rank2_terminals|'terminals'.*\(300, 2\)"
  "rows_actions|'actions' has 299 rows"
  "rows_rewards|'rewards' has 301 rows"
  "rows_next_observations|'next_observations'"
  "rows_terminals|'terminals' has 299 rows"
  "rows_timeouts|'timeouts' has 297 rows"
  "zero_rows|'observations'.*(empty|0 rows)"
  "string_observations|'observations'.*not numeric"
  "flags_terminals|'terminals'.*row 7"
  "width_next_observations|'next_observations'"
  "group_observations|'observations'.*not a dataset"
  "text|not an HDF5 file"
  "empty|(not an HDF5 file|empty)"
  "garbage|not an HDF5 file"
  "truncated|(truncated|HDF5)"
  "truncated_header|(truncated|HDF5)"
)
for key in observations actions rewards next_observations; do
  for tag in nan inf ninf; do ds_errors+=("${tag}_$key|'$key'.*non-finite.*row 7"); done
done
for entry in "${ds_errors[@]}"; do
  v=${entry%%|*}; re=${entry#*|}; f=data/$v.hdf5
  hcase -i $f "${ds_inputs[@]}" -e "$v\.hdf5.*$re" -x "$no_crash_noise" "score/source-$v" 1 -- \
    otdf score --next-obs stored --source $f --target $T --out out.hdf5 --quiet
  hcase -i $f "${ds_inputs[@]}" -e "$v\.hdf5.*$re" "train/source-$v" 1 -- \
    otdf train --source $f --target $T "${tiny_train[@]}" --config $CFG --out run
  hcase -i $f -e "$v\.hdf5.*$re" -j "replay/$v" 1 -- otdf replay --env halfcheetah --data $f --json --threads 1
done
# as the target (the message names the target file)
for v in nan_observations missing_actions rows_actions zero_rows text truncated; do
  f=data/$v.hdf5
  hcase -i $f "${ds_inputs[@]}" -e "$v\.hdf5" "score/target-$v" 1 -- otdf score --next-obs stored --source $S --target $f --out out.hdf5 --quiet
  hcase -i $f "${ds_inputs[@]}" -e "$v\.hdf5" "train/target-$v" 1 -- \
    otdf train --source $S --target $f "${tiny_train[@]}" --config $CFG --out run
done
# a directory, a missing file: usage errors (exit 2) saying which
for cmdname in score train; do
  if [ $cmdname = score ]; then base=(otdf score --next-obs stored --target $T --out out.hdf5 --quiet); else base=(otdf train --target $T "${tiny_train[@]}" --config $CFG --out run); fi
  hcase -i data/dir.hdf5 "${ds_inputs[@]}" -e "dir\.hdf5" -e "is (actually )?a directory" -x "does not exist" "$cmdname/source-is-a-directory" 2 -- "${base[@]}" --source data/dir.hdf5
  hcase "${ds_inputs[@]}" -e "nonexistent\.hdf5" -e "(does not exist|no such file|not found)" "$cmdname/source-missing" 2 -- "${base[@]}" --source data/nonexistent.hdf5
done
hcase -i data/dir.hdf5 "${ds_inputs[@]}" -e "dir\.hdf5" -e "is (actually )?a directory" -x "does not exist" "train/target-is-a-directory" 2 -- \
  otdf train --source $S --target data/dir.hdf5 "${tiny_train[@]}" --config $CFG --out run
hcase -i data/dir.hdf5 -e "dir\.hdf5" -e "is (actually )?a directory" "replay/data-is-a-directory" 2 -- otdf replay --env halfcheetah --data data/dir.hdf5
hcase -e "nonexistent\.hdf5" -e "(does not exist|no such file|not found)" "replay/data-missing" 2 -- otdf replay --env halfcheetah --data data/nonexistent.hdf5
# wrong obs/act width for the robot (real dims: halfcheetah 17/6, hopper 11/3, walker2d 17/6, ant 111/8)
hcase -i data/hopper.hdf5 "${ds_inputs[@]}" -e "hopper\.hdf5.*obs 11.*tar\.hdf5.*obs 17" "score/width-source-vs-target" 1 -- \
  otdf score --next-obs stored --source data/hopper.hdf5 --target $T --out out.hdf5 --quiet
for pair in hopper:halfcheetah ant27:ant ant:hopper walker2d:hopper; do
  v=${pair%%:*}; robot=${pair#*:}
  hcase -i data/$v.hdf5 -i $CFG -e "$robot" -e "$v\.hdf5" "train/width-$v-for-$robot" 1 -- \
    otdf train --source data/$v.hdf5 --target data/$v.hdf5 --env $robot --shift none --threads 1 --quiet --config $CFG --out run
  hcase -i data/$v.hdf5 -e "$v\.hdf5.*dims" -j "replay/width-$v-for-$robot" 1 -- otdf replay --env $robot --data data/$v.hdf5 --json --threads 1
done
hcase -i data/hopper.hdf5 -j "replay/width-hopper-ok" 0 -- otdf replay --env hopper --data data/hopper.hdf5 --json --threads 1
# valid but unusual files: extra keys are kept, integer observations are numbers
for v in extra_keys int_observations; do
  hcase -i data/$v.hdf5 "${ds_inputs[@]}" -n '^\./out\.hdf5$' "score/ok-$v" 0 \
    -p "$py -c \"import h5py, numpy as np; c = h5py.File('out.hdf5')['cost'][()]; assert c.shape == (300,) and np.isfinite(c).all()\"" -- \
    otdf score --next-obs stored --source data/$v.hdf5 --target $T --out out.hdf5 --quiet
  hcase -i data/$v.hdf5 -j "replay/ok-$v" 0 -- otdf replay --env halfcheetah --data data/$v.hdf5 --json --threads 1
done
hcase -i data/extra_keys.hdf5 "${ds_inputs[@]}" -n '^\./run(/|$)' "train/ok-extra_keys" 0 -- \
  otdf train --source data/extra_keys.hdf5 --target $T "${tiny_train[@]}" --config $CFG --out run
# zero-norm rows: the cosine cost is undefined; the row is named, and train leaves no run directory (issue 13.7)
hcase -i data/zero_norm_row.hdf5 "${ds_inputs[@]}" -e "row 7" -e "zero.norm" "score/zero-norm-row" 1 -- \
  otdf score --next-obs stored --source data/zero_norm_row.hdf5 --target $T --out out.hdf5 --quiet
hcase -i data/zero_norm_row.hdf5 "${ds_inputs[@]}" -e "row 7" "train/zero-norm-row-no-run-dir" 1 -- \
  otdf train --source data/zero_norm_row.hdf5 --target $T "${tiny_train[@]}" --config $CFG --out run
# huge values (issue 13.4): scoring in double copes (finite scores) or refuses naming the key.
# Training: 1e30 observations may train finitely (state normalization) with a magnitude
# warning naming file/key/row, else stop with exit 1 naming the step and the loss; float32-max
# rewards overflow the critic targets, so that run must stop with exit 1 naming step and loss.
# Either way: no `null` final scores, no non-finite loss in progress.csv, a kept checkpoint.
hcase -i data/huge_observations.hdf5 "${ds_inputs[@]}" -n '^\./out\.hdf5$' "score/huge-observations" "0|1" \
  -p "$py -c \"import h5py, numpy as np; c = h5py.File('out.hdf5')['cost'][()]; assert np.isfinite(c).all()\" 2>/dev/null || grep -Eq \"huge_observations\\.hdf5.*'observations'\" ../score__huge-observations.err" -- \
  otdf score --next-obs stored --source data/huge_observations.hdf5 --target $T --out out.hdf5 --quiet
finite_run="test ! -e run || { $py -c \"
import csv, json, math
s = json.load(open('run/summary.json'))
assert s['final_target_score'] is not None, 'null final_target_score'
for r in list(csv.DictReader(open('run/progress.csv')))[1:]:
    for k in ['q_loss', 'v_loss', 'actor_loss']:
        assert math.isfinite(float(r[k])), ('non-finite', k, 'step', r['step'], r[k])
\" && ls run/checkpoints/*.ckpt > /dev/null; }"
stop_msg="(step [0-9]+.*(loss|q_loss|v_loss|actor)|(loss|q_loss|v_loss|actor).*step [0-9]+)"
hcase -i data/huge_observations.hdf5 "${ds_inputs[@]}" -n '^\./run(/|$)' \
  -e "huge_observations\.hdf5.*'observations'.*row 7|$stop_msg" "train/huge_observations-warn-or-stop" "0|1" \
  -p "{ [ \$(cat ../train__huge_observations-warn-or-stop.rc) = 0 ] || grep -Eq '$stop_msg' ../train__huge_observations-warn-or-stop.err; } && $finite_run" -- \
  otdf train --source data/huge_observations.hdf5 --target $T "${tiny_train[@]}" --config $CFG --out run
hcase -i data/huge_rewards.hdf5 "${ds_inputs[@]}" -n '^\./run(/|$)' -e "(non-finite|NaN|nan|inf)" -e "$stop_msg" \
  "train/huge_rewards-nonfinite-training" 1 -p "$finite_run" -- \
  otdf train --source data/huge_rewards.hdf5 --target $T "${tiny_train[@]}" --config $CFG --out run
# MuJoCo warnings (unstable simulation) go to stderr: --json stdout stays JSON (issue 13.5)
hcase -i data/huge_observations.hdf5 -j "replay/json-with-mujoco-warnings" "0|1" -- \
  otdf replay --env halfcheetah --data data/huge_observations.hdf5 --json --threads 1

# ---- 2. score files (train --scores) ---------------------------------------------------------
# VARIANT | exit | stderr regex (after the file name)
sc_errors=(
  "nan_cost|1|'cost'.*((non-finite|NaN|nan).*row 7|row 7.*(NaN|nan|finite))"
  "inf_cost|1|'cost'.*((non-finite|inf).*row 7|row 7.*(inf|finite))"
  "ninf_cost|1|'cost'.*((non-finite|inf).*row 7|row 7.*(inf|finite))"
  "missing_source_hash|1|missing attribute 'source_hash'"
  "missing_source_rows|1|missing attribute 'source_rows'"
  "rows_cost_vs_attr|1|'cost' has 299 rows"
  "rows_fewer|1|299 source rows"
  "rank2_cost|1|'cost'.*1-D"
  "other_hash|1|other source data"
  "string_cost|1|'cost'.*not numeric"
  "cost_only|1|missing attribute"
  "truncated|1|(truncated|HDF5)"
)
for entry in "${sc_errors[@]}"; do
  v=${entry%%|*}; rest=${entry#*|}; code=${rest%%|*}; re=${rest#*|}; f=scores/$v.hdf5
  hcase -i $f "${ds_inputs[@]}" -e "$v\.hdf5.*$re" "scores/$v" $code -- "${train_ok[@]}" --scores $f --out run
done
# a D4RL file given as a score file, and a score file given as a dataset
hcase "${ds_inputs[@]}" -e "src\.hdf5.*'cost'" "scores/d4rl-file-as-scores" 1 -- "${train_ok[@]}" --scores $S --out run
hcase -i real/scores.hdf5 "${ds_inputs[@]}" -e "scores\.hdf5.*missing dataset 'observations'" "score/scores-file-as-source" 1 -- \
  otdf score --next-obs stored --source real/scores.hdf5 --target $T --out out.hdf5 --quiet
hcase -i real/scores.hdf5 -i $T -i $CFG -e "scores\.hdf5.*missing dataset 'observations'" "train/scores-file-as-source" 1 -- \
  otdf train --source real/scores.hdf5 --target $T "${tiny_train[@]}" --config $CFG --out run
hcase -i real/scores.hdf5 -e "scores\.hdf5.*missing dataset 'observations'" -j "replay/scores-file-as-data" 1 -- \
  otdf replay --env halfcheetah --data real/scores.hdf5 --json
hcase -i data/dir.hdf5 "${ds_inputs[@]}" -e "dir\.hdf5" -e "is (actually )?a directory" "scores/directory" 2 -- "${train_ok[@]}" --scores data/dir.hdf5 --out run
hcase "${ds_inputs[@]}" -e "nonexistent\.hdf5" "scores/missing" 2 -- "${train_ok[@]}" --scores data/nonexistent.hdf5 --out run
hcase -i real/scores.hdf5 "${ds_inputs[@]}" -n '^\./run(/|$)' "scores/ok-real" 0 -- "${train_ok[@]}" --scores real/scores.hdf5 --out run

# ---- 3. configs (train --config) -----------------------------------------------------------
# CONFIG | stderr regex: the key (and the file for unparsable ones); all exit 2, no run dir
cf_errors=(
  "unknown_key|unknown key 'hiden_sizes'"
  "type_batch_size|'batch_size'"
  "type_gamma|'gamma'"
  "type_weight|'weight'"
  "type_steps_float|'steps'"
  "type_steps_list|'steps'"
  "type_robot_map|'robot'"
  "dup_batch_size|(duplicate|twice|more than once).*'batch_size'|'batch_size'.*(duplicate|twice|more than once)"
  "dup_steps|(duplicate|twice|more than once).*'steps'|'steps'.*(duplicate|twice|more than once)"
  "neg_batch_size|'batch_size'"
  "neg_steps|'steps'"
  "zero_eval_freq|'eval_freq'"
  "range_gamma|'gamma'"
  "range_proportion|'proportion'"
  "range_tau|'tau'"
  "nan_actor_lr|'actor_lr'"
  "inf_critic_lr|'critic_lr'"
  "seed_neg|'seed'"
  "seed_2p64|'seed'"
  "steps_beyond_int64|'steps'"
  "steps_1e30|'steps'"
  "batch_overflow|'batch_size'"
  "robot_invalid|'robot'.*cheetah|cheetah.*'robot'"
  "shift_invalid|'shift'"
  "algo_invalid|'algo'"
  "list|list\.yaml.*mapping"
  "scalar|scalar\.yaml.*mapping"
  "bad_yaml|bad_yaml\.yaml.*(YAML|yaml)"
  "tabs|tabs\.yaml.*(YAML|yaml)"
  "garbage|garbage\.yaml"
  "nul|nul\.yaml"
  "dir|dir\.yaml.*(is a directory|cannot be read)"
  "nonexistent|nonexistent\.yaml.*(does not exist|cannot be read)"
)
for entry in "${cf_errors[@]}"; do
  v=${entry%%|*}; re=${entry#*|}; f=config/$v.yaml
  ins=(-i $S -i $T); [ -e "$corpus/$f" ] && ins+=(-i $f)
  # robot/shift come from the config in these two
  if [ $v = robot_invalid ] || [ $v = shift_invalid ]; then
    if [ $v = robot_invalid ]; then fl=(--shift kinematic); else fl=(--env halfcheetah); fi
    hcase "${ins[@]}" -e "$re" "config/$v" 2 -- otdf train --source $S --target $T "${fl[@]}" --threads 1 --quiet --config $f --out run
  else
    hcase "${ins[@]}" -e "$re" "config/$v" 2 -- otdf train --source $S --target $T "${tiny_train[@]}" --config $f --out run
  fi
done
# an empty config is an empty mapping: defaults (flags shrink the run)
# (next_obs official: data in episode order)
hcase -i data/src_ep.hdf5 -i data/tar_ep.hdf5 -i config/empty.yaml -n '^\./run(/|$)' "config/empty-is-defaults" 0 -- \
  otdf train --source data/src_ep.hdf5 --target data/tar_ep.hdf5 "${tiny_train[@]}" --config config/empty.yaml --steps 2 --eval-every 2 \
  --vae-steps 2 --eval-episodes 1 --out run

# ---- 4. checkpoints (eval of a run whose newest checkpoint is bad) -----------------------------
# The damaged newest checkpoint is skipped with a warning naming it and why, and the older one
# (kept for this) is evaluated; with both damaged, eval fails naming the last one tried.
ck_errors=(
  "truncated_body|truncated"
  "truncated_header|truncated"
  "empty|(truncated|empty)"
  "bad_magic|bad magic"
  "flipped_crc|checksum"
  "flipped_body|checksum"
  "bad_version|version"
  "trailing|trailing"
  "wrong_shapes|expected shape"
)
for entry in "${ck_errors[@]}"; do
  v=${entry%%|*}; re=${entry#*|}
  hcase -i real/run -b "cp ../../corpus/ckpt/$v.ckpt real/run/checkpoints/$newest_ckpt" \
    -e "skipping checkpoint .*$newest_ckpt.*$re" -j "eval/ckpt-$v" 0 -- otdf eval --run real/run --episodes 1 --json --quiet --threads 1
  hcase -i real/run -b "cp ../../corpus/ckpt/$v.ckpt real/run/checkpoints/$newest_ckpt && cp ../../corpus/ckpt/$v.ckpt real/run/checkpoints/$older_ckpt" \
    -e "$older_ckpt.*$re" -j "eval/ckpt-$v-both" 1 -- otdf eval --run real/run --episodes 1 --json --quiet --threads 1
done
hcase -i real/run -b "rm real/run/checkpoints/$newest_ckpt && mkdir real/run/checkpoints/$newest_ckpt" \
  -e "skipping checkpoint .*$newest_ckpt" "eval/ckpt-is-a-directory" 0 -- otdf eval --run real/run --episodes 1 --quiet --threads 1
hcase -i real/run -b "cp ../../corpus/ckpt/truncated_body.ckpt real/run/checkpoints/$newest_ckpt" \
  -e "skipping checkpoint" -j "eval/ckpt-older-step" 0 \
  -p "/usr/bin/python3 -c \"import json, sys; assert json.load(open(sys.argv[1]))['step'] == int('$older_ckpt'[5:17])\" \$dir.out" -- \
  otdf eval --run real/run --episodes 1 --json --quiet --threads 1
# NaN parameters in a valid container: refused naming the tensor (a diverged run's weights),
# so the older checkpoint is evaluated, the JSON on stdout intact (issue 13.5)
hcase -i real/run -b "cp ../../corpus/ckpt/nan_params.ckpt real/run/checkpoints/$newest_ckpt" \
  -e "skipping checkpoint .*$newest_ckpt.*tensor '.*actor.*' entry [0-9]+ is NaN" -j "eval/ckpt-nan-params-json" 0 -- \
  otdf eval --run real/run --episodes 1 --json --quiet --threads 1
hcase -i real/run -j "eval/json-ok" 0 -- otdf eval --run real/run --episodes 1 --json --quiet --threads 1
hcase -i real/run -e "--threads" "eval/threads-negative" 2 -- otdf eval --run real/run --threads -1 --episodes 1 --quiet
hcase -i real/run -e "--episodes" "eval/episodes-zero" 2 -- otdf eval --run real/run --episodes 0 --quiet
hcase -i real/run -e "--episodes" "eval/episodes-beyond-int64" 2 -- otdf eval --run real/run --episodes 99999999999999999999 --quiet
hcase -e "nowhere" "eval/run-missing" 2 -- otdf eval --run nowhere
hcase -i $S -e "src\.hdf5" "eval/run-is-a-file" 2 -- otdf eval --run $S
hcase -i real/run -b "rm -r real/run/checkpoints" -e "checkpoint" "eval/no-checkpoints" 1 -- otdf eval --run real/run --quiet

# ---- 5. resume of damaged runs -------------------------------------------------------------
# An unfinished run: the real run as it was after its step-40 checkpoint (the step-60
# checkpoint and progress row gone, summary not finished).
unfinish="rm real/run/checkpoints/$newest_ckpt && sed -i '\$d' real/run/progress.csv && sed -i 's/\"finished\": true/\"finished\": false/' real/run/summary.json"
# the run stores absolute paths to the corpus inputs (read only; the corpus is checked at the end)
resume=(otdf train --out real/run --resume --threads 1 --quiet)
hcase -i real/run -b "$unfinish" -c '^\./real/run/(progress\.csv|summary\.json|checkpoints/.*)$' -n '^\./real/run/checkpoints/' \
  -p "cmp real/run/checkpoints/$newest_ckpt ../../corpus/real/run/checkpoints/$newest_ckpt && cmp <(cut -d, -f1-17 real/run/progress.csv) <(cut -d, -f1-17 ../../corpus/real/run/progress.csv)" \
  "train/resume-unfinished-bit-identical" 0 -- "${resume[@]}"
hcase -i real/run -b "$unfinish && cp ../../corpus/ckpt/truncated_body.ckpt real/run/checkpoints/step-000000000040.ckpt" \
  -e "step-000000000040\.ckpt" "train/resume-all-checkpoints-corrupt" 1 -- "${resume[@]}"
hcase -i real/run -b "$unfinish && rm -r real/run/checkpoints" -e "checkpoint" \
  "train/resume-checkpoints-deleted-keeps-progress" 1 -- "${resume[@]}"
hcase -i real/run -b "rm real/run/summary.json" -n '^\./real/run/summary\.json$' \
  -p "$py -c \"import csv, json; s = json.load(open('real/run/summary.json')); r = list(csv.DictReader(open('real/run/progress.csv')))[-1]; assert s['final_target_score'] is not None and s['final_target_score'] == float(r['target_score']) and s['finished'], s\"" \
  "train/resume-summary-deleted-no-null-scores" 0 -- "${resume[@]}"
hcase -i real/run -b "$unfinish && : > real/run/progress.csv.tmp.4194999 && : > real/run/checkpoints/step-000000000060.ckpt.tmp.4194998 && : > real/run/summary.json.tmp.4194997 && : > real/run/progress.csv.tmp.$$" \
  -c '^\./real/run/(progress\.csv|summary\.json|checkpoints/.*)(\.tmp\.419499[789])?$' -n '^\./real/run/checkpoints/step-[0-9]+\.ckpt$' \
  -p "test ! -e real/run/progress.csv.tmp.4194999 && test ! -e real/run/checkpoints/step-000000000060.ckpt.tmp.4194998 && test ! -e real/run/summary.json.tmp.4194997 && test -e real/run/progress.csv.tmp.$$" \
  "train/resume-removes-stale-tmp-of-dead-pids" 0 -- "${resume[@]}"
hcase -i real/run -b "$unfinish" -e "(proportion)" "train/resume-changed-setting" 2 -- "${resume[@]}" --proportion 0.5
hcase -i real/run -b "$unfinish && : > real/run/config.yaml" -e "config\.yaml" "train/resume-empty-config-yaml" "1|2" -- "${resume[@]}"
hcase -i real/run -b "$unfinish && head -c 100 ../../corpus/data/garbage.hdf5 > real/run/config.yaml" -e "config\.yaml" "train/resume-garbage-config-yaml" "1|2" -- "${resume[@]}"
hcase -i real/run -b "$unfinish && head -c 30 ../../corpus/real/run/progress.csv > real/run/progress.csv" -e "progress\.csv" "train/resume-truncated-progress-csv" 1 -- "${resume[@]}"

# ---- 6. flags --------------------------------------------------------------------------
hcase "${ds_inputs[@]}" -e "--seed" "train/seed-negative" 2 -- "${train_ok[@]}" --out run --seed -1
hcase "${ds_inputs[@]}" -e "--seed" "train/seed-2p64" 2 -- "${train_ok[@]}" --out run --seed 18446744073709551616
hcase "${ds_inputs[@]}" -e "--steps" "train/steps-beyond-int64" 2 -- "${train_ok[@]}" --out run --steps 99999999999999999999
hcase "${ds_inputs[@]}" -e "(--steps|'steps')" "train/steps-negative" 2 -- "${train_ok[@]}" --out run --steps -5
hcase "${ds_inputs[@]}" -e "(--eval-every|'eval_freq')" "train/eval-every-zero" 2 -- "${train_ok[@]}" --out run --eval-every 0
hcase "${ds_inputs[@]}" -e "(--proportion|'proportion')" "train/proportion-above-1" 2 -- "${train_ok[@]}" --out run --proportion 1.5
hcase "${ds_inputs[@]}" -e "(--threads|'threads')" "train/threads-negative" 2 -- "${train_core[@]}" --out run --threads -1
hcase "${ds_inputs[@]}" -e "(--eval-episodes|'eval_episodes')" "train/eval-episodes-zero" 2 -- "${train_ok[@]}" --out run --eval-episodes 0
hcase -i real/scores.hdf5 "${ds_inputs[@]}" -e "--proportion" -e "--reg-weight" -e "--scores" -e "iql-star" "train/conflicting-iql-star-flags" 2 -- \
  "${train_ok[@]}" --out run --algo iql-star --proportion 0.5 --reg-weight 0.3 --scores real/scores.hdf5
hcase -i $T -i $CFG -e "--trace" "train/trace-steps-without-trace" 2 -- \
  otdf train --target $T "${tiny_train[@]}" --config $CFG --algo iql --out run --trace-steps 5
hcase "${ds_inputs[@]}" -e "--env" "train/env-invalid" 2 -- otdf train --source $S --target $T --env cheetah --shift kinematic --config $CFG --out run
hcase "${ds_inputs[@]}" -e "--out" "train/out-missing" 2 -- otdf train --source $S --target $T "${tiny_train[@]}" --config $CFG
hcase "${ds_inputs[@]}" -e "exists" "train/out-exists-no-resume" 2 -b "mkdir run && echo keep > run/file.txt" -- "${train_ok[@]}" --out run
hcase "${ds_inputs[@]}" -e "not a run directory" "train/resume-into-non-run-dir" 2 -b "mkdir run && echo keep > run/file.txt" -- "${train_ok[@]}" --out run --resume
hcase "${ds_inputs[@]}" -e "(--threads|threads)" "score/threads-negative" 2 -- "${score_ok[@]}" --out out.hdf5 --threads -1
hcase "${ds_inputs[@]}" -e "(--chunk|chunk)" "score/chunk-negative" 2 -- "${score_ok[@]}" --out out.hdf5 --chunk -5
hcase "${ds_inputs[@]}" -e "(--max-iterations|iterations)" "score/max-iterations-beyond-int" 2 -- "${score_ok[@]}" --out out.hdf5 --max-iterations 99999999999
hcase "${ds_inputs[@]}" -e "(--epsilon|epsilon)" "score/epsilon-nan" 2 -- "${score_ok[@]}" --out out.hdf5 --epsilon nan
hcase -e "(--threads|threads)" -i $S "replay/threads-negative" 2 -- otdf replay --env halfcheetah --data $S --threads -1
hcase -e "(--env|cheetah)" -i $S "replay/env-invalid" 2 -- otdf replay --env cheetah --data $S
hcase -e "(--shift|sideways)" -i $S "replay/shift-invalid" 2 -- otdf replay --env halfcheetah --shift sideways --data $S

# ---- 7. score --out (issue 13.1) -----------------------------------------------------------
# the output is one of the inputs: same path, a symlink, another relative path, a hard link
hcase "${ds_inputs[@]}" -e "src\.hdf5" -e "(input|--source)" "score/out-is-source" 2 -- "${score_ok[@]}" --out $S
hcase "${ds_inputs[@]}" -e "tar\.hdf5" -e "(input|--target)" "score/out-is-target" 2 -- "${score_ok[@]}" --out $T
hcase "${ds_inputs[@]}" -b "ln -s src.hdf5 data/link.hdf5" -e "link\.hdf5" -e "(input|--source|same file)" "score/out-symlink-to-source" 2 -- "${score_ok[@]}" --out data/link.hdf5
hcase "${ds_inputs[@]}" -b "mkdir sub" -e "(input|--source|same file)" "score/out-relative-path-to-source" 2 -- "${score_ok[@]}" --out sub/../data/./src.hdf5
hcase "${ds_inputs[@]}" -b "ln data/src.hdf5 data/hard.hdf5" -e "hard\.hdf5" -e "(input|--source|same file)" "score/out-hardlink-to-source" 2 -- "${score_ok[@]}" --out data/hard.hdf5
hcase "${ds_inputs[@]}" -b "ln -s data/src.hdf5 src-link.hdf5" -e "(input|--source|same file)" "score/source-symlink-out-real" 2 -- \
  otdf score --next-obs stored --source src-link.hdf5 --target $T --out data/src.hdf5 --quiet
# an existing file that is not a score file: refused unless --force
hcase -i data/notes.txt "${ds_inputs[@]}" -e "notes\.txt" -e "(not .*score file|--force)" "score/out-existing-text-file" 2 -- "${score_ok[@]}" --out data/notes.txt
hcase -i data/other_src.hdf5 "${ds_inputs[@]}" -e "other_src\.hdf5" -e "(not .*score file|--force)" "score/out-existing-dataset" 2 -- "${score_ok[@]}" --out data/other_src.hdf5
hcase -i data/notes.txt "${ds_inputs[@]}" -c '^\./data/notes\.txt$' "score/out-existing-text-file-force" 0 \
  -p "$py -c \"import h5py; assert h5py.File('data/notes.txt')['cost'].shape == (300,)\"" -- "${score_ok[@]}" --out data/notes.txt --force
# an existing score file is replaced, with a notice naming it
hcase -i real/scores.hdf5 "${ds_inputs[@]}" -c '^\./real/scores\.hdf5$' -e "scores\.hdf5" -e "(replac|overwrit)" "score/out-existing-score-file-notice" 0 -- \
  otdf score --next-obs stored --source $S --target $T --out real/scores.hdf5 --quiet --chunk 100
# a directory as --out: refused before solving (no solver progress on stderr)
hcase "${ds_inputs[@]}" -b "mkdir outdir" -e "outdir" -e "(is a directory|directory)" -x "(chunk|sinkhorn|Sinkhorn|wrote|score: [0-9])" "score/out-is-a-directory" 2 -- \
  otdf score --next-obs stored --source $S --target $T --out outdir
hcase "${ds_inputs[@]}" -e "nodir" "score/out-in-missing-directory" "1|2" -x "wrote" -- "${score_ok[@]}" --out nodir/out.hdf5
hcase "${ds_inputs[@]}" -n '^\./out\.hdf5$' "score/ok" 0 -- "${score_ok[@]}" --out out.hdf5

# ---- 8. collect -----------------------------------------------------------------------
col=(otdf collect --env hopper --recipe random "${collect_small[@]}")
hcase -e "--size" "collect/size-zero" 2 -- "${col[@]}" --size 0 --out out.hdf5 --work sac
hcase -e "--size" "collect/size-negative" 2 -- "${col[@]}" --size -5 --out out.hdf5 --work sac
hcase -e "--size" "collect/size-beyond-int64" 2 -- "${col[@]}" --size 99999999999999999999 --out out.hdf5 --work sac
hcase -e "--seed" "collect/seed-negative" 2 -- otdf collect --env hopper --recipe random --size 50 --seed -1 --quiet --out out.hdf5 --work sac
hcase -e "--threads" "collect/threads-negative" 2 -- otdf collect --env hopper --recipe random --size 50 --threads -1 --quiet --out out.hdf5 --work sac
hcase -e "--sac-steps" "collect/sac-steps-beyond-int64" 2 -- otdf collect --env hopper --recipe medium --size 50 --sac-steps 99999999999999999999 --quiet --out out.hdf5 --work sac
hcase -e "(--recipe|bogus)" "collect/recipe-invalid" 2 -- otdf collect --env hopper --recipe bogus --size 50 --quiet --out out.hdf5
hcase -e "(--env|cheetah)" "collect/env-invalid" 2 -- otdf collect --env cheetah --recipe random --size 50 --quiet --out out.hdf5
hcase -b "mkdir outdir" -e "outdir" -e "(is a directory|directory)" "collect/out-is-a-directory" 2 -- "${col[@]}" --size 50 --out outdir --work sac
hcase -e "nodir" "collect/out-in-missing-directory" "1|2" -- "${col[@]}" --size 50 --out nodir/out.hdf5 --work sac
hcase -i data/notes.txt -e "notes\.txt" "collect/out-existing-text-file" 2 -- "${col[@]}" --size 50 --out data/notes.txt --work sac
hcase -i real/sac -n '^\./out\.hdf5$' -n '^\./real/sac/' -c '^\./real/sac/' "collect/ok-cached-sac" 0 \
  -p "$py -c \"import h5py; assert h5py.File('out.hdf5')['observations'].shape == (200, 11)\"" -- \
  otdf collect --env hopper --recipe medium "${collect_small[@]}" --size 200 --out out.hdf5 --work real/sac

# ---- summary ---------------------------------------------------------------------------
snap "$corpus" > "$work/corpus.after"  # the shared corpus itself is never written by a case
total=$((total + 1)); n_cases[corpus]=1
if cmp -s "$work/corpus.before" "$work/corpus.after"; then passed=$((passed + 1)); n_ok[corpus]=1; echo "ok   - corpus unchanged"
else fail=1; failed_names+=("corpus/unchanged"); echo "FAIL - the shared corpus changed:"; tree_diff "$work/corpus.before" "$work/corpus.after" | sed 's/^/       /'; lost=$((lost + 1)); fi
echo
echo "hostile-input corpus: $(( SECONDS - t_begin )) s"
printf '%-10s %7s %7s\n' command cases passed
for g in $(printf '%s\n' "${!n_cases[@]}" | sort); do printf '%-10s %7d %7d\n' "$g" "${n_cases[$g]}" "${n_ok[$g]:-0}"; done
printf '%-10s %7d %7d\n' total "$total" "$passed"
echo "cases $total, clear errors/expected results $passed, crashes $crashes, hangs $hangs, data lost $lost, stray files $stray, failed $(( total - passed ))"
if [ $(( total - passed )) -gt 0 ]; then echo "failed cases:"; printf '  %s\n' "${failed_names[@]}"; fi
exit $fail

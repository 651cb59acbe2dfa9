#!/usr/bin/env bash
# Fault tests (issue 13, docs/reliability.md "Fault tests"): a full disk, a read-only disk,
# kill -9 at random points and a concurrent second process, for score, collect and train.
#   - ENOSPC: a small tmpfs mounted by the test (mount -t tmpfs -o size=...), filled to a
#     given number of free bytes with a filler file; the command must exit 1 naming the
#     cause (strerror: "No space left on device"), without a signal, the previous output at
#     the same path byte-identical, no *.tmp.* file and no half-made run directory left.
#   - EROFS: the tmpfs remounted read-only (root ignores permission bits, so chmod is no test).
#   - kill -9 at seeded random times: the previous output intact (or the complete new one),
#     and a resumed run bit-identical to an uninterrupted one.
#   - two `train --resume` of one run: the second exits 1 naming the holder's PID.
# Needs mount permission (CI runs as root); without it the script skips with a message.
set -uo pipefail
bin=${OTDF_BIN:?}/otdf
src_dir=${OTDF_SOURCE_DIR:?}
py=/usr/bin/python3
# without MuJoCo the program has no train/replay/eval/collect (its --help lists the subcommands)
if ! "$bin" --help 2> /dev/null | grep -Eq '^ +train +'; then
  "$bin" --help > /dev/null 2>&1 || { echo "FAIL - '$bin --help' does not run"; exit 1; }
  echo "SKIP: otdf built without MuJoCo (no train command)"; exit 77
fi
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
t_begin=$SECONDS
mnt="$work/mnt"
mkdir -p "$mnt"
mounted=0
cleanup() {
  [ -n "${bgpid:-}" ] && kill -9 "$bgpid" 2> /dev/null
  if [ $mounted = 1 ]; then umount "$mnt" 2> /dev/null || umount -l "$mnt" 2> /dev/null; fi
  rm -rf "$work"
}
trap cleanup EXIT
if ! mount -t tmpfs -o size=64k tmpfs "$mnt" 2> "$work/mount_err.txt"; then
  echo "SKIP: cannot mount a tmpfs ($(cat "$work/mount_err.txt")); the fault tests need mount permission (root)"
  exit 77
fi
umount "$mnt"
RANDOM=${FAULT_SEED:-13}  # seeded: the kill points are reproducible
echo "# fault seed ${FAULT_SEED:-13}"
n_cases=0; n_ok=0; crashes=0; lost=0
# fcheck NAME CONDITION...: one assertion; counted in the summary
fcheck() {
  local name=$1; shift
  n_cases=$((n_cases + 1))
  if "$@"; then echo "ok   - $name"; n_ok=$((n_ok + 1)); else echo "FAIL - $name"; fail=1; failed+=("$name"); fi
}
failed=()
# fs_mount SIZE: a fresh tmpfs of SIZE at $mnt
fs_mount() { mount -t tmpfs -o "size=$1" tmpfs "$mnt" && mounted=1; }
fs_umount() { umount "$mnt" && mounted=0; }
# fill_to FREE_BYTES: a filler file leaves about FREE_BYTES free
fill_to() {
  local free
  dd if=/dev/zero of="$mnt/.filler" bs=4096 count=$((1 << 20)) status=none 2> /dev/null
  if [ "$1" -gt 0 ]; then
    free=$1
    local size; size=$(stat -c %s "$mnt/.filler")
    truncate -s $((size > free ? size - free : 0)) "$mnt/.filler"
  fi
}
# run_cmd NAME CMD...: runs CMD, exit code in $rc, stderr in $work/err.txt
run_cmd() {
  local name=$1; shift
  timeout -k 5 120 "$@" > "$work/out.txt" 2> "$work/err.txt"
  rc=$?
  if [ $rc -ge 124 ]; then crashes=$((crashes + 1)); fi
  echo "#    $name: exit $rc; stderr: $(head -c 300 "$work/err.txt" | tr '\n' '|')"
}
no_tmp() { [ -z "$(find "$1" -name '*.tmp*' 2> /dev/null)" ]; }
same_file() { cmp -s "$1" "$2" || { echo "#    $2 differs from the saved copy $1"; lost=$((lost + 1)); return 1; }; }
score_readable() { $py -c "import h5py, numpy as np, sys; c = h5py.File(sys.argv[1], 'r')['cost'][()]; assert np.isfinite(c).all()" "$1" 2> "$work/py_err.txt" || { echo "#    $(tail -n 1 "$work/py_err.txt")"; return 1; }; }
h5_equal() {  # datasets and attributes equal
  $py - "$1" "$2" 2> "$work/py_err.txt" <<'PY'
import sys, h5py, numpy as np
a, b = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "r")
ka, kb = [], []
a.visititems(lambda k, v: ka.append(k) if isinstance(v, h5py.Dataset) else None)
b.visititems(lambda k, v: kb.append(k) if isinstance(v, h5py.Dataset) else None)
assert ka == kb, (ka, kb)
for k in ka:
    assert np.array_equal(a[k][()], b[k][()], equal_nan=a[k].dtype.kind == "f"), k
assert sorted(a.attrs) == sorted(b.attrs), (sorted(a.attrs), sorted(b.attrs))
for k in a.attrs:
    assert np.array_equal(a.attrs[k], b.attrs[k]), k
PY
  local r=$?; [ $r = 0 ] || echo "#    h5 content differs: $(tail -n 1 "$work/py_err.txt")"; return $r
}

# ---- inputs and reference outputs (outside the tmpfs) ----------------------------------
tiny="$src_dir/tests/cli/tiny_runs.py"
$py "$tiny" dataset "$work/src.hdf5" halfcheetah 600 1
$py "$tiny" dataset "$work/tar.hdf5" halfcheetah 300 2
$py "$tiny" dataset "$work/big.hdf5" halfcheetah 6000 3
$py "$tiny" config "$work/tiny.yaml"
sc=(--target "$work/tar.hdf5" --quiet --threads 1 --next-obs stored)  # random rows, not episodes
"$bin" score --source "$work/src.hdf5" "${sc[@]}" --out "$work/ref_small.hdf5"
"$bin" score --source "$work/big.hdf5" "${sc[@]}" --out "$work/ref_big.hdf5"
tr_common=(--source "$work/src.hdf5" --target "$work/tar.hdf5" --env halfcheetah --shift kinematic --config "$work/tiny.yaml" --threads 1 --quiet)
long=(--steps 1500 --eval-every 100 --seed 5)
t0=$SECONDS
"$bin" train "${tr_common[@]}" "${long[@]}" --out "$work/ref_run" > /dev/null || { echo "FAIL - reference run"; exit 1; }
t_train=$(( SECONDS - t0 ))
strip() { cut -d, -f1-17 "$1"; }  # progress.csv without the timing columns
same_run() {  # RUN: final checkpoint, progress.csv (timings aside) and summary scores == the reference
  local r=$1 ok=0
  [ -d "$r" ] || { echo "#    no run directory $r"; return 1; }
  cmp -s "$work/ref_run/checkpoints/step-000000001500.ckpt" "$r/checkpoints/step-000000001500.ckpt" || { echo "#    final checkpoint differs or is missing"; ok=1; }
  cmp -s <(strip "$work/ref_run/progress.csv") <(strip "$r/progress.csv" 2> /dev/null) || { echo "#    progress.csv differs from the reference (first differences):"; diff <(strip "$work/ref_run/progress.csv") <(strip "$r/progress.csv" 2> /dev/null) | head -3 | cut -c1-160; ok=1; }
  $py - "$work/ref_run/summary.json" "$r/summary.json" 2> "$work/py_err.txt" <<'PY' || ok=1
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:])
for k in ["final_target_score", "best_target_score", "best_step", "final_source_score", "steps", "finished"]:
    assert a[k] == b[k], (k, a[k], b[k])
PY
  [ $ok = 0 ] || echo "#    (summary.json: $(tail -n 1 "$work/py_err.txt" 2> /dev/null))"
  return $ok
}
progress_prefix() {  # RUN: progress.csv has whole rows, each equal to the reference's row (timings aside)
  [ -f "$1/progress.csv" ] || return 0
  local n; n=$(strip "$1/progress.csv" | wc -l)
  cmp -s <(strip "$1/progress.csv") <(strip "$work/ref_run/progress.csv" | head -n "$n") \
    || { echo "#    progress.csv is not a prefix of the reference"; lost=$((lost + 1)); return 1; }
}
newest_loads() {  # RUN: the newest checkpoint is valid (eval loads it)
  ls "$1"/checkpoints/*.ckpt > /dev/null 2>&1 || return 0
  "$bin" eval --run "$1" --episodes 1 --quiet --threads 1 > /dev/null 2> "$work/eval_err.txt" \
    || { echo "#    newest checkpoint does not load: $(head -c 200 "$work/eval_err.txt")"; lost=$((lost + 1)); return 1; }
}

# ---- 1. ENOSPC: score ------------------------------------------------------------------
# A valid previous score file at --out; the new (bigger) one does not fit.
for free in 0 4096 16384 40000; do
  fs_mount 256k
  cp "$work/ref_small.hdf5" "$mnt/scores.hdf5"; cp "$work/ref_small.hdf5" "$work/prev.hdf5"
  fill_to $free
  run_cmd "score, $free bytes free" "$bin" score --source "$work/big.hdf5" "${sc[@]}" --out "$mnt/scores.hdf5"
  fcheck "ENOSPC score ($free B free): exit 1" test $rc = 1
  fcheck "ENOSPC score ($free B free): strerror on stderr" grep -q "No space left on device" "$work/err.txt"
  fcheck "ENOSPC score ($free B free): no 'cannot open ... as HDF5'" bash -c "! grep -q 'as HDF5' '$work/err.txt'"
  fcheck "ENOSPC score ($free B free): no 'wrote' claim" bash -c "! grep -q 'wrote' '$work/err.txt'"
  fcheck "ENOSPC score ($free B free): previous score file byte-identical" same_file "$work/prev.hdf5" "$mnt/scores.hdf5"
  fcheck "ENOSPC score ($free B free): previous score file readable" score_readable "$mnt/scores.hdf5"
  fcheck "ENOSPC score ($free B free): no tmp files" no_tmp "$mnt"
  fs_umount
done

# ---- 2. ENOSPC: collect ----------------------------------------------------------------
col=(--env hopper --recipe random --threads 1 --seed 3 --quiet)
"$bin" collect "${col[@]}" --size 400 --out "$work/prev_ds.hdf5" --work "$work/cw" > /dev/null
for free in 0 8192 65536; do
  fs_mount 512k
  cp "$work/prev_ds.hdf5" "$mnt/data.hdf5"
  fill_to $free
  run_cmd "collect, $free bytes free" "$bin" collect "${col[@]}" --size 3000 --out "$mnt/data.hdf5" --work "$work/cw"
  fcheck "ENOSPC collect ($free B free): exit 1" test $rc = 1
  fcheck "ENOSPC collect ($free B free): strerror on stderr" grep -q "No space left on device" "$work/err.txt"
  fcheck "ENOSPC collect ($free B free): previous dataset byte-identical" same_file "$work/prev_ds.hdf5" "$mnt/data.hdf5"
  fcheck "ENOSPC collect ($free B free): no tmp files" no_tmp "$mnt"
  fs_umount
done

# ---- 3. ENOSPC: train --------------------------------------------------------------------
# 3a. full at the start: nothing is published (no run directory, no temp directory); at a few
# KB free (config.yaml fits, scores/checkpoint do not) the run directory is absent or a valid
# run that, with space freed, resumes to the reference result.
for free in 0 2048 8192 24576; do
  fs_mount 1m
  fill_to $free
  run_cmd "train start, $free bytes free" "$bin" train "${tr_common[@]}" "${long[@]}" --out "$mnt/run"
  fcheck "ENOSPC train start ($free B free): exit 1" test $rc = 1
  fcheck "ENOSPC train start ($free B free): strerror on stderr" grep -q "No space left on device" "$work/err.txt"
  fcheck "ENOSPC train start ($free B free): no temp files or directories" no_tmp "$mnt"
  if [ $free = 0 ]; then
    fcheck "ENOSPC train start (0 B free): no run directory" test ! -e "$mnt/run"
  elif [ -e "$mnt/run" ]; then
    rm -f "$mnt/.filler"
    run_cmd "resume after freeing space" "$bin" train "${tr_common[@]}" "${long[@]}" --out "$mnt/run" --resume
    fcheck "ENOSPC train start ($free B free): the published run resumes (exit 0)" test $rc = 0
    fcheck "ENOSPC train start ($free B free): ... bit-identical to the uninterrupted run" same_run "$mnt/run"
  else
    echo "#    ($free B free: the setup failed before publishing the run directory)"
  fi
  fs_umount
done
# 3b. the disk fills up while the run checkpoints and logs: a filler grows once the run has
# reached a (random) checkpoint; exit 1 with the cause; the kept checkpoint and progress.csv
# intact; --resume after freeing space ends bit-identical to the uninterrupted run.
filled_mid_run=0
for rep in 1 2 3; do
  at=$(( (RANDOM % 8 + 1) * 100 ))
  fs_mount 4m
  "$bin" train "${tr_common[@]}" "${long[@]}" --out "$mnt/run" > /dev/null 2> "$work/err.txt" &
  bgpid=$!
  # until the newest checkpoint has passed step $at (a file of that exact step can be pruned
  # between two polls: only two are kept)
  for _ in $(seq 1 1200); do
    newest=$(ls "$mnt/run/checkpoints" 2> /dev/null | sort | tail -1)
    [ -n "$newest" ] && [ $((10#${newest:5:12})) -ge $at ] && break
    kill -0 $bgpid 2> /dev/null || break
    sleep 0.02
  done
  kill -STOP $bgpid 2> /dev/null  # paused while the disk fills: the run cannot end first
  fill_to 0
  kill -CONT $bgpid 2> /dev/null
  wait $bgpid; rc=$?; bgpid=
  echo "#    disk filled after step $at: exit $rc; stderr: $(head -c 300 "$work/err.txt" | tr '\n' '|')"
  [ $rc -ge 124 ] && crashes=$((crashes + 1))
  if [ $rc = 0 ]; then
    echo "#    (the run finished before the disk was full; rep $rep tests nothing)"
  else
    filled_mid_run=$((filled_mid_run + 1))
    fcheck "ENOSPC during train (full after step $at): exit 1" test $rc = 1
    fcheck "ENOSPC during train (full after step $at): strerror on stderr" grep -q "No space left on device" "$work/err.txt"
    fcheck "ENOSPC during train (full after step $at): progress.csv intact" progress_prefix "$mnt/run"
    rm -f "$mnt/.filler"
    fcheck "ENOSPC during train (full after step $at): newest checkpoint loads" newest_loads "$mnt/run"
    fcheck "ENOSPC during train (full after step $at): summary.json parses" $py -c "import json, sys; json.load(open(sys.argv[1]))" "$mnt/run/summary.json"
    run_cmd "resume after freeing space" "$bin" train "${tr_common[@]}" "${long[@]}" --out "$mnt/run" --resume
    fcheck "ENOSPC during train (full after step $at): resume exit 0" test $rc = 0
    fcheck "ENOSPC during train (full after step $at): resumed run bit-identical" same_run "$mnt/run"
    fcheck "ENOSPC during train (full after step $at): no tmp files" no_tmp "$mnt"
  fi
  fs_umount
done
fcheck "ENOSPC during train: the disk filled mid-run in at least one of the 3 reps ($filled_mid_run)" test $filled_mid_run -ge 1

# ---- 4. read-only disk -------------------------------------------------------------------
fs_mount 8m
cp "$work/ref_small.hdf5" "$mnt/scores.hdf5"
cp "$work/prev_ds.hdf5" "$mnt/data.hdf5"
"$bin" train "${tr_common[@]}" --steps 60 --eval-every 20 --seed 5 --out "$mnt/run_unfinished" > /dev/null
rm "$mnt/run_unfinished/checkpoints/step-000000000060.ckpt"; sed -i '$d' "$mnt/run_unfinished/progress.csv"
sed -i 's/"finished": true/"finished": false/' "$mnt/run_unfinished/summary.json"
(cd "$mnt" && find . -type f -print0 | sort -z | xargs -0 sha256sum) > "$work/ro_before.txt"
mount -o remount,ro "$mnt"
run_cmd "score on a read-only disk" "$bin" score --source "$work/src.hdf5" "${sc[@]}" --out "$mnt/scores.hdf5"
fcheck "EROFS score: exit 1" test $rc = 1
fcheck "EROFS score: strerror on stderr" grep -q "Read-only file system" "$work/err.txt"
run_cmd "score to a new file on a read-only disk" "$bin" score --source "$work/src.hdf5" "${sc[@]}" --out "$mnt/new.hdf5"
fcheck "EROFS score (new file): exit 1 with strerror" bash -c "test $rc = 1 && grep -q 'Read-only file system' '$work/err.txt'"
run_cmd "collect on a read-only disk" "$bin" collect "${col[@]}" --size 300 --out "$mnt/data.hdf5" --work "$work/cw"
fcheck "EROFS collect: exit 1 with strerror" bash -c "test $rc = 1 && grep -q 'Read-only file system' '$work/err.txt'"
run_cmd "train (new run) on a read-only disk" "$bin" train "${tr_common[@]}" --out "$mnt/run_new"
fcheck "EROFS train new run: exit 1 with strerror" bash -c "test $rc = 1 && grep -q 'Read-only file system' '$work/err.txt'"
run_cmd "train --resume on a read-only disk" "$bin" train --out "$mnt/run_unfinished" --resume --quiet --threads 1
fcheck "EROFS train --resume: exit 1 with strerror" bash -c "test $rc = 1 && grep -q 'Read-only file system' '$work/err.txt'"
fcheck "EROFS: every file on the read-only disk unchanged" cmp -s "$work/ro_before.txt" <(cd "$mnt" && find . -type f -print0 | sort -z | xargs -0 sha256sum)
fs_umount

# ---- 5. kill -9 at random points ----------------------------------------------------------
# 5a. score: the previous file intact or the complete new one; a later run leaves no stale tmp.
t0=$(date +%s%N); "$bin" score --source "$work/big.hdf5" "${sc[@]}" --out "$work/t.hdf5"; t_score_ms=$(( ($(date +%s%N) - t0) / 1000000 ))
mkdir -p "$work/k"
for rep in 1 2 3 4; do
  cp "$work/ref_small.hdf5" "$work/k/scores.hdf5"
  delay_ms=$(( RANDOM % (t_score_ms + 50) ))
  "$bin" score --source "$work/big.hdf5" "${sc[@]}" --out "$work/k/scores.hdf5" 2> /dev/null &
  bgpid=$!
  sleep "$(printf '%d.%03d' $((delay_ms / 1000)) $((delay_ms % 1000)))"
  kill -9 $bgpid 2> /dev/null; wait $bgpid 2> /dev/null; bgpid=
  # HDF5 stores object times: a new file equals the reference in content, not in bytes
  if cmp -s "$work/ref_small.hdf5" "$work/k/scores.hdf5"; then
    fcheck "kill -9 score after ${delay_ms} ms: --out is the previous file" true
  else
    fcheck "kill -9 score after ${delay_ms} ms: a replaced --out is the complete new file" h5_equal "$work/ref_big.hdf5" "$work/k/scores.hdf5"
  fi
  # the kill rarely lands inside the short write: a stale temp file of a dead PID (above
  # pid_max) stands for the one a kill during the write leaves
  : > "$work/k/scores.hdf5.tmp.4194999"
  run_cmd "score after the kill" "$bin" score --source "$work/big.hdf5" "${sc[@]}" --out "$work/k/scores.hdf5"
  fcheck "kill -9 score (rep $rep): the next run exits 0" test $rc = 0
  fcheck "kill -9 score (rep $rep): ... with the reference result" h5_equal "$work/ref_big.hdf5" "$work/k/scores.hdf5"
  fcheck "kill -9 score (rep $rep): stale tmp files of dead processes removed" no_tmp "$work/k"
  rm -f "$work"/k/*.tmp.*
done
# 5b. collect (SAC): kill -9 at random points; the previous output intact; the resumed
# collect (same --work) gives the uninterrupted run's dataset.
sac=(--env hopper --recipe medium --size 600 --sac-steps 3000 --sac-hidden 32 --threads 1 --seed 4 --quiet)
t0=$(date +%s%N); "$bin" collect "${sac[@]}" --out "$work/ref_sac.hdf5" --work "$work/sw_ref" > /dev/null; t_col_ms=$(( ($(date +%s%N) - t0) / 1000000 ))
for rep in 1 2 3; do
  rm -rf "$work/sw"; cp "$work/prev_ds.hdf5" "$work/k/data.hdf5"
  delay_ms=$(( RANDOM % (t_col_ms + 1) ))
  "$bin" collect "${sac[@]}" --out "$work/k/data.hdf5" --work "$work/sw" > /dev/null 2>&1 &
  bgpid=$!
  sleep "$(printf '%d.%03d' $((delay_ms / 1000)) $((delay_ms % 1000)))"
  kill -9 $bgpid 2> /dev/null; wait $bgpid 2> /dev/null; bgpid=
  if cmp -s "$work/prev_ds.hdf5" "$work/k/data.hdf5"; then
    fcheck "kill -9 collect after ${delay_ms} ms: the previous output intact" true
  else
    fcheck "kill -9 collect after ${delay_ms} ms: a replaced output is the complete new dataset" h5_equal "$work/ref_sac.hdf5" "$work/k/data.hdf5"
  fi
  run_cmd "collect resumed" "$bin" collect "${sac[@]}" --out "$work/k/data.hdf5" --work "$work/sw"
  fcheck "kill -9 collect (rep $rep): resumed collect exit 0" test $rc = 0
  fcheck "kill -9 collect (rep $rep): resumed dataset == uninterrupted dataset" h5_equal "$work/ref_sac.hdf5" "$work/k/data.hdf5"
  fcheck "kill -9 collect (rep $rep): no tmp files" no_tmp "$work/k"
done
# 5c. train: kill -9 at random points (also during the start), --resume, bit-identical.
t_train_ms=$(( t_train * 1000 + 500 ))
for rep in 1 2 3 4; do
  rm -rf "$work/k/run"
  delay_ms=$(( RANDOM % t_train_ms ))
  "$bin" train "${tr_common[@]}" "${long[@]}" --out "$work/k/run" > /dev/null 2>&1 &
  bgpid=$!
  sleep "$(printf '%d.%03d' $((delay_ms / 1000)) $((delay_ms % 1000)))"
  kill -9 $bgpid 2> /dev/null; wait $bgpid 2> /dev/null; bgpid=
  fcheck "kill -9 train after ${delay_ms} ms: progress.csv intact" progress_prefix "$work/k/run"
  run_cmd "train resumed" "$bin" train "${tr_common[@]}" "${long[@]}" --out "$work/k/run" --resume
  fcheck "kill -9 train after ${delay_ms} ms: resume exit 0" test $rc = 0
  fcheck "kill -9 train after ${delay_ms} ms: resumed run bit-identical" same_run "$work/k/run"
  fcheck "kill -9 train after ${delay_ms} ms: no tmp files" no_tmp "$work/k"
done

# ---- 6. two processes on one run (issue 13.6) -----------------------------------------------
rm -rf "$work/k/run"
"$bin" train "${tr_common[@]}" "${long[@]}" --out "$work/k/run" > /dev/null 2>&1 &
bgpid=$!; holder=$bgpid
for _ in $(seq 1 600); do [ -f "$work/k/run/checkpoints/step-000000000100.ckpt" ] && break; sleep 0.02; done
kill -STOP $holder  # paused (its lock held) so it cannot finish before the second one starts
fcheck "concurrent --resume: the first run is still running" kill -0 $holder
run_cmd "second train --resume of a running run" "$bin" train "${tr_common[@]}" "${long[@]}" --out "$work/k/run" --resume
kill -CONT $holder
fcheck "concurrent --resume: the second process exits 1" test $rc = 1
fcheck "concurrent --resume: ... naming the holder PID $holder" grep -q "$holder" "$work/err.txt"
wait $bgpid; rc1=$?; bgpid=
fcheck "concurrent --resume: the first run finishes (exit 0)" test $rc1 = 0
fcheck "concurrent --resume: its result is the uninterrupted one" same_run "$work/k/run"

echo
echo "fault tests: $(( SECONDS - t_begin )) s; checks $n_cases, passed $n_ok, crashes/hangs $crashes, data lost $lost, failed $(( n_cases - n_ok ))"
if [ ${#failed[@]} -gt 0 ]; then echo "failed checks:"; printf '  %s\n' "${failed[@]}"; fi
exit $fail

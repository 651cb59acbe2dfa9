#!/usr/bin/env bash
# `otdf sweep --slurm` against a real Slurm: a single-node cluster on localhost started by this
# test (tests/cli/slurm_cluster.sh: munged, slurmctld, slurmd as root, all state in $work),
# a 3-cell plan submitted as a job array; one task is sent USR1 as Slurm's --signal would
# before the time limit (train checkpoints, the task requeues itself and resumes), another is
# requeued by Slurm as in a preemption (SIGTERM: train checkpoints, Slurm requeues). Every cell
# must end bit-identical to `otdf sweep --local` of the same plan. The daemons are stopped on
# exit. Skips (with the reason) without root or the slurm-wlm / munge packages, or when the
# daemons cannot run here (the failing daemon's log lines are printed).
set -uo pipefail
bin=${OTDF_BIN:?}/otdf
src_dir=${OTDF_SOURCE_DIR:?}
py=/usr/bin/python3
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
skip_without_command train  # sweep cells are train runs
if [ "$(id -u)" != 0 ]; then echo "SKIP: the test cluster's daemons run as root (SlurmUser=root)"; exit 77; fi
for tool in munged mungekey slurmctld slurmd sbatch squeue scontrol sinfo; do
  command -v "$tool" > /dev/null || { echo "SKIP: $tool not found (Debian packages slurm-wlm, munge)"; exit 77; }
done
source "$(dirname "${BASH_SOURCE[0]}")/slurm_cluster.sh"
trap 'slurm_stop; rm -rf "$work"' EXIT
trap 'exit 143' TERM INT  # through the EXIT trap
source "$(dirname "${BASH_SOURCE[0]}")/sweep_lib.sh"
t0=$SECONDS
if ! slurm_start "$work/cluster"; then echo "SKIP: cannot run a Slurm cluster here: $slurm_error"; exit 77; fi
echo "     (cluster up in $((SECONDS - t0)) s)"

plan() {  # plan OUT: 3 cells; seed 1 long enough to be signalled while it runs
  printf '%s\n' "out: $1" "config: tiny.yaml" "steps: 6000" "train: {eval_freq: 3000}" "seeds: [0, 1, 2]" "tasks:" "$task" > "$work/$1.yaml"
}
plan slurm && plan local
expect_exit 0 "the local reference sweep" "$bin" sweep "$work/local.yaml" -j 2
expect_exit 0 "otdf sweep --slurm submits" "$bin" sweep "$work/slurm.yaml" --slurm
job=$(cat "$work/out.txt")
check "... and prints the job id ($job)" grep -qE '^[0-9]+$' "$work/out.txt"
cells=$(sed -n 's/^cells=(\(.*\))$/\1/p' "$work/slurm/.sweep/job.sh")

# Once the training loops of tasks 0 and 1 run (their step-0 summaries exist): USR1 to task 1's
# batch shell, as --signal does before the time limit, and a requeue of task 0, which Slurm
# carries out with SIGTERM as it does for a preemption.
run0="$work/slurm/halfcheetah-kinematic_otdf_s0" run1="$work/slurm/halfcheetah-kinematic_otdf_s1"
for _ in $(seq 1 300); do [ -f "$run0/summary.json" ] && [ -f "$run1/summary.json" ] && break; sleep 0.1; done
scancel --signal=USR1 --batch "${job}_1"
scontrol requeue "${job}_0"
# A requeued task waits for a begin time Slurm sets minutes ahead; the test moves it to now,
# once per task, 2 s after the task shows up waiting. Not at once: slurmd refuses a job whose
# credential is from the same second as the revocation of its previous run ("Job credential
# revoked"), and the task then ends failed instead of running again (seen once in CI). A start
# time in the future instead would wait for the scheduler's next periodic pass (a minute).
declare -A waiting_since=()
declare -A moved=()
for _ in $(seq 1 600); do
  left=$(squeue -h -j "$job" -o "%i %r" 2> /dev/null)
  [ -z "$left" ] && break
  for id in $(echo "$left" | awk '$2 == "BeginTime" { print $1 }'); do
    [ -n "${moved[$id]:-}" ] && continue
    : "${waiting_since[$id]:=$SECONDS}"
    if [ $((SECONDS - waiting_since[$id])) -ge 2 ]; then scontrol update JobId="$id" StartTime=now && moved[$id]=1; fi
  done
  sleep 0.2
done
check "the job array left the queue" test -z "$(squeue -h -j "$job" 2> /dev/null)"
log0="$work/slurm/.sweep/logs/halfcheetah-kinematic_otdf_s0.log"
check "task 0 got TERM (requeue)" grep -q "TERM: stopping otdf train" "$log0"
check "... train checkpointed between evaluations" grep -q "stopped by SIGTERM at step" "$log0"
check "... and Slurm ran it again (restart 1)" grep -q "(restart 1)" "$log0"
check "task 1 got USR1 and requeued itself" grep -q "USR1: stopping otdf train" "$work/slurm/.sweep/logs/halfcheetah-kinematic_otdf_s1.log"
check "... after train checkpointed between evaluations" grep -q "stopped by SIGTERM at step" "$work/slurm/.sweep/logs/halfcheetah-kinematic_otdf_s1.log"
check "... and ran again (restart 1)" grep -q "(restart 1)" "$work/slurm/.sweep/logs/halfcheetah-kinematic_otdf_s1.log"
for c in $cells; do
  check "cell $c finished under Slurm" grep -q '"finished": true' "$work/slurm/$c/summary.json"
  check "... bit-identical to --local" same_run "$work/local/$c" "$work/slurm/$c"
done
expect_exit 0 "--status after the job" "$bin" sweep "$work/slurm.yaml" --status
check "... 3 finished" grep -q "3 cells: 3 finished" "$work/out.txt"
echo "     (total $((SECONDS - t0)) s)"
if [ "$fail" != 0 ]; then  # what Slurm and the tasks said, before the EXIT trap removes $work
  for f in "$work"/slurm/.sweep/logs/*; do echo "---- $f"; tail -n 40 "$f"; done
  echo "---- slurmctld log"; tail -n 60 "$work/cluster/slurmctld.log" 2> /dev/null
fi
exit $fail

#!/usr/bin/env bash
# `otdf sweep` without a cluster: plan errors (exit 2, naming the file and key), --local -j 2
# on a 2 x 2 grid (cells are ordinary runs, identical to `otdf train` with the same settings),
# skip of finished cells, a failing cell (exit 1), SIGINT (Ctrl-C) mid-run and resume bit-identical to
# an uninterrupted run, --status / --finished / otdf plot, and the Slurm job script: its
# #SBATCH lines, and run by hand as an array task (with a stand-in scontrol) including USR1:
# checkpoint, requeue, resume, same result. tests/cli/test_sweep_slurm.sh submits to a real Slurm.
set -uo pipefail
bin=${OTDF_BIN:?}/otdf
src_dir=${OTDF_SOURCE_DIR:?}
py=/usr/bin/python3
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
skip_without_command train  # sweep cells are train runs
source "$(dirname "${BASH_SOURCE[0]}")/sweep_lib.sh"

# 1. bad plans: exit 2, the message names the plan file and the key
plan_with() {  # plan_with FILE EXTRA-YAML...: a valid plan plus/minus lines
  { echo "out: runs"; echo "config: tiny.yaml"; echo "seeds: [0, 1]"
    echo "tasks:"; echo "  - {robot: halfcheetah, shift: kinematic, source: src.hdf5, target: tar.hdf5}"
    printf '%s\n' "${@:2}"; } > "$1"
}
names() { grep -q "bad.yaml" "$work/err.txt" && grep -qF -- "$1" "$work/err.txt"; }
bad_plan() {  # bad_plan NAME EXPECTED-TEXT YAML-LINES...
  local name=$1 text=$2; shift 2
  printf '%s\n' "$@" > "$work/bad.yaml"
  expect_exit 2 "bad plan: $name" "$bin" sweep "$work/bad.yaml" --status
  check "... names the file and $text" names "$text"
}
bad_plan "unknown top-level key" "'outdir'" "outdir: runs" "seeds: [0]" "tasks:" "$task"
bad_plan "no out" "'out'" "seeds: [0]" "tasks:" "$task"
bad_plan "no tasks" "'tasks'" "out: runs" "seeds: [0]"
bad_plan "no seeds" "'seeds'" "out: runs" "tasks:" "$task"
bad_plan "seeds not a list" "'seeds'" "out: runs" "seeds: 3" "tasks:" "$task"
bad_plan "a seed twice" "seed 1 twice" "out: runs" "seeds: [1, 1]" "tasks:" "$task"
bad_plan "unknown train key in a task" "tasks[0]: unknown key 'lr'" "out: runs" "seeds: [0]" "tasks:" \
  "  - {robot: halfcheetah, shift: kinematic, target: tar.hdf5, lr: 1}"
bad_plan "bad robot" "'robot' must be one of" "out: runs" "seeds: [0]" "tasks:" "  - {robot: cheetah, shift: kinematic, source: s, target: t}"
bad_plan "missing target" "'target' is required" "out: runs" "seeds: [0]" "tasks:" "  - {robot: hopper, shift: morph, source: s}"
bad_plan "bad value in methods" "methods[1]: key 'proportion' must be a number" "out: runs" "seeds: [0]" "tasks:" "$task" \
  "methods:" "  - {algo: otdf}" "  - {name: half, proportion: half}"
bad_plan "two methods of one name" "name 'otdf' is used by an earlier entry" "out: runs" "seeds: [0]" "tasks:" "$task" \
  "methods:" "  - {algo: otdf}" "  - {algo: otdf, proportion: 0.5}"
bad_plan "a path in a name" "key 'name' must be" "out: runs" "seeds: [0]" "tasks:" "  - {name: a/b, robot: hopper, shift: morph, target: t}"
bad_plan "seed per entry" "'seed' is set by the plan's 'seeds'" "out: runs" "seeds: [0]" "tasks:" "$task" "methods:" "  - {seed: 3}"
bad_plan "unknown slurm key" "unknown key 'queue'" "out: runs" "seeds: [0]" "tasks:" "$task" "slurm: {queue: x}"
bad_plan "shell text in a slurm value" "'partition' must be" "out: runs" "seeds: [0]" "tasks:" "$task" 'slurm: {partition: "a$(reboot)"}'
bad_plan "not YAML" "not valid YAML" "out: [runs"
bad_plan "a top-level key twice" "key 'seeds' is given more than once" "out: runs" "seeds: [0]" "tasks:" "$task" "seeds: [0, 1, 2]"
bad_plan "a key twice in a task" "tasks[0]: key 'robot' is given more than once" "out: runs" "seeds: [0]" "tasks:" \
  "  - {robot: halfcheetah, robot: hopper, shift: kinematic, target: tar.hdf5}"
bad_plan "a key twice in slurm" "slurm: key 'time' is given more than once" "out: runs" "seeds: [0]" "tasks:" "$task" \
  'slurm: {time: "01:00:00", time: "02:00:00"}'
bad_plan "the checkpoint signal at the start" "'signal_seconds' (300) must be less than the time limit '00:05:00' (300 s)" \
  "out: runs" "seeds: [0]" "tasks:" "$task" 'slurm: {time: "00:05:00"}'
bad_plan "not a Slurm time" "'time' must be a Slurm time limit" "out: runs" "seeds: [0]" "tasks:" "$task" 'slurm: {time: "1:2:3:4"}'
printf '%s\n' "out: runs" "seeds: [0]" "tasks:" "$task" 'slurm: {time: "1-0", signal_seconds: 600}' > "$work/days.yaml"
expect_exit 0 "a time limit of D-H with signal_seconds below it" "$bin" sweep "$work/days.yaml" --status
plan_with "$work/nodata.yaml" && sed -i 's/tar.hdf5/missing.hdf5/' "$work/nodata.yaml"
expect_exit 2 "a missing data file is found before anything runs" "$bin" sweep "$work/nodata.yaml" --local
check "... naming the cell and key" grep -q "cell 'halfcheetah-kinematic_otdf_s0': key 'target'" "$work/err.txt"
check "... and nothing was started" test ! -e "$work/runs"
expect_exit 2 "a missing plan" "$bin" sweep "$work/none.yaml"
expect_exit 2 "--dry-run without --slurm" "$bin" sweep "$work/nodata.yaml" --dry-run
expect_exit 2 "two modes" "$bin" sweep "$work/nodata.yaml" --status --slurm

# 2. --local -j 2 on task x {otdf, iql-star} x seeds {0, 1}
plan_with "$work/plan.yaml" "methods:" "  - {algo: otdf}" "  - {algo: iql-star}" "slurm: {partition: debug, time: \"01:00:00\", max_parallel: 2}"
expect_exit 0 "--status before the sweep" "$bin" sweep "$work/plan.yaml" --status
check "... every cell pending" grep -q "4 cells: 0 finished, 0 partial (running or interrupted), 4 pending" "$work/out.txt"
# the job script of a fresh sweep, before anything ran (section 5 runs it)
expect_exit 0 "--slurm --dry-run writes the job script" "$bin" sweep "$work/plan.yaml" --slurm --dry-run
cp "$work/runs/.sweep/job.sh" "$work/job.sh"
t0=$(date +%s%N)
expect_exit 0 "sweep --local -j 2" "$bin" sweep "$work/plan.yaml" --local -j 2
echo "     (4 cells in $(( ($(date +%s%N) - t0) / 1000000 )) ms)"
cells="halfcheetah-kinematic_otdf_s0 halfcheetah-kinematic_otdf_s1 halfcheetah-kinematic_iql-star_s0 halfcheetah-kinematic_iql-star_s1"
for c in $cells; do check "cell $c is a finished run" grep -q '"finished": true' "$work/runs/$c/summary.json"; done
check "one log per cell" test "$(ls "$work/runs/.sweep/logs" | grep -c '\.log$')" = 4
expect_exit 0 "otdf train with the same settings" "$bin" train --source "$work/src.hdf5" --target "$work/tar.hdf5" --env halfcheetah \
  --shift kinematic --config "$work/tiny.yaml" --threads 1 --seed 1 --quiet --out "$work/direct"
check "a cell is the run otdf train makes (config.yaml)" cmp -s "$work/direct/config.yaml" "$work/runs/halfcheetah-kinematic_otdf_s1/config.yaml"
check "... (checkpoint and progress.csv)" same_run "$work/direct" "$work/runs/halfcheetah-kinematic_otdf_s1"
check "seeds differ" bash -c "! cmp -s '$work/runs/halfcheetah-kinematic_otdf_s0/checkpoints/step-000000000060.ckpt' '$work/runs/halfcheetah-kinematic_otdf_s1/checkpoints/step-000000000060.ckpt'"
check "methods differ (iql-star keeps every source sample)" grep -q "^proportion: 1$" "$work/runs/halfcheetah-kinematic_iql-star_s0/config.yaml"
expect_exit 0 "a second sweep skips the finished cells" "$bin" sweep "$work/plan.yaml" -j 2
check "... running none" grep -q "0 of 4 cells to run (4 finished)" "$work/out.txt"
expect_exit 0 "--slurm of a finished sweep submits nothing" "$bin" sweep "$work/plan.yaml" --slurm
check "... saying so" grep -q "nothing to submit" "$work/out.txt"

# 3. status, finished, plot
expect_exit 0 "--status" "$bin" sweep "$work/plan.yaml" --status
check "... every cell finished at 60 / 60" bash -c "[ \$(grep -c 'finished *60 / 60' '$work/out.txt') = 4 ]"
expect_exit 0 "--finished" "$bin" sweep "$work/plan.yaml" --finished
check "... lists the 4 run directories" bash -c "[ \$(grep -c '^$work/runs/halfcheetah-kinematic_' '$work/out.txt') = 4 ]"
mapfile -t finished < "$work/out.txt"
expect_exit 0 "otdf plot of the finished cells" "$bin" plot "${finished[@]}" --out "$work/curves.svg" --table "$work/final.md"
check "... one row per method, over seeds 0 and 1" bash -c "[ \$(grep -c '| 2 (0,1) |' '$work/final.md') = 2 ]"

# 3b. the plan edited after its cells ran: those runs are not the cells' any more
sed 's/  - {algo: otdf}/  - {algo: otdf, proportion: 0.5}/' "$work/plan.yaml" > "$work/edited.yaml"
expect_exit 0 "--status of an edited plan" "$bin" sweep "$work/edited.yaml" --status
check "... the changed cells differ, naming the key" bash -c "[ \$(grep -c \"differs .*differs from the plan in 'proportion'\" '$work/out.txt') = 2 ]"
check "... the others are finished" grep -q "4 cells: 2 finished, .* 2 differing from the plan" "$work/out.txt"
expect_exit 0 "--finished of an edited plan" "$bin" sweep "$work/edited.yaml" --finished
check "... lists only the unchanged cells" bash -c "[ \$(grep -c iql-star '$work/out.txt') = 2 ] && ! grep -q _otdf_ '$work/out.txt'"
expect_exit 2 "--local of an edited plan" "$bin" sweep "$work/edited.yaml" --local
check "... refuses, naming the cell and the key" grep -q "cell 'halfcheetah-kinematic_otdf_s0': the run in .* other settings: .*'proportion'" "$work/err.txt"
check "... and the runs are untouched" same_run "$work/direct" "$work/runs/halfcheetah-kinematic_otdf_s1"
expect_exit 2 "--slurm of an edited plan" "$bin" sweep "$work/edited.yaml" --slurm --dry-run
sed 's/^config: tiny.yaml/config: tiny.yaml\ntrain: {threads: 0}/; s/^out: runs/out: allcores/' "$work/plan.yaml" > "$work/allcores.yaml"
expect_exit 2 "--slurm with threads 0" "$bin" sweep "$work/allcores.yaml" --slurm --dry-run
check "... asks for a number" grep -q "threads 0 (all cores) would make --cpus-per-task" "$work/err.txt"

# 4. a failing cell: exit 1, named; the other cells still run
printf '%s\n' "out: failruns" "config: tiny.yaml" "seeds: [0]" "methods: [{algo: iql}]" "tasks:" \
  "  - {robot: halfcheetah, shift: kinematic, target: tar.hdf5}" \
  "  - {name: wrong-robot, robot: hopper, shift: morph, target: tar.hdf5}" > "$work/fail.yaml"
expect_exit 1 "a sweep with a failing cell exits 1" "$bin" sweep "$work/fail.yaml" -j 2
check "... names the cell and the reason" grep -q "wrong-robot_iql_s0: FAILED (exit 1.*robot 'hopper'" "$work/out.txt"
check "... and the other cell finished" grep -q '"finished": true' "$work/failruns/halfcheetah-kinematic_iql_s0/summary.json"

# The training loop has begun (its stop-signal handler is set) once the step-0 summary exists.
wait_training() { for _ in $(seq 1 600); do [ -f "$1/summary.json" ] && break; sleep 0.05; done; sleep 0.05; }
mid_checkpoint() { ls "$1/checkpoints" | tr -cd '0-9\n' | awk '$1 % 2000 { f = 1 } END { exit !f }'; }  # one not at an evaluation

# 5. SIGINT to a running sweep (passed on as SIGTERM): cells checkpoint mid-interval; the next sweep resumes them bit-identically
{ echo "out: long"; echo "config: tiny.yaml"; echo "steps: 4000"; echo "train: {eval_freq: 2000}"; echo "seeds: [7]"
  echo "tasks:"; echo "$task"; } > "$work/long.yaml"
expect_exit 0 "uninterrupted reference run" "$bin" train --config "$work/tiny.yaml" --source "$work/src.hdf5" --target "$work/tar.hdf5" \
  --env halfcheetah --shift kinematic --threads 1 --seed 7 --steps 4000 --eval-every 2000 --quiet --out "$work/long_ref"
"$bin" sweep "$work/long.yaml" > "$work/long1.txt" 2>&1 &
pid=$!
run="$work/long/halfcheetah-kinematic_otdf_s7"
wait_training "$run"
kill -INT $pid; wait $pid; rc=$?  # as Ctrl-C would; the cells are in process groups of their own
check "SIGINT stops the sweep with exit 1" test "$rc" = 1
check "... the cell saved a checkpoint between evaluations" mid_checkpoint "$run"
check "... and says how to continue" grep -q "stopped by SIGTERM at step .* continue with --resume" "$run/../.sweep/logs/halfcheetah-kinematic_otdf_s7.log"
expect_exit 0 "the next sweep resumes the cell" "$bin" sweep "$work/long.yaml"
resumed=$(grep -o "resuming .* from step [0-9]*" "$run/../.sweep/logs/halfcheetah-kinematic_otdf_s7.log" | grep -o "[0-9]*$")
check "... from the signal's checkpoint (step ${resumed:-?}, between evaluations)" test "$((${resumed:-0} % 2000))" != 0
check "... bit-identical to the uninterrupted run" same_run "$work/long_ref" "$run"

# 5b. SIGTERM before the training loop (scoring, behavior pre-training): a clean stop, the run
# directory (config, scores) kept for --resume
"$bin" train --config "$work/tiny.yaml" --source "$work/src.hdf5" --target "$work/tar.hdf5" --env halfcheetah --shift kinematic \
  --threads 1 --seed 3 --vae-steps 400000 --quiet --out "$work/early" > "$work/early.txt" 2>&1 &
pid=$!
for _ in $(seq 1 600); do [ -f "$work/early/config.yaml" ] && break; sleep 0.05; done
sleep 0.3
kill -TERM $pid; wait $pid; rc=$?
check "SIGTERM in pre-training: exit 1" test "$rc" = 1
check "... saying where it stopped" grep -q "stopped by SIGTERM during \(behavior pre-training\|data loading and scoring\); nothing new to save: continue with --resume" "$work/early.txt"
check "... the run directory is kept, with its scores" test -f "$work/early/config.yaml" -a -f "$work/early/scores.hdf5"
check "... and no checkpoint" test -z "$(ls "$work/early/checkpoints" 2> /dev/null)"

# 6. the job script: #SBATCH lines, then run by hand as array task 2 (no Slurm needed), with USR1
check "job script: array of the 4 cells, throttled" grep -q "^#SBATCH --array=0-3%2$" "$work/job.sh"
for line in "--requeue" "--signal=B:USR1@300" "--partition=debug" "--time=01:00:00" "--cpus-per-task=1" "--open-mode=append"; do
  check "job script: #SBATCH $line" grep -qxF -- "#SBATCH $line" "$work/job.sh"
done
check "job script: bash syntax" bash -n "$work/job.sh"
mkdir -p "$work/failbin" && printf '#!/bin/sh\nexit 1\n' > "$work/failbin/scontrol" && chmod +x "$work/failbin/scontrol"
stop_fn=$(sed -n '/^stop() {/,/^}/p' "$work/job.sh")
check "job script: a failed requeue fails the task" bash -c "PATH='$work/failbin':\$PATH; $stop_fn
pid=; SLURM_ARRAY_JOB_ID=9 SLURM_ARRAY_TASK_ID=0; (stop USR1) > '$work/stop.txt'; [ \$? = 1 ] && grep -q 'requeue failed' '$work/stop.txt'"
check "job script: the cells in plan order" grep -qxF "cells=($cells)" "$work/job.sh"
sed 's/^out: runs/out: named/' "$work/plan.yaml" > "$work/my plan (v2).yaml"
expect_exit 0 "--slurm --dry-run of a plan file name with spaces" "$bin" sweep "$work/my plan (v2).yaml" --slurm --dry-run
check "... a job name without them" grep -qxF "#SBATCH --job-name=otdf-sweep-my_plan__v2_" "$work/named/.sweep/job.sh"
sed "s|^out: runs|out: \"it's\"|" "$work/plan.yaml" > "$work/quote.yaml"
expect_exit 2 "--slurm with a quote in 'out'" "$bin" sweep "$work/quote.yaml" --slurm --dry-run
check "... refused, naming the key" grep -q "needs an 'out' path without spaces, quotes" "$work/err.txt"
check "... before anything is written" test ! -e "$work/it's"
plan_with "$work/nosbatch.yaml" && sed -i 's/^out: runs/out: nosbatch/' "$work/nosbatch.yaml"
expect_exit 1 "--slurm without sbatch" env PATH=/nonexistent "$bin" sweep "$work/nosbatch.yaml" --slurm
check "... says so" grep -q "cannot run 'sbatch'.*Slurm installed" "$work/err.txt"
mkdir -p "$work/fakebin"
printf '#!/bin/sh\necho "$@" >> "%s/scontrol.calls"\n' "$work" > "$work/fakebin/scontrol"
chmod +x "$work/fakebin/scontrol"
mkdir -p "$work/nockpt/c/checkpoints" "$work/withckpt/c/checkpoints" && touch "$work/withckpt/c/checkpoints/step-000000000100.ckpt"
check "job script: a second time limit without a checkpoint is not requeued" bash -c "PATH='$work/fakebin':\$PATH; $stop_fn
pid=; runs='$work/nockpt' cell=c SLURM_RESTART_COUNT=1 SLURM_ARRAY_JOB_ID=9 SLURM_ARRAY_TASK_ID=0; (stop USR1) > '$work/stop.txt'; [ \$? = 1 ] && grep -q 'not requeued' '$work/stop.txt'"
check "... the first one is" bash -c "PATH='$work/fakebin':\$PATH; $stop_fn
pid=; runs='$work/nockpt' cell=c SLURM_ARRAY_JOB_ID=9 SLURM_ARRAY_TASK_ID=7; (stop USR1) > /dev/null && grep -qx 'requeue 9_7' '$work/scontrol.calls'"
check "... and so is one with a checkpoint" bash -c "PATH='$work/fakebin':\$PATH; $stop_fn
pid=; runs='$work/withckpt' cell=c SLURM_RESTART_COUNT=3 SLURM_ARRAY_JOB_ID=9 SLURM_ARRAY_TASK_ID=8; (stop USR1) > /dev/null && grep -qx 'requeue 9_8' '$work/scontrol.calls'"
sed "s|^runs=.*|runs='$work/byhand'|; s|^sweep=.*|sweep='$work/runs/.sweep'|" "$work/job.sh" > "$work/byhand.sh"
mkdir -p "$work/byhand"
sed -i "s|^\"\$otdf\" train --resume --quiet --config \"\$sweep/cells/\$cell.yaml\"|& --steps 4000 --eval-every 2000|" "$work/byhand.sh"
# task 2 = halfcheetah-kinematic_iql-star_s0 with 4000 steps
PATH="$work/fakebin:$PATH" SLURM_ARRAY_TASK_ID=2 SLURM_ARRAY_JOB_ID=99 SLURM_JOB_ID=101 bash "$work/byhand.sh" &
pid=$!
run="$work/byhand/halfcheetah-kinematic_iql-star_s0"
wait_training "$run"
kill -USR1 $pid; wait $pid
check "USR1: the task requeues itself" grep -qx "requeue 99_2" "$work/scontrol.calls"
check "... after train saved a checkpoint" grep -q "stopped by SIGTERM" "$work/runs/.sweep/logs/halfcheetah-kinematic_iql-star_s0.log"
PATH="$work/fakebin:$PATH" SLURM_ARRAY_TASK_ID=2 SLURM_ARRAY_JOB_ID=99 SLURM_JOB_ID=101 SLURM_RESTART_COUNT=1 bash "$work/byhand.sh"
check "the requeued task finishes the cell" grep -q '"finished": true' "$run/summary.json"
expect_exit 0 "uninterrupted iql-star reference" "$bin" train --config "$work/tiny.yaml" --source "$work/src.hdf5" --target "$work/tar.hdf5" \
  --env halfcheetah --shift kinematic --threads 1 --seed 0 --algo iql-star --steps 4000 --eval-every 2000 --quiet --out "$work/star_ref"
check "... bit-identical to an uninterrupted run" same_run "$work/star_ref" "$run"
exit $fail

#!/usr/bin/env bash
# Step-by-step equivalence with the official OTDF code (issue 11): `otdf train --trace` on
# real HalfCheetah data records the first K steps (weights, batches, noise, losses, final
# weights) and tests/reference/check_official.py replays them through the official PyTorch
# OTDF (../shared/reference/official-otdf) and compares losses and parameters (float32).
# Covered: OTDF with weights and the constraint, the no-weight and reg_weight = 0 ablations,
# IQL*; a trace from step 500 of a Hopper run (Adam state carried over, terminal rows, the
# advantage clip acting); and three wrong forms that the checker must reject: per-sample actor
# weighting, the old LR horizon (max_step = run length) and another advantage clip.
set -uo pipefail
source "$(dirname "$0")/lib.sh"
bin=${OTDF_BIN:?}/otdf
shared=${OTDF_SHARED:-${OTDF_SHARED_DEFAULT:-}}
official=$shared/reference/official-otdf
data=$shared/data/otdf-target
py=/usr/bin/python3
checker=$(dirname "$0")/../reference/check_official.py
skip_without_command train
for f in "$official/algo/OTDF.py" "$data/halfcheetah_kinematic_medium.hdf5" "$data/halfcheetah_morph_medium.hdf5" \
  "$data/hopper_morph_medium.hdf5" "$data/hopper_gravity_0.5_medium.hdf5"; do
  [ -f "$f" ] || { echo "SKIP: '$f' not found (official OTDF code and target data under OTDF_SHARED='$shared')"; exit 77; }
done
if ! $py -c "import torch, h5py, yaml" 2> /dev/null; then
  echo "FAIL - /usr/bin/python3 lacks torch, h5py or yaml (scripts/install-deps.sh installs python3-torch)"; exit 1
fi

K=20
target=$data/halfcheetah_kinematic_medium.hdf5
source_file=$data/halfcheetah_morph_medium.hdf5  # real data of other dynamics as the source
printf 'eval_horizon: 20\n' > "$work/short_eval.yaml"  # evaluation does not enter the trace
trace() {  # trace NAME CONFIG [train flags...]: a K-step run with its trace in $work/NAME.hdf5
  local name=$1 config=$2; shift 2
  "$bin" train --source "$source_file" --target "$target" --env halfcheetah --shift kinematic \
    --out "$work/run-$name" --steps "$K" --eval-every "$K" --eval-episodes 1 --vae-steps 50 --seed 3 \
    --threads 1 --quiet --config "$config" --trace "$work/$name.hdf5" --trace-steps "$K" "$@" \
    > "$work/train-$name.txt" 2>&1
}
# Mid-run: Hopper, target = the real gravity-medium data (7 terminal rows) with rewards x 100, so
# that by step 500 the critics' values are large enough for exp(3 A) to pass the clip at 100
# (in 20 steps of real-reward runs it never does: 0 of 4600 at step 3000). Seed 1 samples 7
# terminal target rows in these 20 batches; --expect-terminals / --expect-clip fail otherwise.
S=500
hopper_target=$work/hopper_gravity_medium_r100.hdf5
$py - "$data/hopper_gravity_0.5_medium.hdf5" "$hopper_target" <<'EOF'
import sys, h5py
with h5py.File(sys.argv[1], "r") as a, h5py.File(sys.argv[2], "w") as b:
    for k in a:
        if isinstance(a[k], h5py.Dataset):
            b[k] = a[k][()] * 100 if k == "rewards" else a[k][()]
        else:
            a.copy(k, b)
EOF
trace_from() {  # trace_from NAME CONFIG: steps S+1..S+K of the Hopper run in $work/NAME.hdf5
  local name=$1 config=$2
  "$bin" train --source "$data/hopper_morph_medium.hdf5" --target "$hopper_target" --env hopper --shift gravity \
    --out "$work/run-$name" --steps $((S + K)) --eval-every $((S + K)) --eval-episodes 1 --vae-steps 50 --seed 1 \
    --threads 1 --quiet --config "$config" --algo otdf --trace "$work/$name.hdf5" --trace-steps "$K" --trace-from "$S" \
    > "$work/train-$name.txt" 2>&1
}
matches() {  # matches NAME [checker flags...]
  local name=$1; shift
  $py "$checker" "$work/$name.hdf5" --official "$official" "$@" > "$work/check-$name.txt" 2>&1
  local rc=$?
  sed 's/^/      /' "$work/check-$name.txt" | tail -n 12
  return $rc
}

check "trace: OTDF (weights, constraint reg_weight 0.1)" trace otdf "$work/short_eval.yaml" --algo otdf
check "... equals the official OTDF step (losses per step, parameters after step $K)" matches otdf
check "trace: OTDF without weights" trace noweight "$work/short_eval.yaml" --algo otdf --no-weight
check "... equals the official step with weight off" matches noweight
check "trace: OTDF with reg_weight 0" trace noreg "$work/short_eval.yaml" --algo otdf --reg-weight 0
check "... equals the official step with --noreg" matches noreg
check "trace: IQL*" trace iqlstar "$work/short_eval.yaml" --algo iql-star
check "... equals the official OTDF code with proportion 1, no weight, no constraint" matches iqlstar

# The V network's output bias moves only ~7e-6 in these 20 steps (its gradient is a mean of
# terms of both signs), so float32 rounding is 5.6e-4 of its movement: --param-rtol 3e-3. The
# wrong clip below gives actor losses 8-9x the official ones.
check "trace: Hopper OTDF, steps $((S + 1))-$((S + K)) (rewards x 100, terminals)" trace_from hopper_mid "$work/short_eval.yaml"
check "... equals the official step from the traced weights and Adam state, clip and terminals exercised" \
  matches hopper_mid --expect-clip --expect-terminals --param-rtol 3e-3

# the wrong forms must be rejected
printf 'eval_horizon: 20\nactor_weighting: per_sample\n' > "$work/per_sample.yaml"
check "trace: per-sample actor weighting" trace per_sample "$work/per_sample.yaml" --algo otdf
check "... is rejected by the checker" matches per_sample --expect-fail
printf 'eval_horizon: 20\nmax_step: %d\n' "$K" > "$work/old_horizon.yaml"
check "trace: LR horizon = run length (the old form)" trace old_horizon "$work/old_horizon.yaml" --algo otdf
check "... is rejected by the checker" matches old_horizon --expect-fail
printf 'eval_horizon: 20\nexp_adv_max: 1000\n' > "$work/clip1000.yaml"
check "trace: Hopper from step $S with the advantage clipped at 1000" trace_from clip1000 "$work/clip1000.yaml"
check "... is rejected by the checker" matches clip1000 --expect-fail
check "... for its actor loss" grep -q "^FAIL .*actor_loss at step" "$work/check-clip1000.txt"

# the trace flags' errors
expect_exit 2 "--trace-from + --trace-steps beyond --steps is refused" "$bin" train --source "$source_file" \
  --target "$target" --env halfcheetah --shift kinematic --out "$work/bad" --steps 10 --trace "$work/bad.hdf5" \
  --trace-steps 5 --trace-from 6
check "... names both flags and leaves no run directory" bash -c "grep -q -- '--trace-from + --trace-steps' '$work/err.txt' && [ ! -e '$work/bad' ] && [ ! -e '$work/bad.hdf5' ]"
expect_exit 2 "--trace-from without --trace is refused" "$bin" train --source "$source_file" --target "$target" \
  --env halfcheetah --shift kinematic --out "$work/bad" --steps 10 --trace-from 2
check "... names the flag" bash -c "grep -q -- '--trace-from needs --trace' '$work/err.txt' && [ ! -e '$work/bad' ]"
expect_exit 2 "--trace-steps beyond --steps is refused" "$bin" train --source "$source_file" --target "$target" \
  --env halfcheetah --shift kinematic --out "$work/bad" --steps 5 --trace "$work/bad.hdf5" --trace-steps 6
check "... names the flag and leaves no run directory" bash -c "grep -q -- '--trace-steps' '$work/err.txt' && [ ! -e '$work/bad' ] && [ ! -e '$work/bad.hdf5' ]"
expect_exit 2 "--trace with the td3bc backbone is refused" "$bin" train --source "$source_file" --target "$target" \
  --env halfcheetah --shift kinematic --out "$work/bad" --steps 5 --backbone td3bc --trace "$work/bad.hdf5"
exit $fail

#!/usr/bin/env bash
# Step-by-step equivalence with the official OTDF code (issue 11): `otdf train --trace` on
# real HalfCheetah data records the first K steps (weights, batches, noise, losses, final
# weights) and tests/reference/check_official.py replays them through the official PyTorch
# OTDF (../shared/reference/official-otdf) and compares losses and parameters (float32).
# Covered: OTDF with weights and the constraint, the no-weight and reg_weight = 0 ablations,
# IQL*; and two wrong forms that the checker must reject: per-sample actor weighting and the
# old LR horizon (max_step = run length).
set -uo pipefail
source "$(dirname "$0")/lib.sh"
bin=${OTDF_BIN:?}/otdf
shared=${OTDF_SHARED:-${OTDF_SHARED_DEFAULT:-}}
official=$shared/reference/official-otdf
data=$shared/data/otdf-target
py=/usr/bin/python3
checker=$(dirname "$0")/../reference/check_official.py
skip_without_command train
if [ ! -f "$official/algo/OTDF.py" ] || [ ! -f "$data/halfcheetah_kinematic_medium.hdf5" ]; then
  echo "SKIP: official OTDF code or target data not found under '$shared' (set OTDF_SHARED)"; exit 77
fi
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

# the two wrong forms must be rejected
printf 'eval_horizon: 20\nactor_weighting: per_sample\n' > "$work/per_sample.yaml"
check "trace: per-sample actor weighting" trace per_sample "$work/per_sample.yaml" --algo otdf
check "... is rejected by the checker" matches per_sample --expect-fail
printf 'eval_horizon: 20\nmax_step: %d\n' "$K" > "$work/old_horizon.yaml"
check "trace: LR horizon = run length (the old form)" trace old_horizon "$work/old_horizon.yaml" --algo otdf
check "... is rejected by the checker" matches old_horizon --expect-fail

# the trace flags' errors
expect_exit 2 "--trace-steps beyond --steps is refused" "$bin" train --source "$source_file" --target "$target" \
  --env halfcheetah --shift kinematic --out "$work/bad" --steps 5 --trace "$work/bad.hdf5" --trace-steps 6
check "... names the flag and leaves no run directory" bash -c "grep -q -- '--trace-steps' '$work/err.txt' && [ ! -e '$work/bad' ] && [ ! -e '$work/bad.hdf5' ]"
expect_exit 2 "--trace with the td3bc backbone is refused" "$bin" train --source "$source_file" --target "$target" \
  --env halfcheetah --shift kinematic --out "$work/bad" --steps 5 --backbone td3bc --trace "$work/bad.hdf5"
exit $fail

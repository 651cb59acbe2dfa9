#!/usr/bin/env bash
# The quick protocol of docs/results.md, resumable: re-run the same command until it prints
# the table; every stage is cached (datasets, SAC run, scores, runs resume from their last
# checkpoint, finished runs are skipped).
#   HalfCheetah, kinematic shift
#   target = ../shared/data/otdf-target/halfcheetah_kinematic_medium.hdf5 (real OTDF data)
#   source = a 10^5-transition HalfCheetah `medium` dataset from `otdf collect`
#   50k gradient steps, 3 seeds, evaluation 10 episodes every 5k steps
#   methods: IQL (target only), IQL*, OTDF (IQL backbone, xi 0.8, weights, reg_weight 0.1)
# Output: $WORK/table.md (mean +- std of the final normalized target score, wall time per
# run) and $WORK/curves.svg.
#
# Usage: scripts/results_quick_protocol.sh [WORK_DIR]          (default: results-quick)
# Environment (to shrink it for a smoke test): OTDF_BIN (build/bin), SHARED (../shared),
#   STEPS (50000), EVAL_EVERY (5000), EVAL_EPISODES (10), SEEDS ("1 2 3"), SOURCE_SIZE
#   (100000), SAC_STEPS (collect's default), VAE_STEPS (10000), THREADS (0 = all),
#   METHODS ("iql iql-star otdf"), EXTRA_CONFIG (a YAML file passed to every train run).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bin=${OTDF_BIN:-$root/build/bin}/otdf
work=$(realpath -m "${1:-results-quick}")
shared=$(realpath -m "${SHARED:-$root/../shared}")
target=$shared/data/otdf-target/halfcheetah_kinematic_medium.hdf5
steps=${STEPS:-50000}
eval_every=${EVAL_EVERY:-5000}
eval_episodes=${EVAL_EPISODES:-10}
seeds=${SEEDS:-1 2 3}
source_size=${SOURCE_SIZE:-100000}
vae_steps=${VAE_STEPS:-10000}
threads=${THREADS:-0}
methods=${METHODS:-iql iql-star otdf}
[ -x "$bin" ] || { echo "no otdf program at $bin (build first, or set OTDF_BIN)" >&2; exit 2; }
[ -f "$target" ] || { echo "target data $target not found (set SHARED)" >&2; exit 2; }
mkdir -p "$work/data" "$work/runs"
log() { echo "[$(date -u +%H:%M:%S)] $*" >&2; }
run() { log "\$ otdf ${*}"; "$bin" "$@"; }

# 1. source data (cached; the SAC run behind it is cached and resumable in $work/sac)
source=$work/data/halfcheetah_medium_${source_size}.hdf5
if [ ! -f "$source" ]; then
  sac=()
  [ -n "${SAC_STEPS:-}" ] && sac=(--sac-steps "$SAC_STEPS")
  run collect --env halfcheetah --recipe medium --size "$source_size" "${sac[@]}" --out "$source" \
    --work "$work/sac" --seed 0 --threads "$threads"
fi
# 2. OT scores (cached; the reading is in the name: the runs of the work directory read the data
# as their config.yaml says, the default official since session 14, stored before, and a
# score file of the other reading is refused)
scores=$work/data/scores_${source_size}_official.hdf5
[ -f "$scores" ] || run score --source "$source" --target "$target" --out "$scores" --next-obs official --threads "$threads"
# 3. runs (--resume: continue interrupted runs, skip finished ones)
extra=()
[ -n "${EXTRA_CONFIG:-}" ] && extra=(--config "$(realpath "$EXTRA_CONFIG")")
dirs=()
# seed-major, so an interrupted script leaves every method with the same number of seeds
for seed in $seeds; do
  for method in $methods; do
    dir=$work/runs/$method-seed$seed
    args=(train --target "$target" --env halfcheetah --shift kinematic --algo "$method" --out "$dir"
          --steps "$steps" --eval-every "$eval_every" --eval-episodes "$eval_episodes" --vae-steps "$vae_steps"
          --seed "$seed" --threads "$threads" --resume "${extra[@]}")
    [ "$method" != iql ] && args+=(--source "$source")
    [ "$method" = otdf ] && args+=(--scores "$scores")
    run "${args[@]}"
    dirs+=("$dir")
  done
done
# 4. table + curves
run plot "${dirs[@]}" --out "$work/curves.svg" --table "$work/table.md" --title "HalfCheetah kinematic, quick protocol"
log "done: $work/table.md, $work/curves.svg"

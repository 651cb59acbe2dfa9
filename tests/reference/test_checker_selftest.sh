#!/bin/bash
# Self-test of check_official.py against traces made by the OFFICIAL code itself
# (make_official_trace.py). Exit non-zero if any case does not behave as expected.
#   tests/reference/test_checker_selftest.sh            # quick: main case K=20 P=50, variants smaller
#   SELFTEST_FULL=1 tests/reference/test_checker_selftest.sh   # every case at K=20 P=50
#   SELFTEST_MAIN="--steps 5 --pretrain 10" ...                 # smaller main case (faster)
# Cost: the 750-wide VAE on Debian's reference BLAS makes each traced step with the constraint
# ~3 s of CPU in the checker and again in the generator; quick mode is ~5 min of CPU.
# Needs /usr/bin/python3 with torch, numpy, h5py, yaml; the official code in
# ../shared/reference/official-otdf and /work/shared/data/otdf-target (else: SKIP, exit 77).
set -u
HERE="$(cd "$(dirname "$0")" && pwd)"
PY=/usr/bin/python3
SHARED="${OTDF_SHARED:-${OTDF_SHARED_DEFAULT:-$HERE/../../../shared}}"
GEN="$PY $HERE/make_official_trace.py --official $SHARED/reference/official-otdf --data $SHARED/data/otdf-target/halfcheetah_kinematic_medium.hdf5"
CHK="$PY $HERE/check_official.py --official $SHARED/reference/official-otdf"
OFFICIAL="$SHARED/reference/official-otdf"
DATA="$SHARED/data/otdf-target/halfcheetah_kinematic_medium.hdf5"
if [ ! -f "$OFFICIAL/algo/OTDF.py" ] || [ ! -f "$DATA" ]; then
  echo "SKIP: official code or target data not found"; exit 77
fi
TMP="$(mktemp -d)"; trap 'rm -rf "$TMP"' EXIT
if [ "${SELFTEST_FULL:-0}" = 1 ]; then SK="--steps 20 --pretrain 50"; DK="$SK"; WK="$SK"
else SK="--steps 3 --pretrain 5"; DK="--steps 4 --pretrain 8"; WK="--steps 2 --pretrain 2"; fi
nfail=0
# expect NAME pass|fail [PATTERN]: run the checker on $TMP/NAME.hdf5; for fail, the first FAIL
# line must mention PATTERN (so a case fails for the intended reason, not a crash).
expect() {
  local name=$1 want=$2 pat=${3:-} out rc t0=$SECONDS
  if [ "$want" = pass ]; then out="$($CHK "$TMP/$name.hdf5" 2>&1)"; rc=$?
  else out="$($CHK "$TMP/$name.hdf5" --expect-fail 2>&1)"; rc=$?; fi
  local first; first="$(grep -m1 -E '^(PASS|FAIL)' <<<"$out")"
  if [ $rc -eq 0 ] && { [ -z "$pat" ] || grep -q -- "$pat" <<<"$first"; }; then
    echo "ok   $name: expected $want ($((SECONDS - t0)) s) :: ${first:0:150}"
  else
    echo "FAIL $name: expected $want${pat:+ on '$pat'}, checker rc=$rc"; echo "$out" | sed 's/^/     | /'
    nfail=$((nfail + 1))
  fi
  [ "$want" = pass ] && grep -E '^  (pretrain|v_loss|q_loss|actor|mean_log|final)' <<<"$out" | sed 's/^/     /'
  return 0
}
gen() { local name=$1; shift; $GEN "$TMP/$name.hdf5" "$@" >/dev/null || { echo "FAIL: generator $name"; exit 1; }; }

# correct runs: must PASS
gen official ${SELFTEST_MAIN:---steps 20 --pretrain 50} --vae-steps 60 --write-lr; expect official pass
gen noweight --weight 0 $SK;                           expect noweight pass
gen noreg --reg-weight 0 --steps 20;                   expect noreg pass
gen iqlstar --algo iql-star --steps 20;                expect iqlstar pass
gen double --double --vae-steps 10 $DK;                expect double pass   # float64 rounding
# wrong runs with official-looking attributes: must FAIL
gen persample --actor-weighting per_sample $WK;        expect persample fail "actor_loss"
gen maxstep --max-step 2 --steps 3 --pretrain 2;       expect maxstep fail "actor_loss at step 2"
# realistic wrong horizon (T_max = 5e4 = a --steps value): invisible in 20 steps of losses and
# parameters; caught only through the optional steps/actor_lr
gen horizon --reg-weight 0 --steps 20 --max-step 50000 --write-lr; expect horizon fail "actor_lr"
# edited traces: must FAIL
$PY - "$TMP" <<'EOF' || { echo "FAIL: trace edit"; exit 1; }
import sys, shutil, h5py
d = sys.argv[1]
shutil.copy(f"{d}/noreg.hdf5", f"{d}/nopolyak.hdf5")          # target never Polyak-updated
with h5py.File(f"{d}/nopolyak.hdf5", "r+") as f:
    for k in f["final/target_q_funcs"]:
        f[f"final/target_q_funcs/{k}"][...] = f[f"init/target_q_funcs/{k}"][()]
shutil.copy(f"{d}/noreg.hdf5", f"{d}/keptset.hdf5")           # a filtered-out row kept
with h5py.File(f"{d}/keptset.hdf5", "r+") as f:
    kept = f["steps/kept_index"][()]
    kept[3, 0] = min(set(range(128)) - set(kept[3].tolist()))
    f["steps/kept_index"][...] = kept
shutil.copy(f"{d}/noreg.hdf5", f"{d}/badname.hdf5")           # a parameter under another name
with h5py.File(f"{d}/badname.hdf5", "r+") as f:
    f.move("init/v_func/network.network.0.weight", "init/v_func/network.0.weight")
shutil.copy(f"{d}/noweight.hdf5", f"{d}/noiseorder.hdf5")     # rows reordered, noise not
with h5py.File(f"{d}/noiseorder.hdf5", "r+") as f:
    f["steps/kept_index"][...] = f["steps/kept_index"][()][:, ::-1]
EOF
expect nopolyak fail "final target_q_funcs"
expect noiseorder fail ""
expect keptset fail "step 3: filtered source set differs"
expect badname fail "init/v_func: parameter names differ"
# missing official code
out="$($CHK "$TMP/noreg.hdf5" --official "$TMP/none" --skip-missing)"; rc=$?
[ $rc -eq 0 ] && grep -q '^SKIP' <<<"$out" && echo "ok   skip-missing" || { echo "FAIL skip-missing rc=$rc"; nfail=$((nfail + 1)); }
$CHK "$TMP/noreg.hdf5" --official "$TMP/none" >/dev/null 2>&1; rc=$?
[ $rc -eq 2 ] && echo "ok   missing official -> exit 2" || { echo "FAIL missing official rc=$rc"; nfail=$((nfail + 1)); }
echo "self-test: $nfail failure(s), ${SECONDS} s"
[ $nfail -eq 0 ]

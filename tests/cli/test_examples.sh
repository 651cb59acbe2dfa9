#!/usr/bin/env bash
# The library examples build (CMake targets example_*) and run briefly.
set -uo pipefail
bin=${OTDF_BIN:?}
fail=0
run() {  # run NAME EXPECTED-TEXT ARGS...
  local name=$1 want=$2; shift 2
  local exe="$bin/example_$name"
  if [ ! -x "$exe" ]; then echo "FAIL - $exe was not built"; fail=1; return; fi
  local out
  out=$("$exe" "$@" 2>&1); local rc=$?
  if [ $rc -eq 0 ] && grep -q "$want" <<< "$out"; then echo "ok   - example $name"; else echo "FAIL - example $name (exit $rc)"; echo "$out"; fail=1; fi
}
run custom_cost "ok: the mismatched transitions score lower"
run exact_solver "ok: the exact and entropic scores agree"
run swap_backbone "TD3+BC-OTDF with unbalanced-OT scores: 200 steps" 200
run user_data "ok: OTDF beats the zero-action policy"
run custom_behavior "ok: custom behavior model inside OTDF" 2000
exit $fail

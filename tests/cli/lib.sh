# Shared by the tests/cli/test_*.sh contract tests (sourced, not run): a scratch directory
# removed on exit, and the two assertion helpers. `fail` becomes 1 on the first failure;
# each script ends with `exit $fail`.
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail=0
check() {  # check NAME CONDITION...
  local name=$1; shift
  if "$@"; then echo "ok   - $name"; else echo "FAIL - $name"; fail=1; fi
}
check_err() {  # check_err NAME PATTERN: $work/err.txt matches PATTERN (grep); shows err.txt when not
  if grep -q -- "$2" "$work/err.txt"; then echo "ok   - $1"; else echo "FAIL - $1"; sed 's/^/     | /' "$work/err.txt"; fail=1; fi
}
expect_exit() {  # expect_exit CODE NAME CMD...: stdout/stderr land in $work/out.txt, err.txt
  local code=$1 name=$2; shift 2
  "$@" > "$work/out.txt" 2> "$work/err.txt"
  local rc=$?
  if [ "$rc" = "$code" ]; then echo "ok   - $name (exit $rc)"; else echo "FAIL - $name: exit $rc, expected $code"; cat "$work/err.txt"; fail=1; fi
}
skip_script() {  # skip_script REASON...: the whole script is skipped: exit 77, which ctest reports as Skipped
  echo "SKIP: $*"
  exit 77
}
skip_without_command() {  # skip_without_command CMD: skip the script when $bin has no CMD (built without MuJoCo)
  "$bin" "$1" --help > /dev/null 2>&1 || skip_script "otdf built without MuJoCo (no $1 command)"
}

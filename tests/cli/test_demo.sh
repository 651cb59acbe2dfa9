#!/usr/bin/env bash
# `otdf demo` end to end on tiny settings, on the path without shared data (it collects its
# own target data): writes only under --work, prints the table of both runs read back from
# summary.json, and a re-run reuses everything.
set -uo pipefail
bin=$(realpath "${OTDF_BIN:?}")/otdf
src_dir=${OTDF_SOURCE_DIR:?}
py=/usr/bin/python3
if ! "$bin" demo --help > /dev/null 2>&1; then echo "SKIP: otdf built without MuJoCo (no demo command)"; exit 0; fi
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
$py "$src_dir/tests/cli/tiny_runs.py" config "$work/tiny.yaml"
mkdir "$work/cwd"
tiny=(--shared "$work/no-shared" --sac-steps 300 --source-size 600 --target-size 300 --steps 40 --eval-every 20
      --eval-episodes 1 --vae-steps 20 --threads 1 --config "$work/tiny.yaml")
(cd "$work/cwd" && OTDF_SHARED= "$bin" demo "${tiny[@]}" > "$work/out1.txt" 2> "$work/err1.txt")
rc=$?
check "demo runs (exit $rc)" test $rc -eq 0
[ $rc -eq 0 ] || tail -30 "$work/err1.txt"
check "it wrote only under ./otdf-demo" test "$(ls -A "$work/cwd")" = "otdf-demo"
check "it made its own target data" test -f "$work/cwd/otdf-demo/data/halfcheetah_kinematic_medium_target.hdf5"
check "the table lists both runs with directory, algorithm, seed and steps" $py - "$work/out1.txt" "$work/cwd/otdf-demo" <<'PY'
import json, sys, os
out = open(sys.argv[1]).read(); demo = sys.argv[2]
for algo in ["iql-star", "otdf"]:
    s = json.load(open(os.path.join(demo, "runs", algo + "-seed0", "summary.json")))
    line = [l for l in out.splitlines() if l.startswith(s["run_dir"])]
    assert line, out
    cells = line[0].split()
    assert cells[1] == algo and cells[2] == "0" and cells[3] == "40", cells
    assert abs(float(cells[4]) - s["final_target_score"]) < 0.006, (cells, s["final_target_score"])
PY
check "curves were drawn" $py -c "import xml.etree.ElementTree as E; E.parse('$work/cwd/otdf-demo/curves.svg')"
(cd "$work/cwd" && OTDF_SHARED= "$bin" demo "${tiny[@]}" > "$work/out2.txt" 2> "$work/err2.txt")
check "a re-run succeeds and reuses the runs" grep -q "already finished" "$work/err2.txt"
check "... and prints the same table" bash -c "grep -q seed0 \"$work/out2.txt\" && cmp -s <(grep seed0 \"$work/out1.txt\") <(grep seed0 \"$work/out2.txt\")"
exit $fail

#!/usr/bin/env bash
# MuJoCo's warnings go to stderr and are counted in the JSON (issue 13, item 5): a replay of
# hopper rows with a huge height (|qpos| > mjMAXVAL = 1e10, MuJoCo's "bad qpos" warning and
# reset) must still print one parseable JSON object on stdout, with mujoco_warnings.total > 0,
# the warning text and a summary line on stderr, and no MUJOCO_LOG.TXT. Control: the same
# rows at ordinary heights give total 0 and nothing from MuJoCo on stderr.
source "$(dirname "$0")/lib.sh"
bin=${OTDF_BIN:-build/bin}/otdf
cd "$work"

/usr/bin/python3 - <<'PY'
import h5py, numpy as np
rng = np.random.default_rng(5)
n = 40
for name, height in (("ok", 1.25), ("huge", 1e11)):
    obs = (0.01 * rng.normal(size=(n, 11))).astype(np.float32)
    obs[:, 0] = 1.25
    if name == "huge":
        obs[::4, 0] = height          # every 4th row: qpos[1] beyond mjMAXVAL
    with h5py.File(f"{name}.hdf5", "w") as f:
        f["observations"] = obs
        f["actions"] = rng.uniform(-1, 1, size=(n, 3)).astype(np.float32)
        f["next_observations"] = obs
        f["rewards"] = np.ones((n,), dtype=np.float32)
        f["terminals"] = np.zeros((n,), dtype=bool)
PY

total() { /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["mujoco_warnings"]["total"])' < "$1"; }

expect_exit 0 "replay --json of rows MuJoCo warns about" "$bin" replay --env hopper --data huge.hdf5 --json --threads 2
cp out.txt huge.json; cp err.txt huge.err
check "stdout is one JSON object" /usr/bin/python3 -c 'import json,sys; json.load(sys.stdin)' < huge.json
check "mujoco_warnings.total > 0" test "$(total huge.json)" -gt 0
check "bad_qpos counted by kind" /usr/bin/python3 -c 'import json,sys; assert json.load(sys.stdin)["mujoco_warnings"]["by_kind"]["bad_qpos"] > 0' < huge.json
check "the warning text is on stderr" grep -q "otdf: MuJoCo warning: .*QPOS" huge.err
check "a summary line is on stderr" grep -q "otdf replay: [0-9]* MuJoCo warnings\? (.*bad_qpos" huge.err
check "no MuJoCo message on stdout" bash -c "! grep -q 'WARNING\|MuJoCo' huge.json"
check "no MUJOCO_LOG.TXT written" test ! -e MUJOCO_LOG.TXT

expect_exit 0 "control: replay --json of ordinary rows" "$bin" replay --env hopper --data ok.hdf5 --json --threads 2
cp out.txt ok.json; cp err.txt ok.err
check "control: stdout is JSON with mujoco_warnings.total = 0" test "$(total ok.json)" = 0
check "control: no MuJoCo message on stderr" bash -c "! grep -q MuJoCo ok.err"

expect_exit 0 "text mode: the summary line on stderr, not stdout" "$bin" replay --env hopper --data huge.hdf5
check "text mode: stdout has no MuJoCo warning" bash -c "! grep -q MuJoCo '$work/out.txt'"
check "text mode: stderr has the summary" grep -q "MuJoCo warning" err.txt
exit $fail

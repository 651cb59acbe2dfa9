#!/usr/bin/env bash
# `otdf plot` contract on hand-made run directories: valid SVG (parsed with xml.etree), one
# curve per configuration with a band over seeds, legend, a table of final scores whose
# mean +- std is recomputed here independently, exit codes.
set -uo pipefail
bin=${OTDF_BIN:?}/otdf
py=/usr/bin/python3
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

# Three OTDF seeds, one IQL* seed, one OTDF run with another proportion.
$py - "$work" <<'PY'
import os, sys
work = sys.argv[1]
cols = ["step", "q_loss", "v_loss", "actor_loss", "actor_extra", "alpha", "alpha_loss", "cql_penalty", "mean_q",
        "mean_log_prob", "source_kept", "target_return", "target_return_std", "target_score", "source_return",
        "source_return_std", "source_score", "wall_s", "train_s", "steps_per_s"]
def run(name, algo, seed, scores, proportion=0.8):
    d = os.path.join(work, name); os.makedirs(d)
    with open(os.path.join(d, "config.yaml"), "w") as f:
        f.write(f"robot: halfcheetah\nshift: kinematic\nalgo: {algo}\nseed: {seed}\nproportion: {proportion}\n"
                f"source: /data/src.hdf5\ntarget: /data/tar.hdf5\n")
    with open(os.path.join(d, "progress.csv"), "w") as f:
        f.write(",".join(cols) + "\n")
        for i, s in enumerate(scores):
            row = ["nan"] * len(cols); row[0] = str(1000 * i); row[13] = repr(s); row[17] = str(10.0 * i)
            f.write(",".join(row) + "\n")
run("otdf-s1", "otdf", 1, [1.0, 10.0, 20.0])
run("otdf-s2", "otdf", 2, [2.0, 14.0, 30.0])
run("otdf-s3", "otdf", 3, [3.0, 12.0, 40.0])
run("star-s1", "iql-star", 1, [1.5, 5.0, 7.0])
run("otdf-p5", "otdf", 1, [1.0, 2.0, 3.0], proportion=0.5)
os.makedirs(os.path.join(work, "empty"))
PY
r=("$work/otdf-s1" "$work/otdf-s2" "$work/otdf-s3" "$work/star-s1" "$work/otdf-p5")
expect_exit 0 "plot runs" "$bin" plot "${r[@]}" --out "$work/curves.svg" --table "$work/table.md"
check "SVG parses and has 3 curves, 1 band, a legend and axes" $py - "$work/curves.svg" <<'PY'
import sys, xml.etree.ElementTree as ET
root = ET.parse(sys.argv[1]).getroot()
ns = "{http://www.w3.org/2000/svg}"
assert root.tag == ns + "svg", root.tag
lines = root.findall(".//" + ns + "polyline"); bands = root.findall(".//" + ns + "polygon")
assert len(lines) == 3, len(lines)
assert len(bands) == 1, len(bands)  # only the 3-seed configuration has a spread
texts = [t.text or "" for t in root.iter(ns + "text")]
assert any("OTDF (proportion=0.8) (3 seeds)" in t for t in texts), texts
assert any("IQL*" in t for t in texts), texts
assert any("proportion=0.5" in t for t in texts), texts
assert any("normalized target score" in t for t in texts) and any("gradient step" in t for t in texts)
# the mean curve of the 3 seeds at step 2000 is 30: its y must lie between the band's
pts = [tuple(map(float, p.split(","))) for p in lines[0].get("points").split()]
assert len(pts) == 3 and pts[0][0] < pts[1][0] < pts[2][0]
band = [tuple(map(float, p.split(","))) for p in bands[0].get("points").split()]
ys_hi = [y for x, y in band[:3]]; ys_lo = [y for x, y in band[3:]][::-1]
for (x, y), hi, lo in zip(pts, ys_hi, ys_lo):
    assert hi <= y <= lo, (hi, y, lo)  # SVG y grows downward
PY
check "table: mean +- sample std of the final scores per configuration" $py - "$work/table.md" <<'PY'
import sys, statistics
t = open(sys.argv[1]).read()
m, s = statistics.mean([20.0, 30.0, 40.0]), statistics.stdev([20.0, 30.0, 40.0])
assert f"| OTDF (proportion=0.8) | 3 (1,2,3) | 2000 | {m:.2f} +- {s:.2f} |" in t, t
assert "| IQL* | 1 (1) | 2000 | 7.00 +- 0.00 |" in t, t
PY
check "the table is also printed" grep -q "OTDF (proportion=0.8) | 3 (1,2,3)" "$work/out.txt"
expect_exit 0 "--band std" "$bin" plot "${r[@]:0:3}" --out "$work/std.svg" --band std
check "std SVG parses" $py -c "import xml.etree.ElementTree as E; E.parse('$work/std.svg')"
expect_exit 2 "no run given" "$bin" plot --out "$work/x.svg"
expect_exit 2 "no --out" "$bin" plot "$work/otdf-s1"
expect_exit 2 "bad --band" "$bin" plot "$work/otdf-s1" --out "$work/x.svg" --band iqr
expect_exit 2 "a missing directory" "$bin" plot "$work/nope" --out "$work/x.svg"
expect_exit 1 "a directory that is not a run" "$bin" plot "$work/empty" --out "$work/x.svg"
check "no partial SVG after errors" test ! -e "$work/x.svg"
exit $fail

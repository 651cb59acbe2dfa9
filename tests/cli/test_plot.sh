#!/usr/bin/env bash
# `otdf plot` contract on hand-made run directories: valid SVG (parsed with xml.etree), one
# curve per configuration with a band over seeds, legend, a table of final scores whose
# mean +- std is recomputed here independently, exit codes. Every plot is rendered to PNG
# (rsvg-convert) and its canvas edge checked for clipped labels; band widths are measured
# from the SVG geometry against statistics computed here.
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
def run(name, algo, seed, scores, proportion=0.8, extra="", step=1000):
    d = os.path.join(work, name); os.makedirs(d)
    with open(os.path.join(d, "config.yaml"), "w") as f:
        f.write(f"robot: halfcheetah\nshift: kinematic\nalgo: {algo}\nseed: {seed}\nproportion: {proportion}\n"
                f"source: /data/src.hdf5\ntarget: /data/tar.hdf5\n{extra}")
    with open(os.path.join(d, "progress.csv"), "w") as f:
        f.write(",".join(cols) + "\n")
        for i, s in enumerate(scores):
            row = ["nan"] * len(cols); row[0] = str(step * i); row[13] = repr(s); row[17] = str(10.0 * i)
            f.write(",".join(row) + "\n")
run("otdf-s1", "otdf", 1, [1.0, 10.0, 20.0])
run("otdf-s2", "otdf", 2, [2.0, 14.0, 30.0])
run("otdf-s3", "otdf", 3, [3.0, 12.0, 40.0])
run("star-s1", "iql-star", 1, [1.5, 5.0, 7.0])
run("otdf-p5", "otdf", 1, [1.0, 2.0, 3.0], proportion=0.5)
# Configurations told apart by several keys: long legend labels; steps to 20000.
for k, (lam, temp) in enumerate([(0.7, 3.0), (0.9, 10.0)]):
    for seed in (1, 2):
        run(f"long-{k}-s{seed}", "otdf", seed, [float(seed), 5.0 + seed, 9.0 + k], proportion=0.5 + 0.25 * k,
            extra=f"lam: {lam}\ntemp: {temp}\nbatch_size: {128 * (k + 1)}\n", step=10000)
os.makedirs(os.path.join(work, "empty"))
PY
cp -r "$work/otdf-s2" "$work/otdf-s2-copy"
export PYTHONPATH="$(dirname "${BASH_SOURCE[0]}")${PYTHONPATH:+:$PYTHONPATH}"
svg_ok() {  # svg_ok FILE: renders it to PNG; nothing at the canvas edge, every tick label in one style
  $py - "$1" <<'PY'
import re, sys, svg_png
svg_png.check_nothing_clipped(sys.argv[1])
root = svg_png.parse(sys.argv[1])
g = root.find(svg_png.NS + "g[@fill='#333']")
ticks = [t.text for t in g.iter(svg_png.NS + "text")]
assert ticks and all(re.fullmatch(r"-?\d+(\.\d+)?[kM]?", t) for t in ticks), ticks
PY
}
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
assert "| IQL* | 1 (1) | 2000 | 7.00 +- n/a |" in t, t
PY
check "the table is also printed" grep -q "OTDF (proportion=0.8) | 3 (1,2,3)" "$work/out.txt"
expect_exit 0 "--band std" "$bin" plot "${r[@]:0:3}" --out "$work/std.svg" --band std
check "curves.svg: nothing clipped, one tick style" svg_ok "$work/curves.svg"
check "std.svg: nothing clipped" svg_ok "$work/std.svg"
expect_exit 0 "--band std, two seeds (sample std != half the range)" "$bin" plot "$work"/long-0-s* --out "$work/std2.svg" --band std
check "band widths are the stated statistic (sample std / min-max), centred on the mean; markers; y padding" \
  $py - "$work/std.svg" std "$work/curves.svg" minmax "$work/std2.svg" std2 <<'PY'
import sys, statistics, svg_png
runs = {"std": [[1.0, 10.0, 20.0], [2.0, 14.0, 30.0], [3.0, 12.0, 40.0]],
        "std2": [[1.0, 6.0, 9.0], [2.0, 7.0, 9.0]]}
runs["minmax"] = runs["std"]
for path, kind in zip(sys.argv[1::2], sys.argv[2::2]):
    seeds = runs[kind]
    root = svg_png.parse(path)
    line = svg_png.points(root.find(".//" + svg_png.NS + "polyline"))
    band = svg_png.points(root.find(".//" + svg_png.NS + "polygon"))
    means = [statistics.mean(v) for v in zip(*seeds)]
    scale = (line[0][1] - line[2][1]) / (means[2] - means[0])  # pixels per score unit
    hi, lo = band[:3], band[3:][::-1]
    for i, v in enumerate(zip(*seeds)):
        width = (lo[i][1] - hi[i][1]) / scale
        want = max(v) - min(v) if kind == "minmax" else 2 * statistics.stdev(v)
        assert abs(width - want) < 1e-3 * max(1.0, want), (path, i, width, want)
        if kind != "minmax":
            assert abs((lo[i][1] + hi[i][1]) / 2 - line[i][1]) < 1e-3, (path, i)
    title = svg_png.texts(root)[0]
    assert ("band: min-max" if kind == "minmax" else "band: +-1 sample std") in title, title
    markers = root.find(".//" + svg_png.NS + "g[@class='markers']")
    assert [(float(c.get("cx")), float(c.get("cy"))) for c in markers] == line, "a marker at every evaluation"
    # y padding: the band does not touch the frame
    frame = [r for r in root.iter(svg_png.NS + "rect") if r.get("stroke") == "#333"][0]
    top, h = float(frame.get("y")), float(frame.get("height"))
    ys = [y for _, y in band]
    assert min(ys) > top + 0.03 * h and max(ys) < top + h - 0.03 * h, (ys, top, h)
PY
check "std2.svg: nothing clipped" svg_ok "$work/std2.svg"
expect_exit 0 "one seed" "$bin" plot "$work/star-s1" --out "$work/one.svg"
check "one seed: the title says no band, nothing clipped" $py - "$work/one.svg" <<'PY'
import sys, svg_png
root = svg_png.parse(sys.argv[1])
assert root.find(".//" + svg_png.NS + "polygon") is None
assert "one seed per curve, no band" in svg_png.texts(root)[0], svg_png.texts(root)[0]
svg_png.check_nothing_clipped(sys.argv[1])
PY
check "one seed: the table says n/a, not +-0.00" grep -q "| IQL\* | 1 (1) | 2000 | 7.00 +- n/a |" "$work/out.txt"
expect_exit 0 "a run given twice and a copy" "$bin" plot "$work/otdf-s1" "$work/otdf-s1/" "$work/otdf-s2" \
  "$work/otdf-s2-copy" "$work/otdf-s3" --out "$work/dup.svg"
check "duplicates: a warning each, counted once" $py - "$work/err.txt" "$work/out.txt" <<'PY'
import sys
err, out = open(sys.argv[1]).read(), open(sys.argv[2]).read()
assert err.count("counted once") == 2, err
assert "| 3 (1,2,3) |" in out, out
PY
expect_exit 0 "long legend labels" "$bin" plot "$work"/long-* --out "$work/long.svg"
check "long labels: in the canvas as rendered, k-suffixed step ticks" svg_ok "$work/long.svg"
check "long labels: the keys that tell the curves apart are in the legend" $py - "$work/long.svg" <<'PY'
import sys, svg_png
t = svg_png.texts(svg_png.parse(sys.argv[1]))
assert any("batch_size=256" in x and "temp=10" in x and "(2 seeds)" in x for x in t), t
assert "20k" in t and "10k" in t, t
PY
expect_exit 0 "three configurations with one label" "$bin" plot "$work"/long-* "$work/otdf-s1" --out "$work/three.svg"
check "... each legend label names each differing key once, in one parenthesis" $py - "$work/three.svg" <<'PY'
import re, sys, svg_png
legend = [t for t in svg_png.texts(svg_png.parse(sys.argv[1])) if t.startswith("OTDF")]
assert len(legend) == 3, legend
for t in legend:
    assert t.count("(") == (2 if "seeds)" in t else 1), t
    keys = re.findall(r"(\w+)=", t)
    assert len(keys) == len(set(keys)) and {"proportion", "lam", "temp", "batch_size"} <= set(keys), t
PY
check "three.svg: nothing clipped" svg_ok "$work/three.svg"
expect_exit 0 "--ylim" "$bin" plot "${r[@]:0:3}" --out "$work/ylim.svg" --ylim 0 50
check "--ylim: the axis spans exactly 0..50" $py - "$work/ylim.svg" <<'PY'
import sys, statistics, svg_png
root = svg_png.parse(sys.argv[1])
frame = [r for r in root.iter(svg_png.NS + "rect") if r.get("stroke") == "#333"][0]
top, h = float(frame.get("y")), float(frame.get("height"))
line = svg_png.points(root.find(".//" + svg_png.NS + "polyline"))
for (x, y), m in zip(line, [2.0, 12.0, 30.0]):
    assert abs(y - (top + h - m / 50 * h)) < 1e-2, (y, m)
svg_png.check_nothing_clipped(sys.argv[1])
PY
expect_exit 2 "--ylim reversed" "$bin" plot "$work/otdf-s1" --out "$work/x.svg" --ylim 5 1
expect_exit 2 "--ylim one value" "$bin" plot "$work/otdf-s1" --out "$work/x.svg" --ylim 5
expect_exit 2 "no run given" "$bin" plot --out "$work/x.svg"
expect_exit 2 "no --out" "$bin" plot "$work/otdf-s1"
expect_exit 2 "bad --band" "$bin" plot "$work/otdf-s1" --out "$work/x.svg" --band iqr
expect_exit 2 "a missing directory" "$bin" plot "$work/nope" --out "$work/x.svg"
expect_exit 1 "a directory that is not a run" "$bin" plot "$work/empty" --out "$work/x.svg"
check "no partial SVG after errors" test ! -e "$work/x.svg"

# Outputs are checked before any work: a run's own files, a file of another kind, the two
# outputs as one file, a missing directory for the table (nothing written then).
cp "$work/otdf-s1/progress.csv" "$work/progress.before"
expect_exit 2 "--out the run's own progress.csv is refused" "$bin" plot "$work/otdf-s1" --out "$work/otdf-s1/progress.csv"
check_err "... naming it as an input" "same file as run file"
expect_exit 2 "... also with --force" "$bin" plot "$work/otdf-s1" --out "$work/otdf-s1/progress.csv" --force
check "... which is unchanged" cmp -s "$work/progress.before" "$work/otdf-s1/progress.csv"
expect_exit 2 "--table the run's config.yaml is refused" "$bin" plot "$work/otdf-s1" --out "$work/x.svg" --table "$work/otdf-s1/config.yaml"
printf 'my notes\n' > "$work/notes.txt"
expect_exit 2 "--out an existing file that is not an SVG is refused" "$bin" plot "$work/otdf-s1" --out "$work/notes.txt"
check "... kept as it was" grep -qx "my notes" "$work/notes.txt"
expect_exit 2 "--table an existing file that is not a Markdown table is refused" "$bin" plot "$work/otdf-s1" --out "$work/x.svg" --table "$work/notes.txt"
check "... and no SVG was written" test ! -e "$work/x.svg"
expect_exit 0 "--force replaces it" "$bin" plot "$work/otdf-s1" --out "$work/notes.txt" --force
check "... with the SVG" grep -q "<svg" "$work/notes.txt"
expect_exit 2 "--out and --table the same file" "$bin" plot "$work/otdf-s1" --out "$work/same.svg" --table "$work/./same.svg"
expect_exit 1 "--table in a missing directory" "$bin" plot "$work/otdf-s1" --out "$work/x.svg" --table "$work/nodir/t.md"
check "... writes no SVG either" test ! -e "$work/x.svg"
expect_exit 0 "an SVG and a table of an earlier plot are replaced without --force" \
  "$bin" plot "$work/otdf-s1" --out "$work/one.svg" --table "$work/table.md"

# Damaged progress.csv cells and lines are errors naming them, not silently read or dropped.
cp -r "$work/otdf-s1" "$work/bad-cell" && sed -i '4s/,20.0,/,20.0garbage,/' "$work/bad-cell/progress.csv"
expect_exit 1 "a cell with trailing garbage" "$bin" plot "$work/bad-cell" --out "$work/x.svg"
check_err "... named with its column and row" "column 'target_score', row 3: '20.0garbage' is not a number"
cp -r "$work/otdf-s1" "$work/bad-line" && printf '1500,nan\n' >> "$work/bad-line/progress.csv"
expect_exit 1 "a complete line with too few cells" "$bin" plot "$work/bad-line" --out "$work/x.svg"
check_err "... named with its line" "line 5 has 2 cells, the header 20"

# Titles that XML cannot hold as they are (a control character, Latin-1 bytes) still give a file that parses.
expect_exit 0 "a title with <, &, a control character and a Latin-1 byte" \
  "$bin" plot "$work/otdf-s1" --out "$work/title.svg" --title "$(printf 'a<b>&\001c caf\351')"
check "... parses as XML, markup kept as text, the rest replaced by U+FFFD" $py - "$work/title.svg" <<'PY'
import sys, xml.etree.ElementTree as E
texts = [e.text or "" for e in E.parse(sys.argv[1]).getroot().iter("{http://www.w3.org/2000/svg}text")]
assert "a<b>&\ufffdc caf\ufffd" in texts, texts
PY
exit $fail

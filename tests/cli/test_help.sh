#!/usr/bin/env bash
# Help texts and docs/guide.md stay true: every flag of every command's --help is in the
# guide's section of that command (and the section names no flag the command lacks), every
# command has --quiet, choices are shown CLI11's way ({a,b}); `otdf help [COMMAND]` and a
# mistyped command name the right one.
set -uo pipefail
bin=${OTDF_BIN:?}/otdf
src_dir=${OTDF_SOURCE_DIR:?}
py=/usr/bin/python3
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

check "every --help flag is in docs/guide.md, --quiet everywhere, choices as {a,b}" \
  $py - "$bin" "$src_dir/docs/guide.md" <<'PY'
import re, subprocess, sys
bin_, guide = sys.argv[1], open(sys.argv[2]).read()
top = subprocess.run([bin_, "--help"], capture_output=True, text=True, check=True).stdout
commands = re.findall(r"^  ([a-z]+)\s{2,}", top.split("Subcommands:")[1], re.M)
assert "score" in commands and "plot" in commands, top
flag = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]*")
bad = []
for cmd in commands:
    text = subprocess.run([bin_, cmd, "--help"], capture_output=True, text=True, check=True).stdout
    have = set(flag.findall(text)) - {"--help"}
    m = re.search(r"^### `otdf " + cmd + r"\b.*?(?=^##)", guide, re.M | re.S)
    assert m, f"docs/guide.md has no section '### `otdf {cmd}'"
    documented = set(flag.findall(m.group(0)))
    bad += [f"{cmd} {f}: in --help, not in docs/guide.md" for f in sorted(have - documented)]
    bad += [f"{cmd} {f}: in docs/guide.md, not in --help" for f in sorted(documented - have)]
    if "--quiet" not in have:
        bad.append(f"{cmd}: no --quiet")
    for line in text.splitlines():  # enumerated flags show their choices as CLI11 does
        m2 = re.match(r"\s+(--(env|shift|recipe|algo|backbone|cost|solver|rule|band|inertia|next-obs|kernel-precision))\b(.*)", line)
        if m2 and ":{" not in m2.group(3):
            bad.append(f"{cmd} {m2.group(1)}: choices not shown as {{a,b}}: {line.strip()}")
assert not bad, "\n".join(bad)
print(f"{len(commands)} commands checked")
PY
expect_exit 0 "otdf help" "$bin" help
check "... lists the commands" grep -q "Subcommands:" "$work/out.txt"
expect_exit 0 "otdf help score" "$bin" help score
check "... prints score's flags" grep -q -- "--kernel-precision" "$work/out.txt"
expect_exit 2 "a mistyped command" "$bin" scroe --source x
check "... suggests the command" grep -q "did you mean 'score'" "$work/err.txt"
expect_exit 2 "a mistyped command (plot)" "$bin" polt
check "... suggests plot" grep -q "did you mean 'plot'" "$work/err.txt"
expect_exit 2 "otdf help with a mistyped command" "$bin" help sccore
check "... suggests the command" grep -q "did you mean 'score'" "$work/err.txt"
expect_exit 2 "an unrelated word" "$bin" xyzzyq
check "... no suggestion, points to --help" bash -c "! grep -q 'did you mean' '$work/err.txt' && grep -q -- '--help' '$work/err.txt'"
exit $fail

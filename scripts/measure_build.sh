#!/usr/bin/env bash
# Full-build time of a source tree, per translation unit: configures SRC into BUILD with a
# compiler launcher that logs CPU and wall seconds of every compile, builds with -j JOBS and
# prints the wall time of the whole build, the summed compile CPU time and the CPU time of
# the otdf program's translation units (otdf_cli and otdf_trainer).
#   scripts/measure_build.sh SRC BUILD [JOBS]        (BUILD is wiped)
# Compare two trees in ONE run (the machines are shared): start both at once with JOBS=1.
set -euo pipefail
src=$(realpath "$1"); build=$(realpath -m "$2"); jobs=${3:-2}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
rm -rf "$build"; mkdir -p "$build"
log=$build/compile_times.log
launcher=$build/time_compile.sh
cat > "$launcher" <<'INNER'
#!/usr/bin/env bash
out=""; prev=""
for a in "$@"; do [ "$prev" = "-o" ] && out=$a; prev=$a; done
t0=$(date +%s.%N)
/usr/bin/time -f "%U %S" -o "$OTDF_TIME_LOG.$$" "$@"; rc=$?
t1=$(date +%s.%N)
read -r u s < "$OTDF_TIME_LOG.$$" || true; rm -f "$OTDF_TIME_LOG.$$"
echo "$u $s $t0 $t1 $out" >> "$OTDF_TIME_LOG"
exit $rc
INNER
chmod +x "$launcher"
export OTDF_TIME_LOG=$log
cmake -S "$src" -B "$build" -DCMAKE_CXX_COMPILER_LAUNCHER="$launcher" > "$build/configure.log"
t0=$(date +%s.%N)
cmake --build "$build" -j "$jobs" > "$build/build.log" 2>&1 || { echo "build of $src failed: $build/build.log" >&2; exit 1; }
t1=$(date +%s.%N)
python3 - "$log" "$t0" "$t1" "$src" <<'PY'
import sys, collections
log, t0, t1, src = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
cpu = collections.Counter(); n = collections.Counter(); total = 0.0
for line in open(log):
    u, s, a, b, out = line.split(maxsplit=4)
    c = float(u) + float(s); total += c
    target = out.split('CMakeFiles/')[1].split('.dir')[0] if 'CMakeFiles/' in out else out
    cpu[target] += c; n[target] += 1
print(f"tree {src}: full build wall {t1 - t0:.0f} s, compile CPU {total:.0f} s over {sum(n.values())} translation units")
# The program's translation units: otdf_cli plus otdf_trainer (agents and trainer, shared with the Python module).
prog = ('otdf_cli', 'otdf_trainer')
print(f"  otdf_cli: compile CPU {sum(cpu[t] for t in prog):.0f} s over {sum(n[t] for t in prog)} translation units")
for t, c in cpu.most_common(8):
    print(f"  {t}: {c:.0f} s ({n[t]} TU)")
PY

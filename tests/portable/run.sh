#!/usr/bin/env bash
# Portable mode gives the same bits whatever the instruction set (docs/architecture.md,
# "Reproducibility"). Builds tests/portable/portable_probe.cpp four times on this one machine:
#   portable,     -march=x86-64 (SSE2)   vs  portable,     widest ISA of this host
#   non-portable, -march=x86-64 (SSE2)   vs  non-portable, widest ISA of this host  (control)
# and requires the two portable hashes to be equal and the two control hashes to differ (so
# the probe does see the ISA). usage: run.sh <otdf source dir> <work dir>
set -euo pipefail
src=$(cd "$1" && pwd)
work=$2
mkdir -p "$work"
if grep -qw avx512f /proc/cpuinfo; then wide="-march=native"
elif grep -qw avx2 /proc/cpuinfo && grep -qw fma /proc/cpuinfo; then wide="-mavx2 -mfma"
else echo "portable probe: this host has neither AVX2+FMA nor AVX-512; nothing wider than SSE2 to compare"; exit 0
fi
launcher=()
command -v ccache > /dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} OMP_WAIT_POLICY=PASSIVE

# build <name> <portable ON|OFF> <target flags>
build() {
  local dir=$work/$1
  if [[ $2 == ON ]]; then
    cmake -S "$src/tests/portable" -B "$dir" -DOTDF_SOURCE="$src" "${launcher[@]}" -DCMAKE_BUILD_TYPE=Release \
      -DOTDF_PORTABLE=ON "-DOTDF_PORTABLE_ARCH=$3" -DOTDF_WERROR=ON > "$dir.configure.log"
  else
    cmake -S "$src/tests/portable" -B "$dir" -DOTDF_SOURCE="$src" "${launcher[@]}" -DCMAKE_BUILD_TYPE=Release \
      -DOTDF_PORTABLE=OFF -DOTDF_NATIVE=OFF "-DCMAKE_CXX_FLAGS=$3" -DOTDF_WERROR=ON > "$dir.configure.log"
  fi
  cmake --build "$dir" -j1 > "$dir.build.log" 2>&1 || { cat "$dir.build.log"; return 1; }
  "$dir/portable_probe" > "$dir.out"
}
# Two builds at a time (one translation unit each): about 1 minute per build on a quiet core,
# seconds with a warm ccache.
build portable_sse2 ON "-march=x86-64" & p1=$!
build native_sse2 OFF "-march=x86-64" & p2=$!
wait $p1 && wait $p2
build portable_wide ON "$wide" & p1=$!
build native_wide OFF "$wide" & p2=$!
wait $p1 && wait $p2
for b in portable_sse2 portable_wide native_sse2 native_wide; do echo "== $b"; cat "$work/$b.out"; done

hash() { awk '/^hash /{print $2}' "$work/$1.out"; }
fail=0
if [[ $(hash portable_sse2) == "$(hash portable_wide)" ]]; then
  echo "PASS portable: SSE2 and '$wide' builds give the same hash $(hash portable_sse2)"
else
  echo "FAIL portable: SSE2 $(hash portable_sse2) != '$wide' $(hash portable_wide)"; fail=1
fi
if [[ $(hash native_sse2) != "$(hash native_wide)" ]]; then
  echo "PASS control: without OTDF_PORTABLE the hashes differ ($(hash native_sse2) vs $(hash native_wide))"
else
  echo "FAIL control: non-portable SSE2 and '$wide' builds agree, so the probe does not see the ISA"; fail=1
fi
grep -q "build_arithmetic=portable" "$work/portable_sse2.out" || { echo "FAIL: portable build not recorded"; fail=1; }
exit $fail

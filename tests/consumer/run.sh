#!/usr/bin/env bash
# Installs otdf into a scratch prefix and builds a tiny consumer with find_package(otdf).
set -euo pipefail
src=$1
work=$2
rm -rf "$work"
mkdir -p "$work"
cmake -S "$src" -B "$work/build" -DOTDF_BUILD_TESTS=OFF -DOTDF_BUILD_EXAMPLES=OFF \
      -DOTDF_BUILD_BENCHMARKS=OFF -DCMAKE_INSTALL_PREFIX="$work/prefix" > "$work/configure.log"
cmake --install "$work/build" > "$work/install.log"
test -f "$work/prefix/include/otdf/otdf.hpp"
cmake -S "$src/tests/consumer" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$work/prefix" > "$work/consumer.log"
cmake --build "$work/consumer" -j2 >> "$work/consumer.log"
"$work/consumer/consumer" | grep -q "^otdf 0.1.0"
"$work/consumer/consumer_hdf5" "$work/d.hdf5" | grep -q "^rows 4"
"$work/consumer/consumer_io" "$work/summary.json" | grep -q "^steps 7"
if [ -x "$work/consumer/consumer_mpi" ]; then  # built where MPI is found; a singleton run: one rank, every chunk
  "$work/consumer/consumer_mpi" | grep -q "^ranks 1 chunks 0..5"
fi
echo "consumer project built and ran against the installed otdf"
cmake -S "$src/tests/consumer/subdir" -B "$work/subdir" -DOTDF_SOURCE="$src" > "$work/subdir.log"
cmake --build "$work/subdir" -j2 >> "$work/subdir.log"
"$work/subdir/consumer" | grep -q "^otdf 0.1.0"
echo "add_subdirectory consumer built and ran"

#!/usr/bin/env bash
# Installs otdf into a scratch prefix and builds a tiny consumer with find_package(otdf).
set -euo pipefail
src=$1
work=$2
version=$(sed -n 's/.*version_string = "\(.*\)";/\1/p' "$src/include/otdf/version.hpp")
rm -rf "$work"
mkdir -p "$work"
cmake -S "$src" -B "$work/build" -DOTDF_BUILD_TESTS=OFF -DOTDF_BUILD_EXAMPLES=OFF \
      -DOTDF_BUILD_BENCHMARKS=OFF -DCMAKE_INSTALL_PREFIX="$work/prefix" > "$work/configure.log"
cmake --install "$work/build" > "$work/install.log"
test -f "$work/prefix/include/otdf/otdf.hpp"
cmake -S "$src/tests/consumer" -B "$work/consumer" -DCMAKE_PREFIX_PATH="$work/prefix" > "$work/consumer.log"
cmake --build "$work/consumer" -j2 >> "$work/consumer.log"
"$work/consumer/consumer" | grep -q "^otdf $version"
"$work/consumer/consumer" | grep -q "^return -0.968750"  # a policy on its own environment, core target only
"$work/consumer/consumer_hdf5" "$work/d.hdf5" | grep -q "^rows 4"
"$work/consumer/consumer_io" "$work/summary.json" | grep -q "^steps 7"
if [ -x "$work/consumer/consumer_mpi" ]; then  # built where MPI is found; a singleton run: one rank, every chunk
  "$work/consumer/consumer_mpi" | grep -q "^ranks 1 chunks 0..5"
fi
echo "consumer project built and ran against the installed otdf"
cmake -S "$src/tests/consumer/subdir" -B "$work/subdir" -DOTDF_SOURCE="$src" > "$work/subdir.log"
cmake --build "$work/subdir" -j2 >> "$work/subdir.log"
"$work/subdir/consumer" | grep -q "^otdf $version"
echo "add_subdirectory consumer built and ran"

# An install without a component (mujoco disabled at configure): asked for as REQUIRED it is
# named in the error; asked for as OPTIONAL the package is found without it.
cmake -S "$src" -B "$work/build-nomujoco" -DOTDF_BUILD_TESTS=OFF -DOTDF_BUILD_EXAMPLES=OFF -DOTDF_BUILD_BENCHMARKS=OFF \
      -DOTDF_REQUIRE_COMPONENTS=OFF -DCMAKE_DISABLE_FIND_PACKAGE_mujoco=ON -DCMAKE_INSTALL_PREFIX="$work/prefix-nomujoco" \
      > "$work/configure-nomujoco.log"
grep -q "otdf components: hdf5=ON mujoco=OFF" "$work/configure-nomujoco.log"
cmake --install "$work/build-nomujoco" > /dev/null
mkdir -p "$work/want-mujoco"
for mode in REQUIRED OPTIONAL; do
  if [ "$mode" = REQUIRED ]; then
    find='find_package(otdf REQUIRED COMPONENTS hdf5 mujoco)'
  else
    find='find_package(otdf REQUIRED COMPONENTS hdf5 OPTIONAL_COMPONENTS mujoco)
if(otdf_mujoco_FOUND OR NOT otdf_hdf5_FOUND)
  message(FATAL_ERROR "wrong components: mujoco ${otdf_mujoco_FOUND}, hdf5 ${otdf_hdf5_FOUND}")
endif()'
  fi
  printf 'cmake_minimum_required(VERSION 3.25)\nproject(want_mujoco LANGUAGES CXX)\n%s\n' "$find" > "$work/want-mujoco/CMakeLists.txt"
  rm -rf "$work/want-mujoco/b"
  if cmake -S "$work/want-mujoco" -B "$work/want-mujoco/b" -DCMAKE_PREFIX_PATH="$work/prefix-nomujoco" > "$work/want-$mode.log" 2>&1; then
    [ "$mode" = OPTIONAL ] || { echo "a missing REQUIRED component was accepted"; exit 1; }
  else
    [ "$mode" = REQUIRED ] || { cat "$work/want-$mode.log"; echo "an OPTIONAL missing component failed the package"; exit 1; }
    tr '\n' ' ' < "$work/want-$mode.log" | tr -s ' ' | grep -q "installed without the component(s) mujoco" ||
      { cat "$work/want-$mode.log"; echo "the missing component is not named"; exit 1; }
  fi
done
echo "a missing component is named when required and skipped when optional"

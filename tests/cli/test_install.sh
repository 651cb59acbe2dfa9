#!/usr/bin/env bash
# `cmake --install` of this build puts the headers, the CMake package files and the `otdf`
# program under the prefix, and the installed program runs (docs/guide.md, "Installing").
# Copies files only (no build): about a second.
set -uo pipefail
build=${OTDF_BINARY_DIR:?}
py=/usr/bin/python3
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

expect_exit 0 "cmake --install --prefix" cmake --install "$build" --prefix "$work/prefix"
check "headers and package files installed" test -f "$work/prefix/include/otdf/otdf.hpp" -a \
  -n "$(find "$work/prefix" -name otdfConfig.cmake)"
check "the otdf program installed in PREFIX/bin" test -x "$work/prefix/bin/otdf"
expect_exit 0 "the installed program runs" "$work/prefix/bin/otdf" --version
check "... and is this build's" cmp -s "$work/out.txt" <("${OTDF_BIN:?}/otdf" --version)
exit $fail

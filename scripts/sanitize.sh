#!/usr/bin/env bash
# The unit suite under AddressSanitizer + UndefinedBehaviorSanitizer, plus the bounded loader
# fuzz run and the replay of its regression inputs (docs/reliability.md, "Sanitizers" and
# "Fuzzing").
#
#   bash scripts/sanitize.sh [BUILD_DIR]        (default: build-asan)
#
# Configures a separate build (OTDF_SANITIZE=ON: tests, the otdf program that
# env_test_cli_replay runs, and the fuzz harnesses; no benchmarks), builds it with -j2 and runs
# every tests/<layer>/test_*.cpp executable and every fuzz test with ctest. Any ASan, LSan or
# UBSan report aborts the test that made it, so the script fails.
# The shell-driven cli_* tests, the official-trace checker and the consumer build are left to
# the normal build (they test the program's behaviour, not memory safety, and take long).
# ccache is used when installed (CCACHE_DISABLE=1 turns it off).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-asan}
jobs=${OTDF_SANITIZE_JOBS:-2}

launcher=()
if command -v ccache > /dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache); fi

# Debug: keeps assert() and Eigen's index checks on; OTDF_SANITIZE adds -O1 -g and the sanitizers.
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Debug -DOTDF_SANITIZE=ON -DOTDF_BUILD_FUZZ=ON \
  -DOTDF_BUILD_TESTS=ON -DOTDF_BUILD_EXAMPLES=ON -DOTDF_BUILD_BENCHMARKS=OFF "${launcher[@]}" > /dev/null
cmake --build "$build" -j"$jobs"

supp="$PWD/tests/sanitizers"
# halt_on_error / abort_on_error: the first report fails the test. detect_leaks: LSan at exit.
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:abort_on_error=1:strict_init_order=1:check_initialization_order=1:detect_stack_use_after_return=0:print_summary=1"
export UBSAN_OPTIONS="halt_on_error=1:abort_on_error=1:print_stacktrace=1:report_error_type=1:suppressions=$supp/ubsan.supp"
export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
# The unit suite: one executable per tests/<layer>/test_*.cpp, plus the fuzz tests (label fuzz).
(cd "$build" && ctest --output-on-failure -j"$jobs" -R '^(core|ot|nn|behavior|rl|data|algo|env|fuzz)_')

#!/usr/bin/env bash
# The unit suite under AddressSanitizer + UndefinedBehaviorSanitizer, plus the bounded loader
# fuzz run and the replay of its regression inputs (docs/reliability.md, "Sanitizers" and
# "Fuzzing").
#
#   bash scripts/sanitize.sh [BUILD_DIR]        (default: build-asan)
#
# Configures a separate build (OTDF_SANITIZE=ON, Debug so assert() and Eigen's index checks
# stay on; tests and the fuzz harnesses; no benchmarks, no programs), builds the suite's
# targets with -j2 and runs them with ctest. Any ASan, LSan or UBSan report aborts the test that
# made it, so the script fails.
#
# The suite: every tests/<layer>/test_*.cpp unit test except the five listed below
# (each repeats code another test runs, or needs the otdf program), plus the five loader fuzz
# harnesses. tests/sanitizers/check_coverage.py then checks, from the compiler's dependency
# files, that the built targets compile every header under include/otdf (it fails otherwise),
# so the subset still covers the whole library. The shell-driven cli_* tests, the official-trace
# checker and the consumer build run in the normal build only.
# ccache is used when installed (CCACHE_DISABLE=1 turns it off).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-asan}
jobs=${OTDF_SANITIZE_JOBS:-2}

launcher=()
if command -v ccache > /dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache); fi

# Debug: keeps assert() and Eigen's index checks on; OTDF_SANITIZE adds -O1 -g and the sanitizers.
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Debug -DOTDF_SANITIZE=ON -DOTDF_BUILD_FUZZ=ON \
  -DOTDF_BUILD_TESTS=ON -DOTDF_BUILD_EXAMPLES=OFF -DOTDF_BUILD_BENCHMARKS=OFF "${launcher[@]}" > /dev/null

# The suite's targets (tests/CMakeLists.txt, otdf_sanitizer_suite) are every unit test but
#   env_test_replay_data_{ant,hopper,walker2d}: the same replay code as ..._halfcheetah, other data
#   ot_test_sinkhorn_pot: the same Sinkhorn code as ot_test_sinkhorn, against a Python oracle
#   env_test_cli_replay: runs the otdf program (the CLI is exercised by the cli_* tests)
# plus the five fuzz harnesses; the coverage check proves no header is lost.
cmake --build "$build" -j"$jobs" --target otdf_sanitizer_suite
mapfile -t targets < "$build/sanitizer_targets.txt"
mapfile -t tests < "$build/sanitizer_tests.txt"
python3 tests/sanitizers/check_coverage.py . "$build" "${targets[@]}"

supp="$PWD/tests/sanitizers"
# halt_on_error / abort_on_error: the first report fails the test. detect_leaks: LSan at exit.
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:abort_on_error=1:strict_init_order=1:check_initialization_order=1:detect_stack_use_after_return=0:print_summary=1"
export UBSAN_OPTIONS="halt_on_error=1:abort_on_error=1:print_stacktrace=1:report_error_type=1:suppressions=$supp/ubsan.supp"
export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
regex="^($(IFS='|'; echo "${tests[*]}"))\$|^fuzz_"
fuzz=$(grep -c '^fuzz_' "$build/sanitizer_targets.txt" || true)
echo "sanitizer suite: ${#tests[@]} unit tests in ${#targets[@]} executables, $fuzz of them fuzz harnesses (bounded runs + regressions)"
(cd "$build" && ctest --output-on-failure -j"$jobs" -R "$regex")

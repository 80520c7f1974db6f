#!/usr/bin/env bash
# The C++ tests built with AddressSanitizer and UndefinedBehaviorSanitizer (Eigen's own
# asserts on), run on a reduced random count, then the planners' fuzz driver
# (tests/cpp/fuzz_planners.cpp) for a bounded time. Any report fails the run.
#   bash tests/sanitize.sh                                 # CI: 100 cases per test, 30 s of fuzzing
#   MODALBRAKE_FUZZ_SECONDS=3600 bash tests/sanitize.sh    # fuzz as long as asked
#   MODALBRAKE_SANITIZE_COUNT=2000 MODALBRAKE_FUZZ_SEED=7 bash tests/sanitize.sh
#   build/sanitize/tests/cpp/modalbrake_fuzz --case 123 7  # replay one random case
# Needs what tests/run_all.sh needs; the build goes to build/sanitize.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build/sanitize"
generator=()
command -v ninja >/dev/null && generator=(-G Ninja)
sanitizers="-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer"

echo "== C++ tests under ASan and UBSan =="
cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Debug -DMODALBRAKE_BUILD_TESTS=ON \
  -DCMAKE_CXX_FLAGS_DEBUG="-O0 -g1" -DCMAKE_CXX_FLAGS="$sanitizers" \
  -DCMAKE_EXE_LINKER_FLAGS="$sanitizers" >/dev/null
cmake --build "$build" --parallel 2 --target modalbrake_tests modalbrake_fuzz

export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
MODALBRAKE_TEST_COUNT="${MODALBRAKE_SANITIZE_COUNT:-100}" "$build/tests/cpp/modalbrake_tests" --gtest_brief=1

echo "== fuzz: the three planners =="
"$build/tests/cpp/modalbrake_fuzz" "${MODALBRAKE_FUZZ_SECONDS:-30}" "${MODALBRAKE_FUZZ_SEED:-1}"

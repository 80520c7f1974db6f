#!/usr/bin/env bash
# Runs every test: the C++ core (GoogleTest via ctest, and the C++ examples), then the
# Python package (pytest, which also runs the Python examples). Extra arguments go to
# pytest, e.g. `bash tests/run_all.sh --count 100000`; MODALBRAKE_TEST_COUNT sets the
# C++ random-test count (default 2000).
# Needs: cmake, a C++17 compiler, GoogleTest (Debian: libgtest-dev), Eigen (Debian
# libeigen3-dev or PyPI cmeel-eigen), and the package installed (`pip install ".[test]"`).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$root/build/tests"
generator=()
command -v ninja >/dev/null && generator=(-G Ninja)

echo "== C++ tests =="
cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release \
  -DMODALBRAKE_BUILD_TESTS=ON -DMODALBRAKE_BUILD_EXAMPLES=ON >/dev/null
cmake --build "$build" --parallel
ctest --test-dir "$build" --output-on-failure
bash "$root/tests/sanitize.sh"

echo "== Python tests =="
cd "$root"
python -m pytest tests/python "$@"

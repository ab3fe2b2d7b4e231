#!/usr/bin/env bash
# The whole test suite: builds and installs the package into a virtual environment, then runs
# the C++ tests (GoogleTest via ctest) and the Python tests (pytest, against the installed package).
# Prerequisites: Python 3.11, a C++17 compiler, CMake >= 3.18, GoogleTest (Debian: libgtest-dev).
set -euo pipefail
cd "$(dirname "$0")/.."

venv=${PREGME_VENV:-.venv}
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
py="$(cd "$venv" && pwd)/bin/python"
"$py" -m pip install -q --upgrade pip
"$py" -m pip install -q ".[test,ray,tune,video,fuzz,px4]"

echo "== C++ tests (ctest)"
cmake -S . -B build/cpp-tests -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DPREGME_BUILD_TESTS=ON -DPREGME_BUILD_PYTHON=OFF -DPython_EXECUTABLE="$py" >/dev/null
cmake --build build/cpp-tests -j "$(nproc)"
ctest --test-dir build/cpp-tests --output-on-failure --no-tests=error -j "$(nproc)"

echo "== Python tests (pytest)"
MPLBACKEND=Agg "$py" -m pytest -n "$(nproc)" -p no:cacheprovider "$@"

#!/usr/bin/env bash
# The whole test suite: builds and installs the package into a virtual environment, then runs
# the C++ tests (GoogleTest via ctest) and the Python tests (pytest, against the installed package).
# Prerequisites: Python 3.11, a C++17 compiler, CMake >= 3.18, GoogleTest (Debian: libgtest-dev).
# Arguments go to pytest: `bash scripts/test.sh -m "not slow"` is the quick tier (docs/testing.md).
set -euo pipefail
cd "$(dirname "$0")/.."

venv=${PREGME_VENV:-.venv}
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
py="$(cd "$venv" && pwd)/bin/python"
# ccache, where installed, turns a rebuild of unchanged C++ (a fresh clone, the second venv of .ci/run) into hits.
if command -v ccache >/dev/null; then
  export CMAKE_CXX_COMPILER_LAUNCHER=ccache CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD}  # another clone hits too
fi
"$py" -m pip install -q --upgrade pip
# The build tools (pyproject.toml's build-system.requires) into the venv, then pregme built without
# build isolation: the build directory sees the same tools at the same paths every time, so a rerun
# rebuilds only what changed (an isolated build has new temporary paths and rebuilds everything).
mapfile -t build_requires < <("$py" -c 'import tomllib; print(*tomllib.load(open("pyproject.toml", "rb"))["build-system"]["requires"], sep="\n")')
"$py" -m pip install -q "${build_requires[@]}"
"$py" -m pip install -q --no-build-isolation ".[test,ray,tune,video,fuzz,px4]"

echo "== C++ tests (ctest)"
cmake -S . -B build/cpp-tests -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DPREGME_BUILD_TESTS=ON -DPREGME_BUILD_PYTHON=OFF -DPython_EXECUTABLE="$py" >/dev/null
cmake --build build/cpp-tests -j "$(nproc)"
ctest --test-dir build/cpp-tests --output-on-failure --no-tests=error -j "$(nproc)"

echo "== Python tests (pytest), MuJoCo $("$py" -c 'import mujoco; print(mujoco.__version__)')"
MPLBACKEND=Agg "$py" -m pytest -n "$(nproc)" -p no:cacheprovider "$@"

#!/usr/bin/env bash
# Instructions per update of each C++ controller under callgrind (repeatable, unlike wall time).
# Runs benchmarks/baselines_bench.cpp's binary twice per controller (N1 and N2 updates, one repeat)
# and reports (Ir(N2) - Ir(N1)) / (N2 - N1), so set-up and input generation cancel out.
#   usage: benchmarks/baselines_callgrind.sh [build dir]   (default build/bench)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/bench}
if [ ! -x "$build/baselines_bench" ]; then
  cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DPREGME_BUILD_TESTS=ON -DPREGME_BUILD_PYTHON=OFF \
    -DPython_EXECUTABLE="${PYTHON:-$PWD/.venv/bin/python}" >/dev/null
  cmake --build "$build" --target baselines_bench -j1 >/dev/null
fi
n1=2000
n2=22000
ir() {  # total instructions of one run
  valgrind --tool=callgrind --callgrind-out-file=/dev/null "$build/baselines_bench" "$1" "$2" 1 2>&1 >/dev/null |
    sed -n 's/.*Collected : \([0-9]*\).*/\1/p'
}
printf "%-8s %14s\n" ctrl "instr/update"
for c in pregme px4 indi; do
  a=$(ir "$c" "$n1")
  b=$(ir "$c" "$n2")
  printf "%-8s %14.0f\n" "$c" "$(echo "($b - $a) / ($n2 - $n1)" | bc -l)"
done

#!/usr/bin/env bash
# Instructions per full PreGME update under callgrind (repeatable, unlike wall time).
# Builds the C++ benchmark in build/core-bench (Release), runs it under callgrind with two update
# counts and prints (Ir(N2) − Ir(N1)) / (N2 − N1), which cancels start-up and printing.
# Both scalar types run in each process, so the figure is float + double together; the per-type
# split is printed from callgrind's per-function totals of PreGMEController<S>::update.
set -euo pipefail
cd "$(dirname "$0")/.."
py=${PYTHON:-$PWD/.venv/bin/python}
cmake -S . -B build/core-bench -G Ninja -DCMAKE_BUILD_TYPE=Release -DPREGME_BUILD_TESTS=ON \
  -DPREGME_BUILD_PYTHON=OFF -DPython_EXECUTABLE="$py" >/dev/null
cmake --build build/core-bench --target core_update_bench -j1 >/dev/null
out=$(mktemp -d)
n1=2000 n2=12000
for n in $n1 $n2; do
  valgrind --tool=callgrind --callgrind-out-file="$out/cg.$n" build/core-bench/core_update_bench "$n" >/dev/null 2>"$out/log.$n"
done
ir() { callgrind_annotate "$1" 2>/dev/null | awk '/PROGRAM TOTALS/ {gsub(",", "", $1); print $1}'; }
i1=$(ir "$out/cg.$n1"); i2=$(ir "$out/cg.$n2")
echo "callgrind: $(( (i2 - i1) / (n2 - n1) )) instructions per update (float + double, one of each)"
for t in double float; do
  fn=$(callgrind_annotate --inclusive=yes "$out/cg.$n2" 2>/dev/null | grep -m1 "PreGMEController<$t>::update" | awk '{gsub(",", "", $1); print $1}') 
  fn1=$(callgrind_annotate --inclusive=yes "$out/cg.$n1" 2>/dev/null | grep -m1 "PreGMEController<$t>::update" | awk '{gsub(",", "", $1); print $1}') 
  if [ -n "$fn" ] && [ -n "$fn1" ]; then
    echo "callgrind: $(( (fn - fn1) / (n2 - n1) )) instructions per update ($t, PreGMEController<$t>::update inclusive)"
  fi
done
rm -rf "$out"

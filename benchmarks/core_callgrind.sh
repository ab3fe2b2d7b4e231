#!/usr/bin/env bash
# Instructions per full PreGME update under callgrind (repeatable, unlike wall time).
# Builds the C++ benchmark in build/core-bench (Release), runs it under callgrind with two update
# counts and prints (Ir(N2) − Ir(N1)) / (N2 − N1), which cancels start-up and printing.
# The process also runs a crude plant and both scalar types, so the per-update controller cost is
# taken from callgrind's inclusive count of controllerUpdate<S> (the controller call alone).
# Measured (instruction counts do not depend on load): landed before issues 11/15 4496 (double) /
# 3892 (float) per update; the cheaper update (issue 15 item 2: ESO warm start, vector attitude
# terms, shared exponentials) 2914 / 2720; with the actuator-limit pieces of issue 11 on top (the
# thrust-vector limit every position tick, the feasible-c search at each manoeuvre restart, here one
# per 4000 updates) 3070 / 2864 on the merged main; the second cost pass of issue 15 item 2
# (attitude error and ω_d from quaternions, decay clocks instead of exponentials per tick, the
# observers' e^{−|e|} from its last value, factors kept until their inputs change; golden run:
# tests/test_core_golden.py) 2127 / 2149, against 1425 for our PX4 cascade
# (benchmarks/baselines_callgrind.sh): 1.49x in double. Every controller templated on the rotor
# count N (issue 22; the N = 4 instance measured here): 2136 / 2166 at 00c8162 and after (+0.0 %).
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
echo "callgrind: $(( (i2 - i1) / (n2 - n1) )) instructions per loop step (whole process: float and double controllers, plant)"
incl() { callgrind_annotate --inclusive=yes "$1" 2>/dev/null |
  awk -v pat="controllerUpdate<$2>" 'index($0, pat) && !done {gsub(",", "", $1); print $1; done = 1}'; }
for t in double float; do
  fn=$(incl "$out/cg.$n2" "$t"); fn1=$(incl "$out/cg.$n1" "$t")
  echo "callgrind: $(( (fn - fn1) / (n2 - n1) )) instructions per controller update ($t)"
done
rm -rf "$out"

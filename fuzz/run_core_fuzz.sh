#!/usr/bin/env bash
# Fuzz the C++ controller core under AddressSanitizer + UndefinedBehaviorSanitizer.
#
#   bash fuzz/run_core_fuzz.sh SECONDS [SEED]
#
# With clang++ (and its libFuzzer) on PATH: a coverage-guided libFuzzer run of fuzz/core_fuzz.cpp,
# crash files in build/fuzz/artifacts/. With g++ only (Debian's default): fuzz/driver.cpp feeds the
# same target random inputs (no coverage guidance). Either way the run fails (non-zero exit) on a
# finding: a sanitizer report, or a NaN/inf/out-of-range command (the target aborts).
# Needs: a C++17 compiler with the sanitizers (g++ or clang++), and Eigen (cmeel-eigen in the venv).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
seed=${2:-1}
py=${PREGME_PYTHON:-.venv/bin/python}
eigen=$("$py" -c "import sys, pathlib; print(next(str(p / 'cmeel.prefix/include/eigen3') for p in map(pathlib.Path, sys.path) if (p / 'cmeel.prefix/include/eigen3').is_dir()))")
out=build/fuzz
mkdir -p "$out/artifacts"
flags=(-std=c++17 -O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all
       -DEIGEN_MPL2_ONLY -Icpp/include -Icpp/tests -isystem "$eigen")
export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
if [ "${PREGME_FUZZ_LIBFUZZER:-auto}" != "off" ] && command -v clang++ >/dev/null &&
   echo 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long){return 0;}' |
   clang++ -fsanitize=fuzzer -x c++ - -o "$out/probe" 2>/dev/null; then
  bin="$out/core_fuzz_libfuzzer"
  [ "$bin" -nt fuzz/core_fuzz.cpp ] && [ "$bin" -nt cpp/include/pregme/controller.hpp ] &&
    [ "$bin" -nt cpp/tests/paper_vehicle.hpp ] ||
    clang++ "${flags[@]}" -fsanitize=fuzzer fuzz/core_fuzz.cpp -o "$bin"
  mkdir -p "$out/corpus"
  "$bin" -max_total_time="$seconds" -seed="$seed" -artifact_prefix="$out/artifacts/" -print_final_stats=1 "$out/corpus"
else
  bin="$out/core_fuzz_driver"
  newest=$(ls -t fuzz/core_fuzz.cpp fuzz/driver.cpp cpp/include/pregme/*.hpp cpp/tests/paper_vehicle.hpp | head -1)
  if ! { [ -x "$bin" ] && [ "$bin" -nt "$newest" ]; }; then
    # One object per file, so that ccache can reuse each; -g would tie its entries to this directory.
    launcher=(); command -v ccache >/dev/null && launcher=(env CCACHE_NOHASHDIR=1 ccache)
    for src in core_fuzz driver; do "${launcher[@]}" g++ "${flags[@]}" -c "fuzz/$src.cpp" -o "$out/$src.o"; done
    g++ "${flags[@]}" "$out/core_fuzz.o" "$out/driver.o" -o "$bin"
  fi
  "$bin" "$seconds" "$seed"
fi

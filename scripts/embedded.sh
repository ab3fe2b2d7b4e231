#!/usr/bin/env bash
# The Cortex-M7 firmware build in QEMU (embedded/firmware.py): records a trial, builds pregme, px4
# and indi for mps2-an500 in float and double, runs each under -icount, compares every output with
# the host's double core, and prints flash, RAM, stack and instructions per update.
# Needs: gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm (Debian), and .venv (scripts/test.sh makes it).
set -euo pipefail
cd "$(dirname "$0")/.."
py=.venv/bin/python
[ -x "$py" ] || { python3 -m venv .venv && .venv/bin/pip install -q ".[test]"; }  # test: cmeel-eigen, the headers the build uses
exec "$py" embedded/firmware.py "$@"

#!/usr/bin/env bash
# Developers: (re)build the extension into .venv as an editable install. Serialised with a lock,
# so several terminals (or agents) can call it at once.
set -euo pipefail
cd "$(dirname "$0")/.."
venv=${PREGME_VENV:-.venv}
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
exec 9>/tmp/pregme-build.lock
flock 9
"$venv/bin/python" -m pip install -q scikit-build-core nanobind cmeel-eigen
"$venv/bin/python" -m pip install -q --no-build-isolation -e ".[test]" "$@"

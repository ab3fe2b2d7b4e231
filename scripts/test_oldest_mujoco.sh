#!/usr/bin/env bash
# The tests that touch MuJoCo directly (plant, model builder, compiled loop, runner equivalence,
# video, the version checks), on the oldest MuJoCo pregme supports (pyproject.toml's lower bound),
# in their own venv (.venv-mujoco3). Run after scripts/test.sh: a pregme._sim built there against
# the newest MuJoCo is the "other" one of tests/test_mujoco_versions.py. Arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."

venv=${PREGME_OLD_VENV:-.venv-mujoco3}
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
py="$(cd "$venv" && pwd)/bin/python"
if command -v ccache >/dev/null; then export CMAKE_CXX_COMPILER_LAUNCHER=ccache CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD}; fi
oldest=$("$py" -c 'import re, tomllib; deps = tomllib.load(open("pyproject.toml", "rb"))["project"]["dependencies"]; print(next(re.match(r"mujoco>=([0-9.]+)", d)[1] for d in deps if d.startswith("mujoco")))')
"$py" -m pip install -q --upgrade pip
mapfile -t build_requires < <("$py" -c 'import tomllib; print(*tomllib.load(open("pyproject.toml", "rb"))["build-system"]["requires"], sep="\n")')
"$py" -m pip install -q "${build_requires[@]}" "mujoco==$oldest"
# Its own build directory: the main venv's (build/<wheel tag>) is configured for the newest MuJoCo.
"$py" -m pip install -q --no-build-isolation -Cbuild-dir=build/mujoco-oldest ".[test,video]" "mujoco==$oldest"

other=${PREGME_VENV:-.venv}/bin/python
if [ -x "$other" ]; then
  PREGME_OTHER_MUJOCO_SIM=$("$other" -c 'import pregme._sim as s; print(s.__file__)' 2>/dev/null || true)
  export PREGME_OTHER_MUJOCO_SIM
fi
echo "== Python tests that touch MuJoCo (pytest), MuJoCo $("$py" -c 'import mujoco; print(mujoco.__version__)')"
MPLBACKEND=Agg "$py" -m pytest -n "$(nproc)" -p no:cacheprovider \
  tests/test_mujoco_versions.py tests/test_plant_physics.py tests/test_plant_scenes.py tests/test_plant_truth.py \
  tests/test_model_builder_loading.py tests/test_models_vehicle.py tests/test_model_error.py tests/test_esc_curve.py \
  tests/test_sim_compiled.py tests/test_perf_equivalence.py tests/test_runner_closed_loop.py \
  tests/test_experiments_video.py "$@"

"""The MuJoCo releases pregme supports (pregme.sim.mujoco_compat, docs/mujoco.md).

The installed MuJoCo's version is read through the compatibility module's branch for it, the pin in
pyproject.toml is the module's range, and a ``pregme._sim`` built against another real MuJoCo
(``PREGME_OTHER_MUJOCO_SIM``: its path, set by ``.ci/run`` for the run on the oldest 3.x) is never
flown: the Python runner flies the trial and says why.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import mujoco
import pytest

from pregme.sim import mujoco_compat as compat

ROOT = Path(__file__).resolve().parents[1]
OTHER_SIM = os.environ.get("PREGME_OTHER_MUJOCO_SIM", "")


def _installed() -> tuple[int, int, int]:
    return tuple(int(x) for x in mujoco.__version__.split(".")[:3])


def test_the_installed_version_is_read_through_its_own_numbering():
    v = _installed()
    number = mujoco.mj_version()
    if v >= (3, 5, 0):  # the semantic numbering
        assert number == v[0] * 1_000_000 + v[1] * 1000 + v[2]
    else:  # the digits run together
        assert number == int("".join(map(str, v)))
    assert compat.version_tuple(number) == compat.LOADED == v
    assert compat.version_text(number) == mujoco.__version__
    assert compat.OLDEST <= v < compat.FIRST_UNSUPPORTED


@pytest.mark.parametrize("number, version", [(330, (3, 3, 0)), (331, (3, 3, 1)), (3_017_000, (3, 17, 0)),
                                             (4_002_000, (4, 2, 0)), (4_010_012, (4, 10, 12))])
def test_both_numberings_are_read(number, version):
    assert compat.version_tuple(number) == version


def test_the_pin_is_the_compatibility_module_s_range():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    text = ".".join(map(str, compat.OLDEST))
    pin = f"mujoco>={text},<{compat.FIRST_UNSUPPORTED[0]}"
    assert pin in project["project"]["dependencies"]
    assert pin in project["build-system"]["requires"]  # _sim builds against the same range


_FLY = """
import json, sys, pregme
pregme.__path__.insert(0, sys.argv[1])  # this pregme._sim first
from pregme.sim.runner import run_trial
r = run_trial("circle", "pregme", seed=0, duration_s=0.05)
print(json.dumps([r.info["runner"], r.info.get("runner_note", ""), r.status.name]))
"""


@pytest.mark.skipif(not OTHER_SIM, reason="PREGME_OTHER_MUJOCO_SIM (a pregme._sim built against another "
                                          "MuJoCo) is not set; .ci/run sets it")
@pytest.mark.parametrize("its_library", ["gone", "still-installed"])
def test_a_sim_module_built_against_another_mujoco_falls_back_to_the_python_runner(tmp_path, its_library):
    """Installed where pregme installs it, the module finds its MuJoCo at ``$ORIGIN/../mujoco``:
    gone (the other release was replaced), it does not load; still installed, it loads but the
    versions differ. Either way the trial flies in Python and ``runner_note`` says why."""
    other = Path(OTHER_SIM)
    here = tmp_path / "pregme"
    here.mkdir()
    shutil.copy(other, here / other.name)
    if its_library == "still-installed":
        (tmp_path / "mujoco").symlink_to(other.parent.parent / "mujoco")
    out = subprocess.run([sys.executable, "-c", _FLY, str(here)], capture_output=True, text=True,
                         timeout=300, check=True)
    runner, note, status = json.loads(out.stdout.strip().splitlines()[-1])
    assert (runner, status) == ("python", "OK")
    if its_library == "gone":
        assert note.startswith("pregme._sim is not built or does not load (libmujoco"), note
    else:
        m = re.fullmatch(r"pregme._sim was built against MuJoCo (\S+) but (\S+) is loaded; "
                         r"reinstall pregme to rebuild it", note)
        assert m and m[2] == mujoco.__version__ and m[1] != m[2], note

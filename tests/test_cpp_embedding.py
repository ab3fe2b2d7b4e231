"""The C++ core as a user embeds it: `cmake --install` gives headers and a CMake package, and the
example in examples/cpp builds against it with find_package(pregme) and runs."""

from __future__ import annotations

import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _cmake() -> list[str]:
    exe = shutil.which("cmake")
    if exe is None:
        pytest.fail("cmake is not on PATH: the C++ parts of the suite need it (README, prerequisites)")
    return [exe] + (["-G", "Ninja"] if shutil.which("ninja") else [])


def _eigen_prefixes() -> list[str]:
    return [str(p / "cmeel.prefix") for p in map(pathlib.Path, sys.path) if (p / "cmeel.prefix").is_dir()]


def _run(cmd: list[str]) -> str:
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"{' '.join(cmd)}\n{done.stdout}\n{done.stderr}"
    return done.stdout


@pytest.mark.slow
def test_installed_core_builds_and_runs_the_example(tmp_path):
    cmake = _cmake()
    prefix = tmp_path / "prefix"
    _run(cmake + ["-S", str(ROOT), "-B", str(tmp_path / "core"), "-DPREGME_BUILD_PYTHON=OFF",
                  f"-DPython_EXECUTABLE={sys.executable}"])
    _run([cmake[0], "--install", str(tmp_path / "core"), "--prefix", str(prefix)])
    assert (prefix / "include" / "pregme" / "controller.hpp").is_file()
    assert (prefix / "lib" / "cmake" / "pregme" / "pregmeConfig.cmake").is_file()

    search = ";".join([str(prefix)] + _eigen_prefixes())
    _run(cmake + ["-S", str(ROOT / "examples" / "cpp"), "-B", str(tmp_path / "example"),
                  "-DCMAKE_BUILD_TYPE=Release", f"-DCMAKE_PREFIX_PATH={search}"])
    _run([cmake[0], "--build", str(tmp_path / "example")])
    out = _run([str(tmp_path / "example" / "pregme_loop")])  # exits 1 if the checks below fail
    assert "(sum 77.783, weight 77.783)" in out
    assert "kPositionStale set" in out


def test_the_python_package_carries_no_c_plus_plus_headers():
    """The wheel build (scikit-build-core) skips the core's install rules: no include/ beside it."""
    import pregme

    site = pathlib.Path(pregme.__file__).resolve().parents[1]
    assert not (site / "include" / "pregme").exists()

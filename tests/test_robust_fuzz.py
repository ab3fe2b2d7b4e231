"""CI fuzz smoke (about a minute in all): every controller through the bindings under atheris, and
the C++ core under AddressSanitizer + UndefinedBehaviorSanitizer (fuzz/run_core_fuzz.sh). Each fails
on a finding: an exception or a NaN/inf/out-of-range command, or a sanitizer report. Longer runs
and their numbers: fuzz/README.md."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FUZZ = ROOT / "fuzz"


@pytest.mark.slow
def test_every_controller_survives_atheris_fuzzing_through_the_bindings(tmp_path):
    pytest.importorskip("atheris", reason="the 'fuzz' extra (pip install .[fuzz]); scripts/test.sh installs it")
    proc = subprocess.run(
        [sys.executable, str(FUZZ / "fuzz_controllers.py"), "-max_total_time=15", "-seed=1", "-max_len=4096",
         "-len_control=0", f"-artifact_prefix={tmp_path}/", "-rss_limit_mb=4096"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-6000:]
    assert "Done" in proc.stderr, proc.stderr[-2000:]
    assert not list(tmp_path.glob("crash-*"))


@pytest.mark.skipif(shutil.which("g++") is None and shutil.which("clang++") is None,
                    reason="needs a C++ compiler with the sanitizers")
@pytest.mark.slow
def test_the_core_survives_sanitizer_fuzzing():
    env = dict(os.environ, PREGME_PYTHON=sys.executable)
    proc = subprocess.run(["bash", str(FUZZ / "run_core_fuzz.sh"), "15", "1"], capture_output=True, text=True,
                          timeout=600, cwd=ROOT, env=env)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-6000:]
    assert "findings: 0" in out or "Done" in out, out[-2000:]

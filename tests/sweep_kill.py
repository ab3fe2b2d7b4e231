"""Kill a running sweep mid-way, resume it, and check the result: the harness that the sweep tests
(test_experiments_sweep.py, test_robust_sweep_resume.py) share.

A sweep runs as a separate Python process in its own session (``python -c SCRIPT ARGS...``), so
that killing its process group takes its workers with it, as a crash or an OOM kill would.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path


def stored_records(out: Path) -> list[Path]:
    """The ``record.json`` of every trial the sweep in ``out`` has finished and stored."""
    return list(Path(out).glob("trials/*/*/seed-*/record.json"))


def start_sweep(script: str, *args, **popen_kwargs) -> subprocess.Popen:
    """``python -c script args...`` in a new session (its process group id is its pid)."""
    return subprocess.Popen([sys.executable, "-c", script, *map(str, args)], start_new_session=True,
                            **popen_kwargs)


def wait_until_stored(proc: subprocess.Popen, out: Path, n: int, timeout_s: float) -> None:
    """Wait until ``n`` trials are stored in ``out``, failing if the sweep ends first or time runs out."""
    deadline = time.monotonic() + timeout_s
    while len(stored_records(out)) < n:
        assert proc.poll() is None, "the sweep ended before it could be killed"
        assert time.monotonic() < deadline, f"fewer than {n} trials were stored within {timeout_s} s"
        time.sleep(0.02)


def kill_sweep_midway(script: str, *args, out: Path, n_trials: int, timeout_s: float = 60.0,
                      min_stored: int = 2) -> dict[str, str]:
    """Run ``script`` (a sweep writing to ``out``), SIGKILL its process group once ``min_stored``
    trials are stored, and return what it had stored: ``{trial key: record.json text}``.

    Asserts that the kill landed mid-sweep: at least ``min_stored`` of the ``n_trials`` stored,
    not all of them.
    """
    out = Path(out)
    proc = start_sweep(script, *args)
    try:
        wait_until_stored(proc, out, min_stored, timeout_s)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    before = {p.parent.relative_to(out / "trials").as_posix(): p.read_text() for p in stored_records(out)}
    assert min_stored <= len(before) < n_trials, "the kill must land mid-sweep"
    return before


def check_resumed(records: list[dict], specs, out: Path, before: dict[str, str]) -> None:
    """After resuming: every spec's trial stored exactly once, no partial trial left, and the trials
    stored before the kill (``before``, from :func:`kill_sweep_midway`) kept as they were."""
    out = Path(out)
    assert sorted(r["key"] for r in records) == sorted(s.key for s in specs)
    assert len(stored_records(out)) == len(specs)  # each exactly once
    assert not list(out.glob("trials/*/*/.seed-*")), "no partial trial may remain"
    for key, text in before.items():  # trials finished before the kill were kept as they were
        assert (out / "trials" / key / "record.json").read_text() == text

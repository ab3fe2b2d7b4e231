"""One sweep per output folder, and SIGTERM/SIGINT end a sweep cleanly: no process left behind,
finished trials stored, the lock released, an exit status that says so, and a rerun that flies
only what was missing (synthetic trials, no simulator)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pregme.cli import main
from pregme.errors import ConfigError
from pregme.experiments.sweep import LOCK_NAME, TrialSpec, make_specs, output_lock, run_sweep
from pregme.experiments.synthetic import synthetic_trial

sys.path.insert(0, str(Path(__file__).parent))
from sweep_kill import start_sweep, stored_records, wait_until_stored  # noqa: E402

# A sweep as `pregme` runs one (pregme.cli.main: its exit status on a signal), of slow synthetic trials.
#: Trials of the plain sweep: 0.3 s each, long enough that a starved test process still signals it
#: midway (with 8, one run under heavy load saw the sweep end before the signal).
N_TRIALS = 24

_SWEEP = """
import sys
from pregme.cli import interrupted
from pregme.experiments import reproduce as rp
from pregme.experiments.sweep import TrialSpec, make_specs, run_sweep
from pregme.experiments.synthetic import synthetic_trial
out, ledger, backend, what = sys.argv[1:5]
slow = {"ledger_dir": ledger, "sleep_s": 0.3}
def fly():
    if what == "reproduce":
        rp.reproduce(out, n_trials=3, quick=True, scenarios=("circle",), extra=[("px4-slow", "px4", slow)],
                     trial_fn=synthetic_trial, backend=backend, workers=2, progress=False, ablation=False,
                     mismatch=False)
    else:
        specs = [TrialSpec(s.scenario, s.controller, s.seed, duration_s=1.0, controller_options=slow)
                 for s in make_specs(["circle"], ["px4"], N_TRIALS)]
        run_sweep(specs, out, trial_fn=synthetic_trial, backend=backend, workers=2, progress=False)
try:
    fly()
except KeyboardInterrupt as err:
    sys.exit(interrupted(what, err))  # as pregme.cli.main does
""".replace("N_TRIALS", str(N_TRIALS))


def _group_gone(pgid: int, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


def _live_pid() -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])


def test_a_second_sweep_into_a_held_folder_gets_one_line_and_exit_2(tmp_path, capsys):
    holder = _live_pid()
    try:
        (tmp_path / LOCK_NAME).write_text(f"{holder.pid} {os.uname().nodename} 2026-01-01T00:00:00\n")
        with pytest.raises(ConfigError, match=rf"is in use by another sweep \(pid {holder.pid} "):
            run_sweep(make_specs(["circle"], ["px4"], 1), tmp_path, trial_fn=synthetic_trial, backend="serial",
                      progress=False)
        assert main(["reproduce", "--quick", "--out", str(tmp_path), "--no-progress"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and str(tmp_path) in err and f"pid {holder.pid}" in err
        assert not stored_records(tmp_path)  # nothing flown
    finally:
        holder.kill()
        holder.wait()


def test_a_stale_lock_is_taken_over_with_a_note_and_released_after(tmp_path, capsys):
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    (tmp_path / LOCK_NAME).write_text(f"{gone.pid} {os.uname().nodename} 2026-01-01T00:00:00\n")
    records = run_sweep(make_specs(["circle"], ["px4"], 1), tmp_path, trial_fn=synthetic_trial, backend="serial",
                        progress=False)
    assert records[0]["status"] == "OK"
    note = capsys.readouterr().err
    assert f"(pid {gone.pid}" in note and "taking it over" in note
    assert not (tmp_path / LOCK_NAME).exists()  # released
    with output_lock(tmp_path):  # re-entrant in one process: a reproduce holds it around its sweeps
        run_sweep(make_specs(["circle"], ["px4"], 1), tmp_path, trial_fn=synthetic_trial, backend="serial",
                  progress=False)
        assert (tmp_path / LOCK_NAME).exists()
    assert not (tmp_path / LOCK_NAME).exists()


# SIGINT with the process backend: tests/test_experiments_sweep.py (Ctrl-C); same path as SIGTERM here.
@pytest.mark.parametrize("backend, sig", [("process", signal.SIGTERM), ("threads", signal.SIGTERM),
                                          ("serial", signal.SIGINT)])
def test_a_signalled_sweep_leaves_no_process_and_the_rerun_flies_only_what_was_missing(tmp_path, backend, sig):
    out, ledger = tmp_path / "out", tmp_path / "ledger"
    ledger.mkdir()
    code, stored = _signal_midway(out, ledger, backend, "sweep", sig)
    assert code == 128 + sig
    assert 1 <= len(stored) < N_TRIALS
    flown_before = len(list(ledger.iterdir()))  # one mark per execution, the interrupted ones included
    rerun = subprocess.run([sys.executable, "-c", _SWEEP, out, ledger, "serial", "sweep"], capture_output=True,
                           timeout=120)
    assert rerun.returncode == 0, rerun.stderr.decode()[-2000:]
    assert len(stored_records(out)) == N_TRIALS
    assert len(list(ledger.iterdir())) - flown_before == N_TRIALS - len(stored)  # only the missing ones flew


def test_sigterm_to_a_running_reproduce_takes_its_workers_along(tmp_path):
    out, ledger = tmp_path / "out", tmp_path / "ledger"
    ledger.mkdir()
    code, stored = _signal_midway(out, ledger, "process", "reproduce", signal.SIGTERM)
    assert code == 143 and 1 <= len(stored) < 15  # 5 controllers x 3 seeds on circle, cut short


def _signal_midway(out: Path, ledger: Path, backend: str, what: str, sig: int) -> tuple[int, set]:
    """Start the sweep, send ``sig`` to its main process once a trial is stored, and check that the whole
    process group (workers, resource tracker) is gone and the lock released; returns (exit status, stored)."""
    proc = start_sweep(_SWEEP, out, ledger, backend, what, stderr=subprocess.PIPE)
    try:
        wait_until_stored(proc, out, 1, timeout_s=60)
        os.kill(proc.pid, sig)  # the main process only, as `kill PID` does: it must take its workers along
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert b"interrupted" in err, err.decode()[-2000:]
    assert _group_gone(proc.pid, timeout_s=10), "a worker or the resource tracker outlived the sweep"
    assert not (out / LOCK_NAME).exists()
    return proc.returncode, {p.parent for p in stored_records(out)}

"""The Monte Carlo sweep: backends, storage, resume after a kill, failures recorded."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from pregme.errors import ConfigError
from pregme.experiments.sweep import (
    TRAINING_SEED_BASE,
    TrialSpec,
    evaluation_seeds,
    load_series,
    load_sweep,
    make_specs,
    run_sweep,
    training_seeds,
    trial_dir,
)
from pregme.experiments.synthetic import synthetic_trial
from sweep_kill import check_resumed, kill_sweep_midway, start_sweep, stored_records, wait_until_stored

TWO_BY_TWO = dict(scenarios=["circle"], controllers=["pregme", "px4"], n_trials=2)


def _specs(**opts):
    specs = make_specs(**TWO_BY_TWO, duration_s=1.0)
    return [TrialSpec(s.scenario, s.controller, s.seed, duration_s=s.duration_s, controller_options=opts)
            for s in specs]


def _check_complete(records, specs, out):
    assert [r["key"] for r in records] == [s.key for s in specs]
    assert all(r["status"] == "OK" for r in records)
    for spec, rec in zip(specs, records):
        assert Path(rec["dir"]) == trial_dir(out, spec)
        series = load_series(rec)
        assert series["err"].shape == (100, 3)
        assert rec["metrics"]["mean_err_cm"] == pytest.approx(
            100 * np.linalg.norm(series["err"], axis=1).mean())


def test_seed_ranges_are_disjoint_and_documented():
    assert evaluation_seeds(3) == [0, 1, 2]
    assert training_seeds(2) == [TRAINING_SEED_BASE, TRAINING_SEED_BASE + 1]
    assert max(evaluation_seeds(TRAINING_SEED_BASE - 1)) < min(training_seeds(1))


@pytest.mark.parametrize("bad", [0, -1, 2.5, True])
def test_trial_count_must_be_a_positive_integer(bad):
    with pytest.raises(ConfigError, match="trials="):
        evaluation_seeds(bad)


def test_bad_backend_and_duplicate_specs_are_refused(tmp_path):
    specs = _specs()
    with pytest.raises(ConfigError, match="backend='fibers'"):
        run_sweep(specs, tmp_path, trial_fn=synthetic_trial, backend="fibers", progress=False)
    with pytest.raises(ConfigError, match="duplicate"):
        run_sweep(specs + specs[:1], tmp_path, trial_fn=synthetic_trial, progress=False)
    with pytest.raises(ConfigError, match="duration_s=-1"):
        TrialSpec("circle", "pregme", 0, duration_s=-1)


def test_serial_sweep_stores_every_trial_once(tmp_path):
    specs = _specs()
    records = run_sweep(specs, tmp_path, trial_fn=synthetic_trial, backend="serial", progress=False)
    _check_complete(records, specs, tmp_path)
    assert len(load_sweep(tmp_path)) == 4
    # Same seed, same result: the second controller differs, the same spec rerun is identical.
    again = synthetic_trial(specs[0])
    np.testing.assert_array_equal(again.series["err"], load_series(records[0])["err"])


def test_process_backend_runs_two_by_two(tmp_path):
    specs = _specs()
    records = run_sweep(specs, tmp_path, trial_fn=synthetic_trial, backend="process", workers=2,
                        progress=False)
    _check_complete(records, specs, tmp_path)


@pytest.mark.ray
@pytest.mark.slow
def test_ray_backend_runs_two_by_two(tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        specs = _specs()
        records = run_sweep(specs, tmp_path, trial_fn=synthetic_trial, backend="ray", progress=False)
        _check_complete(records, specs, tmp_path)
    finally:
        ray.shutdown()


def test_finished_trials_are_not_rerun(tmp_path):
    ledger = tmp_path / "ledger"
    ledger.mkdir()
    specs = _specs(ledger_dir=str(ledger))
    run_sweep(specs[:2], tmp_path / "out", trial_fn=synthetic_trial, backend="serial", progress=False)
    run_sweep(specs, tmp_path / "out", trial_fn=synthetic_trial, backend="serial", progress=False)
    assert len(list(ledger.iterdir())) == 4


_KILLABLE_SWEEP = """
import sys
from pregme.experiments.sweep import TrialSpec, make_specs, run_sweep
from pregme.experiments.synthetic import synthetic_trial
out, ledger = sys.argv[1], sys.argv[2]
specs = [TrialSpec(s.scenario, s.controller, s.seed, duration_s=1.0,
                   controller_options={"ledger_dir": ledger, "sleep_s": 0.4})
         for s in make_specs(["circle", "setpoint"], ["pregme", "px4"], 2)]
run_sweep(specs, out, trial_fn=synthetic_trial, backend="process", workers=2, progress=False)
"""


def test_sweep_killed_midway_resumes_with_every_trial_exactly_once(tmp_path):
    out, ledger = tmp_path / "out", tmp_path / "ledger"
    ledger.mkdir()
    specs = [TrialSpec(s.scenario, s.controller, s.seed, duration_s=1.0,
                       controller_options={"ledger_dir": str(ledger), "sleep_s": 0.4})
             for s in make_specs(["circle", "setpoint"], ["pregme", "px4"], 2)]
    before = kill_sweep_midway(_KILLABLE_SWEEP, out, ledger, out=out, n_trials=len(specs), timeout_s=60)

    records = run_sweep(specs, out, trial_fn=synthetic_trial, backend="serial", progress=False)

    check_resumed(records, specs, out, before)
    runs = [m.name.split(".")[0] for m in ledger.iterdir()]
    for spec in specs:
        n = runs.count(spec.key.replace("/", "__"))
        # stored before the kill: ran once and never again; otherwise at most one interrupted run more
        assert (n == 1) if spec.key in before else (1 <= n <= 2), (spec.key, n)


def test_failures_are_recorded_and_do_not_stop_the_sweep(tmp_path):
    raising = _specs(fail="raise")
    records = run_sweep(raising, tmp_path / "a", trial_fn=synthetic_trial, backend="process",
                        workers=2, progress=False)
    by_seed = {r["spec"]["seed"]: r for r in records}
    assert len(records) == 4
    assert {r["status"] for r in records if r["spec"]["seed"] == 1} == {"ERROR"}
    assert "synthetic failure" in by_seed[1]["message"]
    assert by_seed[0]["status"] == "OK" and by_seed[0]["has_series"]
    assert load_series(by_seed[1]) == {}

    diverging = _specs(fail="diverge")
    records = run_sweep(diverging, tmp_path / "b", trial_fn=synthetic_trial, backend="serial",
                        progress=False)
    statuses = sorted(r["status"] for r in records)
    assert statuses == ["DIVERGED", "DIVERGED", "OK", "OK"]
    diverged = next(r for r in records if r["status"] == "DIVERGED")
    assert json.loads((Path(diverged["dir"]) / "summary.json").read_text())["status"] == "DIVERGED"
    assert load_series(diverged)["t"].size == 50


def test_a_trial_that_kills_its_worker_is_recorded_and_the_others_finish(tmp_path):
    specs = _specs(fail="die")  # seed 1 of each controller kills its own process
    records = run_sweep(specs, tmp_path, trial_fn=synthetic_trial, backend="process", workers=2,
                        progress=False)
    by = {(r["spec"]["controller"], r["spec"]["seed"]): r for r in records}
    for controller in ("pregme", "px4"):
        assert by[(controller, 0)]["status"] == "OK"
        assert by[(controller, 1)]["status"] == "ERROR"
        assert "worker process died" in by[(controller, 1)]["message"]
    assert len(load_sweep(tmp_path)) == 4


def test_resuming_with_other_settings_is_refused_not_mixed(tmp_path):
    run_sweep(_specs(), tmp_path, trial_fn=synthetic_trial, backend="serial", progress=False)
    longer = [TrialSpec(s.scenario, s.controller, s.seed, duration_s=2.0) for s in _specs()]
    with pytest.raises(ConfigError, match="other settings"):
        run_sweep(longer, tmp_path, trial_fn=synthetic_trial, backend="serial", progress=False)
    # the same settings resume without running anything
    assert len(run_sweep(_specs(), tmp_path, trial_fn=synthetic_trial, backend="serial", progress=False)) == 4


def test_every_record_names_the_code_it_ran_with(tmp_path):
    import pregme

    records = run_sweep(_specs()[:1], tmp_path, trial_fn=synthetic_trial, backend="serial", progress=False)
    code = records[0]["code"]
    assert code["version"] == pregme.__version__ and set(code) == {"version", "commit", "dirty", "source_sha256"}
    assert len(code["source_sha256"]) == 16  # the code is named even where there is no git


def test_ctrl_c_stops_a_sweep_at_once_and_keeps_what_finished(tmp_path):
    out, ledger = tmp_path / "out", tmp_path / "ledger"
    ledger.mkdir()
    # A shell's background jobs ignore SIGINT; restore what an interactive terminal gives Python.
    script = ("import signal; signal.signal(signal.SIGINT, signal.default_int_handler)\n"
              + _KILLABLE_SWEEP.replace('"sleep_s": 0.4', '"sleep_s": 0.4 if s.seed == 0 else 30.0'))
    proc = start_sweep(script, out, ledger, stderr=subprocess.DEVNULL)
    wait_until_stored(proc, out, 1, timeout_s=60)
    time.sleep(0.5)  # the 30-s trials are now running
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C sends to the terminal's process group
    start = time.monotonic()
    try:
        proc.wait(timeout=20)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert time.monotonic() - start < 20 and proc.returncode != 0
    assert 1 <= len(stored_records(out)) < 8

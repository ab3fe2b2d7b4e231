"""Sweeps share stored flights by their content key (pregme.experiments.sweep, "Shared flights"):
the same flight under another label, or in another sweep of a shared_flights() block, is flown once;
anything that changes the flight (seed, duration, options, vehicle) is flown again."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pregme.experiments import mismatch as mm
from pregme.experiments.sweep import (TrialSpec, describes_flights, flight_description, flight_key, load_series,
                                      run_real_trial, run_sweep, shared_flights)

FLOWN: list[str] = []


class _Result:
    def __init__(self, spec):
        self.status, self.message, self.sim_time_s = "OK", "", 1.0
        self.metrics = {"err": float(spec.seed) + (spec.duration_s or 0.0)}
        self._x = np.arange(5.0) * (spec.seed + 1)

    def summary(self):
        return {"err": self.metrics["err"]}

    def save(self, out_dir):
        np.savez_compressed(Path(out_dir) / "series.npz", x=self._x)


@describes_flights(flight_description)
def counted_trial(spec):
    FLOWN.append(spec.key)
    return _Result(spec)


def uncounted_description_trial(spec):  # no description: never shares
    FLOWN.append(spec.key)
    return _Result(spec)


@pytest.fixture(autouse=True)
def _clear():
    FLOWN.clear()


def _sweep(specs, out, fn=counted_trial):
    return run_sweep(specs, out, trial_fn=fn, backend="serial", progress=False)


def test_the_same_flight_under_two_labels_is_flown_once(tmp_path):
    a = TrialSpec("circle", "pregme", 3, label="pregme")
    b = TrialSpec("circle", "pregme", 3, label="pregme~full")
    ra, rb = _sweep([a, b], tmp_path)
    assert FLOWN == [a.key]
    assert rb["key"] == b.key and rb["spec"]["label"] == "pregme~full"
    assert rb["shared_from"] == ra["dir"] and rb["metrics"] == ra["metrics"]
    np.testing.assert_array_equal(load_series(rb)["x"], load_series(ra)["x"])
    _sweep([a, b], tmp_path)  # resumes: both stored, their specs match
    assert FLOWN == [a.key]


def test_sweeps_of_a_shared_block_reuse_each_other_s_flights_across_directories(tmp_path):
    first = [TrialSpec("circle", "pregme", s) for s in (0, 1)]
    again = [TrialSpec("circle", "pregme", s, label="base") for s in (0, 1, 2)]
    with shared_flights() as share:
        _sweep(first, tmp_path / "main")
        records = _sweep(again, tmp_path / "ablation")
    assert FLOWN == [s.key for s in first] + [again[2].key]
    assert [r.get("shared_from") is not None for r in records] == [True, True, False]
    assert [(s["desc"], s["trials"], s["flown"], s["shared"]) for s in share.sweeps] == [
        ("trials", 2, 2, 0), ("trials", 3, 1, 2)]
    line = share.timing_line(10.0)
    assert line.startswith("time per section: trials ") and "(3 trials: 1 flown, 2 shared)" in line
    assert line.endswith("total 10 s")
    FLOWN.clear()
    _sweep([TrialSpec("circle", "pregme", 0, label="other")], tmp_path / "outside")  # no block: flown
    assert FLOWN == ["circle/other/seed-000000"]


@pytest.mark.parametrize("change", [dict(seed=4), dict(duration_s=2.0), dict(controller_options={"k": 1.0}),
                                    dict(scenario="setpoint"), dict(controller="px4")])
def test_anything_that_changes_the_flight_is_flown_again(tmp_path, change):
    base = dict(scenario="circle", controller="pregme", seed=3)
    a = TrialSpec(**base, label="a")
    b = TrialSpec(**{**base, **change}, label="b")
    assert flight_key(a, counted_trial) != flight_key(b, counted_trial)
    _sweep([a, b], tmp_path)
    assert FLOWN == [a.key, b.key]


def test_a_trial_function_that_does_not_describe_its_flights_never_shares(tmp_path):
    specs = [TrialSpec("circle", "pregme", 0, label=name) for name in ("a", "b")]
    assert flight_key(specs[0], uncounted_description_trial) is None
    with shared_flights():
        _sweep(specs, tmp_path, uncounted_description_trial)
    assert FLOWN == [s.key for s in specs]


def test_the_model_error_sweep_s_nominal_plant_is_the_default_trial_s_flight():
    spec = TrialSpec("circle", "pregme", 2)
    nominal = TrialSpec("circle", "pregme", 2, label=f"pregme{mm.SEP}nominal")
    heavy = TrialSpec("circle", "pregme", 2, label=f"pregme{mm.SEP}arm-mass=1.5")
    assert flight_key(nominal, mm.mismatch_trial) == flight_key(spec, run_real_trial)
    assert flight_key(heavy, mm.mismatch_trial) != flight_key(spec, run_real_trial)
    assert mm.trial_vehicle(heavy) == "paper:arm-mass=1.5"


def test_a_copy_of_a_flight_that_raised_is_flown_itself(tmp_path):
    calls = []

    @describes_flights(flight_description)
    def raises_once(spec):
        calls.append(spec.label)
        if len(calls) == 1:
            raise RuntimeError("a lost worker")
        return _Result(spec)

    a, b = TrialSpec("circle", "pregme", 0, label="a"), TrialSpec("circle", "pregme", 0, label="b")
    ra, rb = _sweep([a, b], tmp_path, raises_once)
    assert calls == ["a", "b"] and ra["status"] == "ERROR" and rb["status"] == "OK" and "shared_from" not in rb
    assert json.loads((Path(rb["dir"]) / "record.json").read_text())["key"] == b.key

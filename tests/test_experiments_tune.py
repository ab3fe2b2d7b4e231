"""The CMA-ES search: feasibility first, training seeds only, reproducible, resumable, loadable output."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("cma")

from pregme.control import check_conditions, load_config  # noqa: E402
from pregme.experiments.sweep import TRAINING_SEED_BASE, load_sweep  # noqa: E402
from pregme.experiments.synthetic import synthetic_trial  # noqa: E402
from pregme.experiments.tune import (  # noqa: E402
    PARAMETERS,
    PENALTY_CM,
    decode,
    feasibility,
    infeasible_cost,
    run_tuning,
    start_vector,
    trial_cost,
    tuned_controller,
)


def test_start_is_the_tuned_preset_and_it_passes_the_conditions():
    from pregme.control import get_preset

    options = decode(start_vector())
    tuned = get_preset("tuned")
    for p in PARAMETERS:
        assert options[p.loop][p.field] == pytest.approx(list(getattr(getattr(tuned, p.loop), p.field)), rel=1e-3)
    ok, deficit, failures = feasibility(options)
    assert ok and deficit == 0.0 and failures == []


def test_the_paper_observers_fail_the_conditions_and_cost_more_than_any_flight():
    paper_like = np.log([0.1, 0.5, 3.0, 3.0, 1.0, 0.25])
    ok, deficit, failures = feasibility(decode(paper_like))
    assert not ok and deficit > 0 and any("condition (c)" in f for f in failures)
    assert infeasible_cost(deficit) > PENALTY_CM > infeasible_cost(0.0) - 1e-9
    assert infeasible_cost(2 * deficit) > infeasible_cost(deficit)


def test_decode_clips_to_the_bounds():
    options = decode(np.full(len(PARAMETERS), 50.0))
    for p in PARAMETERS:
        assert options[p.loop][p.field] == [p.high] * 3


def test_search_uses_training_seeds_is_reproducible_and_writes_a_loadable_preset(tmp_path):
    kw = dict(iterations=2, population=3, n_seeds=1, duration_s=1.0, trial_fn=synthetic_trial,
              progress=False, workers=1)
    first = run_tuning(tmp_path / "a", **kw)
    second = run_tuning(tmp_path / "b", **kw)
    assert first["history"] == second["history"]  # same options, same search
    assert first["conditions_ok"] and math.isfinite(first["objective_cm"])
    records = load_sweep(tmp_path / "a")
    assert records and all(r["spec"]["seed"] >= TRAINING_SEED_BASE for r in records)
    cfg = load_config(tmp_path / "a" / "pregme-tuned.toml")
    for p in PARAMETERS:
        assert getattr(getattr(cfg, p.loop), p.field) == pytest.approx((first["parameters"][f"{p.loop}.{p.field}"],) * 3)
    assert check_conditions(cfg).ok
    label, controller, options = tuned_controller(tmp_path / "a" / "pregme-tuned.json")
    assert (label, controller) == ("pregme-search", "pregme") and options == first["controller_options"]

    n_before = len(records)
    again = run_tuning(tmp_path / "a", **kw)  # resumes: every flight is reused
    assert len(load_sweep(tmp_path / "a")) == n_before
    assert json.loads((tmp_path / "a" / "pregme-tuned.json").read_text())["history"] == again["history"]


@pytest.mark.parametrize("argv, message", [
    (["tune", "--iterations", "0"], "--iterations=0"),
    (["tune", "--sigma", "-1"], "--sigma=-1"),
    (["tune", "--scenarios", "circle", "moon"], "scenario='moon'"),
])
def test_tune_cli_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, message):
    from pregme.cli import main

    assert main(argv + ["--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_the_shipped_search_result_passes_the_conditions():
    entry = tuned_controller()
    assert entry is not None, "the package ships presets/pregme-tuned-search.json"
    label, controller, options = entry
    assert (label, controller) == ("pregme-search", "pregme")
    ok, _, failures = feasibility(options)
    assert ok, failures


def test_trial_cost_uses_the_steady_state_mean_for_setpoint_and_penalises_failures():
    def rec(scenario, status="OK", **metrics):
        return {"status": status, "spec": {"scenario": scenario}, "metrics": metrics}

    assert trial_cost(rec("setpoint", mean_err_cm=30.0, steady_mean_err_cm=3.0)) == 3.0
    assert trial_cost(rec("setpoint", mean_err_cm=30.0, steady_mean_err_cm=None)) == 30.0
    assert trial_cost(rec("figure8", mean_err_cm=1.5, steady_mean_err_cm=1.0)) == 1.5
    assert trial_cost(rec("figure8", "CRASHED", mean_err_cm=1.5)) == PENALTY_CM


def _crash_when_k_is_high(spec):
    """Synthetic flights; candidates with a position K above 3.5 crash on their second training seed."""
    import dataclasses

    k = spec.controller_options["position"]["K"][0]
    opts = {"fail": "diverge"} if k > 3.5 and spec.seed == TRAINING_SEED_BASE + 1 else {}
    return synthetic_trial(dataclasses.replace(spec, controller_options=opts))


def test_a_candidate_with_a_failed_training_flight_is_never_the_result(tmp_path):
    result = run_tuning(tmp_path, iterations=3, population=4, n_seeds=2, duration_s=1.0, sigma0=0.3,
                        trial_fn=_crash_when_k_is_high, progress=False, workers=1)
    failed = [n for h in result["history"] for n in h["failed_flights"]]
    assert any(n > 0 for n in failed), "the test needs some candidate with a crash"
    assert result["parameters"]["position.K"] <= 3.5
    assert result["search"]["training_seeds"] == [TRAINING_SEED_BASE, TRAINING_SEED_BASE + 1]


def test_candidate_check_is_the_one_gate_and_names_what_fails():
    from pregme.control import get_preset
    from pregme.experiments.tune import candidate_check

    ok, deficit, failures = candidate_check(get_preset("tuned"))
    assert ok and deficit == 0.0 and failures == []
    ok, deficit, failures = candidate_check(get_preset("paper"))
    assert not ok and deficit > 0 and failures

"""pregme mismatch: the sweep's trials fly the vehicle their label names, the rows carry the mean,
its bootstrap interval, the failures and the paired test against the nominal plant."""

import json
import math

import pytest

from pregme.cli import main
from pregme.experiments import mismatch as mm
from pregme.experiments.sweep import TrialSpec


def test_specs_cover_every_level_once_and_the_nominal_plant_once():
    specs = mm.mismatch_specs(["px4", ("px4-tuned", "px4", {"MPC_XY_P": 1.2})], ["circle"], 2,
                              settings=("payload", "com"))
    per_controller = (1 + 3 + 3) * 2
    assert len(specs) == 2 * per_controller and len({s.key for s in specs}) == len(specs)
    labels = {s.label for s in specs}
    assert {"px4~nominal", "px4~payload=0.25", "px4~payload=1", "px4~com=0.04,0,0", "px4-tuned~nominal"} <= labels
    assert {s.seed for s in specs} == {0, 1}  # evaluation seeds
    assert mm.vehicle_suffix("motor-tau", 1.0) == "" and mm.vehicle_suffix("motor-tau", 2.0) == ":motor-tau=2"


def test_a_trial_flies_the_vehicle_its_label_names():
    r = mm.mismatch_trial(TrialSpec("circle", "pregme-checked", 0, label="pregme-checked~payload=0.5", duration_s=0.2))
    assert r.info["vehicle"] == "paper:payload=0.5" and r.status.name == "OK"
    r = mm.mismatch_trial(TrialSpec("circle", "pregme-checked", 0, label="pregme-checked~nominal", duration_s=0.2))
    assert r.info["vehicle"] == "paper"


def rec(label, seed, err, status="OK", scenario="circle"):
    return {"spec": {"label": label, "seed": seed, "scenario": scenario}, "status": status,
            "metrics": {"mean_err_cm": err, "steady_mean_err_cm": None}}


def test_rows_carry_mean_interval_failures_and_the_paired_test_against_nominal():
    nominal = [rec("px4~nominal", s, 1.0 + s) for s in range(6)]
    heavier = [rec("px4~payload=0.5", s, 2.0 + s) for s in range(6)]
    heavier[5] = rec("px4~payload=0.5", 5, None, status="CRASHED")
    rows = mm.mismatch_rows(nominal + heavier, settings=("payload",))
    (base,) = [r for r in rows if r["level"] == 0.0]
    (row,) = [r for r in rows if r["level"] == 0.5]
    assert (base["mean_cm"], base["failed"], base["vs_nominal_p"]) == (3.5, 0, None)
    assert row["mean_cm"] == pytest.approx(4.0) and (row["failed"], row["n"]) == (1, 6)
    assert row["ci_low_cm"] <= row["mean_cm"] <= row["ci_high_cm"]
    # five pairs left, each 1 cm worse: the exact two-sided p is 2 / 2^5
    assert row["vs_nominal_p"] == pytest.approx(0.0625) and row["vs_nominal_median_diff_cm"] == 1.0
    text = mm.mismatch_markdown(rows)
    assert "| payload | 0.5 kg | px4 | circle | 4.00 [" in text and "1 of 6" in text


def test_a_small_sweep_writes_its_table(tmp_path):
    rows = mm.run_mismatch(tmp_path, controllers=["pregme-checked"], scenarios=["setpoint"], n_trials=1,
                           settings=("payload",), duration_s=2.5, backend="serial", progress=False)
    assert [r["level"] for r in rows] == [0.0, 0.25, 0.5, 1.0]
    # 2.5 s ends before setpoint's settled window (8 s on): no value, and every row says why
    assert all(r["failed"] == 0 and not math.isfinite(r["mean_cm"]) for r in rows)
    assert all(r["no_value"]["needs a full run"] == 1 for r in rows)
    assert "needs a full run (1 of 1)" in mm.report_markdown(rows)
    stored = json.loads((tmp_path / "mismatch.json").read_text())
    assert stored["levels"] == {"payload": [0.0, 0.25, 0.5, 1.0]} and len(stored["rows"]) == 4
    assert (tmp_path / "mismatch.md").read_text().startswith("| setting |")


@pytest.mark.parametrize("argv, message", [
    (["mismatch", "--settings", "mass"], "setting='mass' is not valid"),
    (["mismatch", "--trials", "0"], "--trials=0"),
    (["mismatch", "--controllers", "moon"], "--controllers='moon'"),
    (["mismatch", "--scenarios", "moon"], "scenario='moon'"),
])
def test_mismatch_cli_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, message):
    assert main(argv + ["--out", str(tmp_path), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_the_controller_on_a_mismatched_plant_is_told_the_nominal_numbers():
    """The plant changes (test_model_error.py); the controller built from it carries the nominal
    vehicle's mass, inertia, rotor limits and motor lag, bit for bit."""
    from pregme.control.core import core_params
    from pregme.controllers.registry import make_controller
    from pregme.sim.plant import Plant

    nominal = Plant(vehicle="paper")
    changed = Plant(vehicle="paper:arm-mass=2:base-inertia=3:motor-tau=3:com=0.04,0,0:payload=1")
    assert changed.model.body_subtreemass[1] > nominal.model.body_subtreemass[1] + 1.0  # the plant did change
    a = core_params(make_controller("pregme", nominal.vehicle_info).config, nominal.vehicle_info)
    b = core_params(make_controller("pregme", changed.vehicle_info).config, changed.vehicle_info)
    assert (a.mass, a.motor_time_constant, a.rotors.thrust_max) == (b.mass, b.motor_time_constant, b.rotors.thrust_max)
    assert (a.inertia == b.inertia).all()


def test_default_controllers_carry_the_shipped_presets_under_distinct_labels():
    presets = [("pregme-checked", "pregme", {"preset": "paper"}), ("px4-tuned", "px4", {})]
    controllers = mm.default_controllers(presets)
    assert controllers[:len(mm.DEFAULT_CONTROLLERS)] == list(mm.DEFAULT_CONTROLLERS)
    assert controllers[-2:] == [("pregme-checked-shipped", "pregme", {"preset": "paper"}), ("px4-tuned", "px4", {})]
    specs = mm.mismatch_specs(controllers, ["circle"], 1, settings=("payload",))
    assert len({s.key for s in specs}) == len(specs)  # no two rows share a label


def test_report_table_gives_each_controller_at_the_largest_size_of_each_setting():
    rows = [{"setting": "payload", "level": lv, "unit": "kg", "controller": "px4", "scenario": "circle", "n": 6,
             "failed": f, "mean_cm": m, "ci_low_cm": m - 0.1, "ci_high_cm": m + 0.1,
             "vs_nominal_p": p, "vs_nominal_median_diff_cm": d}
            for lv, f, m, p, d in ((0.0, 0, 1.0, None, None), (0.5, 0, 1.5, 0.03, 0.5), (1.0, 2, 2.0, 0.06, 1.0))]
    text = mm.report_markdown(rows)
    assert "| controller | nominal plant: mean cm [95 % CI] | payload 1 kg |" in text
    assert "| px4 | 1.00 [0.90, 1.10] | 2.00 (+1.00, p 0.06), **2 of 6 failed**; none failed at 0.5 kg: 1.50 |" in text


def test_a_subset_of_levels_flies_the_nominal_plant_and_those_sizes_only():
    specs = mm.mismatch_specs(["px4"], ["circle"], 1, settings=("payload",), levels={"payload": (0.0, 1.0)})
    assert sorted(s.label for s in specs) == ["px4~nominal", "px4~payload=1"]

"""pregme calibrate never reads PreGME's real numbers; the prediction's criteria and the report section."""

from __future__ import annotations

import csv
import json
import math

import pytest

from pregme.errors import ConfigError
from pregme.experiments import calibrate as cal
from pregme.experiments import real_flights as rf
from pregme.report.real_flights import section
from pregme.scenarios.plant_effects import load_plant


def _fake_flights(effects, seeds):
    """A stand-in for the flights: smooth in the magnitudes, the same for the same profile."""
    x = effects.as_dict()
    base = {("staff", "px4"): 20.0, ("staff", "baseline-2"): 7.0, ("mixology", "px4"): 8.0,
            ("mixology", "baseline-2"): 10.0}
    scale = 1.0 + 200.0 * x["rotor_drag_kd"] + 0.3 * x["downwash_cd"] + 5.0 * x["servo_lag_s"]
    return {k: v * scale * (1.1 if k[1] == "px4" else 1.0) ** x["vibration_accel_mps2"] for k, v in base.items()} \
        | {"_failed": 0}


def _changed_csv(tmp_path, factor: float):
    """experiments.csv with every value (PreGME's real numbers) scaled."""
    with open(cal.paper_csv(), newline="") as fh:
        rows = list(csv.DictReader(fh))
    path = tmp_path / f"experiments-{factor}.csv"
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=rows[0].keys())
        w.writeheader()
        for r in rows:
            w.writerow(r | {"value": repr(float(r["value"]) * factor)})
    return path


def test_baseline_targets_are_the_papers():
    assert cal.baseline_targets() == {("staff", "px4"): 24.0, ("staff", "baseline-2"): 10.0,
                                      ("mixology", "px4"): 11.0, ("mixology", "baseline-2"): 9.0}


def test_the_calibration_never_reads_pregmes_real_numbers(tmp_path):
    out = []
    for factor in (1.0, 3.0):
        path = _changed_csv(tmp_path, factor)
        rec = cal.calibrate(tmp_path / f"out{factor}", budget=5, evaluate=_fake_flights, csv_path=path,
                            log=lambda *a: None)
        assert rf.real_numbers(path)["staff"]["pregme"]["overall"] == pytest.approx(6.0 * factor)  # it changed
        out.append(rec)
    for key in ("targets_cm", "sensitivity", "fitted", "fit", "fit_sim_cm", "objective_value", "history"):
        assert out[0][key] == out[1][key], key
    assert (tmp_path / "out1.0" / "lab.toml").read_text().split("[provenance]")[0] == \
        (tmp_path / "out3.0" / "lab.toml").read_text().split("[provenance]")[0]


def test_the_fit_keeps_every_magnitude_in_range_and_lowers_the_objective(tmp_path):
    rec = cal.calibrate(tmp_path, budget=8, evaluate=_fake_flights, log=lambda *a: None)
    assert rec["objective_value"] <= rec["history"][0]["J"]
    profile = load_plant(str(tmp_path / "lab.toml"))  # loads, so every magnitude is in its range
    for k in rec["fitted"]:
        assert profile.get(k) == pytest.approx(rec["fit"][k])
    assert json.loads((tmp_path / "calibration.json").read_text())["budget"]["evaluations"] == rec["budget"]["evaluations"]
    assert rec["budget"]["trials"] == rec["budget"]["evaluations"] * 4 * 2


def test_calibration_refuses_evaluation_seeds_and_bad_budget(tmp_path):
    with pytest.raises(ConfigError, match="evaluation seeds"):
        cal.calibrate(tmp_path, seeds=(3, 100), evaluate=_fake_flights)
    with pytest.raises(ConfigError, match=r"--budget=0 is not valid"):
        cal.calibrate(tmp_path, budget=0, evaluate=_fake_flights)


def _table(pg_staff, pg_mix):
    def agg(o, ax=(1.0, 1.0, 1.0)):
        return {"overall": o, "axis_mean": list(ax), "axis_sd": [1.0, 1.0, 1.0], "ok": 10, "trials": 10}
    return {"staff": {"pregme": agg(pg_staff, (4.0, 4.0, 0.8)), "baseline-2": agg(10.0), "px4": agg(24.0)},
            "mixology": {"pregme": agg(pg_mix, (1.2, 4.0, 1.0)), "baseline-2": agg(9.0), "px4": agg(11.0)}}


def test_criteria_pass_and_miss_as_stated():
    real = rf.real_numbers()
    assert real["staff"]["pregme"]["axis_sd"] == [4.86, 4.86, 0.95]
    ok = rf.criteria(_table(6.5, 3.5), real)
    assert all(c["pass"] for c in ok)
    bad = rf.criteria(_table(2.0, 9.5), real)
    by = {c["criterion"]: c for c in bad}
    assert not by["staff: PreGME overall mean within ±30 % of 6 cm"]["pass"]
    assert not by["mixology: real order PreGME < Baseline II < Baseline I"]["pass"]
    assert math.isclose(by["staff: PreGME overall mean within ±30 % of 6 cm"]["ratio"], 2.0 / 6.0)


def test_report_section_states_each_number_and_miss(tmp_path):
    real = rf.real_numbers()
    tables = {"ideal": _table(2.0, 1.8), "lab": _table(6.5, 3.5)}
    for t in tables.values():
        for s in t.values():
            s["pregme (tuned)"] = dict(s["pregme"])
    rec = {"seeds": list(range(10)), "labels": rf.LABELS, "real": real, "tables": tables,
           "criteria": {p: rf.criteria(t, real) for p, t in tables.items()}}
    rec["reach"] = {"plant": "lab", "seeds": [0, 1],
                    "table": {"base": {"staff": 2.0, "mixology": 1.8}, "servo_lag_s=0.08": {"staff": 2.4, "mixology": 3.0}}}
    calrec = cal.calibrate(tmp_path, budget=2, evaluate=_fake_flights, log=lambda *a: None)
    md = section(rec, calrec)
    assert "staff: the largest, `servo_lag_s=0.08`, gives 2.40 cm, which does not reach" in md
    assert "mixology: the largest, `servo_lag_s=0.08`, gives 3.00 cm, which reaches" in md
    assert "## Simulation against the real flights" in md
    assert "**miss**" in md and "| staff | PreGME (paper preset) | 6.00 | 2.00 | 6.50 |" in md
    assert "staff/px4 | 24 |" in md


def test_the_shipped_records_render():
    from pregme.report.real_flights import shipped_section
    from pregme.scenarios.plant_effects import load_plant

    md = shipped_section()
    assert "Criteria on `lab`" in md and "### The calibration (Baselines I and II only)" in md
    lab = load_plant("lab")
    assert not lab.is_ideal and dict(lab.provenance)["record"] == "lab_calibration.json"

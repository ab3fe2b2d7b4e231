"""Table I and the experiments table: pooling across trials, ratios, paper numbers, files."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from pregme.experiments.table import (
    aggregate,
    build_experiments_table,
    build_table1,
    paper_table1,
    table1_markdown,
    write_table,
)


def _record(scenario, label, seed, err_cm, status="OK", steady=None):
    """A stored-trial record whose metrics describe the error samples ``err_cm`` (cm, norms)."""
    err_cm = np.asarray(err_cm, dtype=float)
    metrics = {"mean_err_cm": err_cm.mean(), "sd_err_cm": err_cm.std(), "max_err_cm": err_cm.max(),
               "n_samples": err_cm.size, "steady_mean_err_cm": err_cm.mean() if steady is None else steady,
               "envelope_violation_frac": 0.0, "mean_abs_err_cm": [err_cm.mean() / 2] * 3}
    return {"key": f"{scenario}/{label}/seed-{seed:06d}", "status": status, "metrics": metrics,
            "spec": {"scenario": scenario, "label": label, "controller": label, "seed": seed}}


def test_pooled_statistics_equal_those_of_all_samples_together():
    rng = np.random.default_rng(7)
    a, b = rng.gamma(2.0, 2.0, 300), 3.0 + rng.gamma(1.0, 1.0, 120)  # unequal sizes and means
    stats = aggregate([_record("circle", "pregme", 0, a), _record("circle", "pregme", 1, b)])
    both = np.concatenate([a, b])
    assert stats["mean_cm"] == pytest.approx(both.mean(), rel=1e-12)
    assert stats["sd_cm"] == pytest.approx(both.std(), rel=1e-12)
    assert stats["max_cm"] == pytest.approx(both.max())
    assert stats["trials"] == 2 and stats["failed"] == 0


def test_failed_trials_are_counted_but_kept_out_of_the_statistics():
    records = [_record("circle", "px4", 0, [1.0, 3.0]), _record("circle", "px4", 1, [500.0], status="DIVERGED")]
    stats = aggregate(records)
    assert stats["mean_cm"] == pytest.approx(2.0)
    assert stats["failed"] == 1 and stats["statuses"] == {"OK": 1, "DIVERGED": 1}
    none_ok = aggregate([records[1]])
    assert math.isnan(none_ok["mean_cm"]) and none_ok["failed"] == 1


def test_paper_table_is_read_with_our_names():
    paper = paper_table1()
    assert paper[("circle", "pregme")] == {"mean_cm": 2.78, "sd_cm": 0.96, "max_cm": 6.14}
    assert paper[("figure8", "px4")]["max_cm"] == 19.42
    assert len(paper) == 12


def test_table1_orders_rows_and_takes_ratios_to_px4():
    records = []
    for scenario in ("setpoint", "circle"):
        records += [_record(scenario, "pregme", 0, [2.0, 2.0], steady=1.0),
                    _record(scenario, "px4", 0, [8.0, 8.0], steady=4.0),
                    _record(scenario, "indi", 0, [4.0, 4.0], steady=3.0)]
    rows = build_table1(records, scenarios=("setpoint", "circle"))
    assert [(r["scenario"], r["controller"]) for r in rows] == [
        ("setpoint", "px4"), ("setpoint", "pregme"), ("setpoint", "indi"),
        ("circle", "px4"), ("circle", "pregme"), ("circle", "indi")]
    by = {(r["scenario"], r["controller"]): r for r in rows}
    # setpoint compares steady-state means (what the paper prints there), circle the mean error
    assert by[("setpoint", "pregme")]["ratio_to_px4"] == pytest.approx(0.25)
    assert by[("setpoint", "indi")]["ratio_to_px4"] == pytest.approx(0.75)
    assert by[("circle", "pregme")]["ratio_to_px4"] == pytest.approx(0.25)
    assert by[("circle", "pregme")]["paper_ratio_to_px4"] == pytest.approx(2.78 / 6.13)
    assert math.isnan(by[("circle", "indi")]["paper_mean_cm"])
    md = table1_markdown(rows)
    assert "2.78 ± 0.96" in md and "| px4 | Baseline I (PX4) |" in md
    paper_part, beyond = md.split("### Beyond the paper")
    assert "| indi |" not in paper_part and "| indi | " in beyond  # the extras in their own table
    assert md.count("How to read this table") == 4  # setpoint, circle, beyond, more statistics


def test_tables_are_written_as_markdown_csv_and_json(tmp_path):
    rows = build_table1([_record("circle", "pregme", 0, [1.0, 2.0]),
                         _record("circle", "px4", 0, [3.0, 4.0])], scenarios=("circle",))
    paths = write_table(rows, tmp_path)
    assert sorted(p.name for p in paths.values()) == ["table1.csv", "table1.json", "table1.md"]
    data = json.loads(paths["json"].read_text())
    assert data[1]["controller"] == "pregme" and data[1]["mean_cm"] == pytest.approx(1.5)
    assert data[1]["steady_mean_cm"] == pytest.approx(1.5)
    with paths["csv"].open() as f:
        csv_rows = list(csv.DictReader(f))
    assert float(csv_rows[0]["mean_cm"]) == pytest.approx(3.5)
    assert {"mean_cm", "sd_cm", "max_cm", "steady_mean_cm", "envelope_violation_frac"} <= set(csv_rows[0])


def test_experiments_table_puts_the_paper_numbers_beside_ours():
    rows = build_experiments_table([_record("staff", "pregme", 0, [4.0, 6.0]),
                                    _record("staff", "px4", 0, [20.0, 30.0]),
                                    _record("cart", "pregme", 0, [1.0])])
    by = {(r["scenario"], r["controller"]): r for r in rows}
    assert by[("staff", "pregme")]["paper_x_cm"] == 4.24
    assert by[("staff", "pregme")]["paper_mean_cm"] == 6
    assert by[("staff", "px4")]["paper_mean_cm"] == 24
    assert by[("staff", "pregme")]["mean_abs_x_cm"] == pytest.approx(2.5)
    assert by[("cart", "pregme")]["paper_y_cm"] == 6.21


def test_controllers_without_envelope_or_observer_give_nan_not_a_warning():
    rec = _record("circle", "px4", 0, [1.0, 2.0])
    rec["metrics"] |= {"envelope_violation_frac": None, "eso_rmse_v": None, "eso_rmse_w": None}
    short = _record("circle", "px4", 1, [1.0])
    short["metrics"] |= {"mean_err_cm": None, "n_samples": 0}  # flew, but not into its scored window
    stats = aggregate([rec, short])
    assert math.isnan(stats["envelope_violation_frac"]) and math.isnan(stats["eso_rmse_w"])
    assert stats["mean_cm"] == pytest.approx(1.5) and stats["unscored"] == 1 and stats["failed"] == 0


def _stored(tmp_path, scenario, label, seed, t, err_m, window, entry):
    """A trial stored as the sweep stores it: record with metrics and a series.npz beside it."""
    d = tmp_path / scenario / label / f"seed-{seed}"
    d.mkdir(parents=True)
    np.savez(d / "series.npz", t=t, err=err_m)
    e = 100 * np.linalg.norm(err_m, axis=1)
    inside = (t >= window[0]) & (t <= window[1])
    rec = _record(scenario, label, seed, e[inside])
    rec["metrics"] |= {"window_s": list(window), "steady_entry_time_s": entry}
    return rec | {"dir": str(d), "has_series": True}


def test_setpoint_row_compares_steady_state_mean_sd_and_max_of_one_sample_set(tmp_path):
    t = np.arange(0.0, 8.0, 0.01)
    records, steady = [], []
    for seed, entry in ((0, 3.0), (1, 4.5)):
        rng = np.random.default_rng(seed)
        err = np.zeros((t.size, 3))
        err[:, 0] = np.where(t < entry, 1.0, 0.02 + 0.01 * rng.random(t.size))  # a 1 m transient, then cm
        records.append(_stored(tmp_path, "setpoint", "pregme", seed, t, err, (2.0, 7.0), entry))
        steady.append(100 * err[(t >= entry) & (t <= 7.0), 0])
    records.append(_stored(tmp_path, "setpoint", "px4", 0, t, np.full((t.size, 3), 0.03), (2.0, 7.0), 2.0))
    rows = {r["controller"]: r for r in build_table1(records, scenarios=("setpoint",))}
    both = np.concatenate(steady)
    row = rows["pregme"]
    assert row["table_mean_cm"] == pytest.approx(both.mean()) and row["table_sd_cm"] == pytest.approx(both.std())
    assert row["table_max_cm"] == pytest.approx(both.max()) and row["table_max_cm"] < 3.1  # not the 100 cm step
    assert row["max_cm"] == pytest.approx(100.0)  # the whole window keeps the step
    assert row["ratio_to_px4"] == pytest.approx(both.mean() / (100 * np.sqrt(3) * 0.03))
    assert row["window_s"] == [2.0, 7.0]

"""Rows with intervals and rankings backed by paired tests, from stored trial records."""

import math

import numpy as np
import pytest

from pregme.experiments.compare import compared_error, rank, summary_rows


def rec(label, seed, err, scenario="circle", status="OK", steady=None):
    return {"spec": {"label": label, "seed": seed, "scenario": scenario}, "status": status,
            "metrics": {"mean_err_cm": err, "steady_mean_err_cm": steady}}


def test_compared_error_is_table_ones_and_nan_for_a_failure():
    assert compared_error(rec("a", 0, 9.0, scenario="setpoint", steady=2.0)) == 2.0
    assert compared_error(rec("a", 0, 9.0, scenario="setpoint")) == 9.0
    assert compared_error(rec("a", 0, 1.5, steady=1.0)) == 1.5
    assert math.isnan(compared_error(rec("a", 0, 1.5, status="CRASHED")))


def three_controllers():
    rng = np.random.default_rng(0)
    base = rng.uniform(1.0, 2.0, 10)
    records = []
    for s in range(10):
        records += [rec("fast", s, base[s] - 0.5), rec("mid", s, base[s]),
                    rec("twin", s, base[s] + 0.01 * (-1) ** s * (1 + s / 100))]  # no shift
    records[-1] = rec("twin", 9, None, status="DIVERGED")
    return records


def test_summary_rows_have_the_mean_interval_and_failures():
    rows = {r.label: r for r in summary_rows(three_controllers())}
    assert (rows["twin"].failed, rows["twin"].n, rows["twin"].ci.n) == (1, 10, 9)
    assert rows["fast"].ci.low < rows["fast"].ci.mean < rows["fast"].ci.high
    assert rows["mid"].ci.mean - rows["fast"].ci.mean == pytest.approx(0.5)


def test_a_ranking_says_which_steps_the_paired_tests_support():
    r = rank(three_controllers(), "circle")
    assert r.order[0] == "fast" and set(r.order[1:]) == {"mid", "twin"}
    first, second = r.steps
    assert (first.better, first.worse) == ("fast", r.order[1])
    # fast is 0.5 cm lower on every seed it shares: exact p = 2 / 2^n, then Holm x 2
    assert first.test.p_value == pytest.approx(2.0 / 2 ** first.test.n)
    assert first.p_holm == pytest.approx(2 * first.test.p_value) and first.significant
    assert not second.significant
    text = r.sentences()
    assert text[0].startswith("circle: fast is lower than") and "Holm-adjusted" in text[0]
    assert "do not differ significantly" in text[1]


def test_a_label_that_never_flew_is_left_out_of_the_order():
    records = [rec("a", s, 1.0 + s) for s in range(3)] + [rec("b", s, None, status="CRASHED") for s in range(3)]
    r = rank(records, "circle")
    assert r.order == ("a",) and r.steps == ()

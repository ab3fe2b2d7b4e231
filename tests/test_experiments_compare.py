"""Rows with intervals and rankings backed by paired tests, from stored trial records."""

import math

import numpy as np
import pytest

from pregme.experiments.compare import compared_error, failure_cause, outcome, rank, summary_rows


def rec(label, seed, err, scenario="circle", status="OK", steady=None, settled=None, settled_status=None):
    return {"spec": {"label": label, "seed": seed, "scenario": scenario}, "status": status,
            "metrics": {"mean_err_cm": err, "steady_mean_err_cm": steady, "settled_mean_err_cm": settled,
                        "settled_status": settled_status}}


def test_compared_error_is_the_settled_window_mean_on_setpoint_and_nan_without_one():
    # setpoint: the fixed settled window's mean, never the entry-based (2.0) nor the whole window's (9.0)
    assert compared_error(rec("a", 0, 9.0, scenario="setpoint", steady=2.0, settled=3.0,
                              settled_status="settled")) == 3.0
    unsettled = rec("a", 0, 9.0, scenario="setpoint", settled_status="did not settle")
    assert math.isnan(compared_error(unsettled)) and outcome(unsettled) == "did not settle"
    cut = rec("a", 0, 9.0, scenario="setpoint", settled_status="not flown")
    assert math.isnan(compared_error(cut)) and outcome(cut) == "needs a full run"
    old = rec("a", 0, 9.0, scenario="setpoint")
    del old["metrics"]["settled_status"]  # stored before the settled window existed: no silent fallback
    assert math.isnan(compared_error(old)) and outcome(old) == "stored by older code"
    assert compared_error(rec("a", 0, 1.5, steady=1.0)) == 1.5
    crashed = rec("a", 0, 1.5, status="CRASHED")
    assert math.isnan(compared_error(crashed)) and outcome(crashed) == "failed"


def test_a_failure_is_labelled_by_its_measured_cause():
    def failed(message, status="DIVERGED"):
        return {"status": status, "message": message, "spec": {"seed": 3}}

    assert failure_cause(failed("attach at t=6 s failed: attach('shaker'): its grasp point is 0.130 m from the "
                                "gripper; valid: <= 0.05 m")) == "missed grasp at 6.0 s"
    assert failure_cause(failed("tilt beyond 80 deg at t=5.512 s")) == "tilt limit at 5.5 s"
    assert failure_cause(failed("base 0.010 m above the ground at t=2.000 s", "CRASHED")) == "hit the ground at 2.0 s"
    assert failure_cause(failed("3.20 m from the reference at t=7.100 s", "FLYAWAY")) == "flew away (3 m off) at 7.1 s"
    assert failure_cause(failed("Traceback ...", "ERROR")) == "error in the trial"
    assert failure_cause({"status": "OK"}) == ""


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

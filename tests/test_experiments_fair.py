"""The fair benchmark's statistics (experiments.fair) on hand-made records with known answers."""

from __future__ import annotations

import math

import pytest

from pregme.experiments import fair
from pregme.experiments.tune_controller import tuned_label


def rec(scenario, label, seed, value, status="OK", key="mean_err_cm", settled=None):
    metrics = {key: value, "mean_err_cm": 99.0 if key != "mean_err_cm" else value}
    if settled:
        metrics["settled_status"] = settled
    return {"status": status, "spec": {"scenario": scenario, "label": label, "seed": seed},
            "metrics": metrics, "message": "tilt beyond 80 deg at t=5.512 s" if status != "OK" else ""}


def test_the_per_flight_value_is_the_settled_window_mean_and_an_unsettled_or_failed_flight_has_none():
    assert fair.trial_value(rec("setpoint", "px4", 0, 1.5, key="settled_mean_err_cm", settled="settled")) == 1.5
    # a flight that never entered the band has no value: never its whole-window mean (the 99)
    assert math.isnan(fair.trial_value(rec("setpoint", "px4", 0, None, key="settled_mean_err_cm",
                                           settled="did not settle")))
    assert fair.trial_value(rec("circle", "px4", 0, 2.5)) == 2.5
    assert math.isnan(fair.trial_value(rec("circle", "px4", 0, 2.5, status="DIVERGED")))


def test_an_unsettled_row_reads_did_not_settle_in_the_fair_table():
    extra = [(tuned_label("px4"), "px4", {})]
    records = [rec("setpoint", lbl, seed, None, key="settled_mean_err_cm", settled="did not settle")
               for seed in range(2) for lbl in ("px4", tuned_label("px4"))]
    out = fair.fair_results(records, extra, scenarios=("setpoint",))
    text = fair.fair_markdown(out, n_trials=2, quick=True)
    assert "| setpoint | px4 (tuned) | did not settle (2 of 2) | 0 of 2 |" in text
    assert "no interval or test" in text and "p =" not in text


def test_defaults_and_tuned_rows_with_intervals_failures_and_holm_adjusted_tests():
    px4_t, indi_t = tuned_label("px4"), tuned_label("indi")
    extra = [(px4_t, "px4", {}), (indi_t, "indi", {}), "gme-linear", ("pregme-fast", "pregme", {})]
    assert fair.fair_controllers(extra) == ["px4", extra[0], "indi", extra[1]]
    records = []
    for seed in range(8):
        records += [rec("circle", "px4", seed, 3.0 + 0.1 * seed), rec("circle", px4_t, seed, 2.0 + 0.1 * seed),
                    rec("circle", "indi", seed, 4.0, status="DIVERGED" if seed < 2 else "OK"),
                    rec("circle", indi_t, seed, 2.5 + 0.05 * seed * (-1) ** seed)]
    out = fair.fair_results(records, extra, scenarios=("circle",))
    rows = {r["label"]: r for r in out["rows"]}
    assert rows["indi"]["failed"] == 2 and rows["indi"]["trials"] == 8
    assert rows["indi"]["mean_cm"] == rows["indi"]["ci_low_cm"] == rows["indi"]["ci_high_cm"] == 4.0
    assert rows[px4_t]["mean_cm"] == pytest.approx(2.35)
    assert rows[px4_t]["ci_low_cm"] < rows[px4_t]["mean_cm"] < rows[px4_t]["ci_high_cm"]
    vs = {c["b"]: c for c in out["vs_default"]}
    # px4: tuned lower by exactly 1 on all 8 seeds: exact two-sided p = 2 / 2^8, Holm over 2 tests doubles it
    assert vs["px4"]["test"].p_value == pytest.approx(2 / 2 ** 8)
    assert vs["px4"]["p_holm"] == pytest.approx(min(1.0, 2 * 2 / 2 ** 8))
    assert vs["indi"]["test"].n == 6  # the two failed default flights leave their pairs out
    assert "px4 (tuned) is lower than px4" in fair._sentence(vs["px4"])
    (rank,) = out["ranking"]
    assert rank["a"] == px4_t and rank["b"] == indi_t
    assert "claims" in fair.results_json(out)
    # the claims: pregme (tuned) against every other tuned row; none here (no pregme row)
    assert out["claims"] == []
    records += [rec("circle", tuned_label("pregme"), seed, 1.0 + 0.01 * seed) for seed in range(8)]
    extra.append((tuned_label("pregme"), "pregme", {}))
    out = fair.fair_results(records, extra, scenarios=("circle",))
    claims = {c["b"]: c for c in out["claims"]}
    assert set(claims) == {px4_t, indi_t} and all(c["a"] == "pregme (tuned)" for c in claims.values())
    assert claims[px4_t]["p_holm"] == pytest.approx(2 * 2 / 2 ** 8) and claims[px4_t]["failed"] == (0, 0)
    text = fair.fair_markdown(out, n_trials=8, quick=False)
    row = next(ln for ln in text.splitlines() if ln.startswith("| pregme (tuned) vs the others | circle | "
                                                                "pregme (tuned) vs px4 (tuned) | 8 |"))
    assert row.endswith(f"| {2 * 2 / 2 ** 8:.2g} | pregme (tuned) lower |")  # one table of Holm-adjusted p
    assert "| circle | indi | 4.00 [4.00, 4.00] | 2 of 8 |" in text
    assert "tilt limit at 5.5 s (seed 0)" in text  # the failures' measured cause


def test_ranking_tests_name_each_neighbour_pair_with_its_holm_adjusted_p():
    records = [rec("figure8", lbl, s, v + 0.01 * s) for s in range(6)
               for lbl, v in (("a", 1.0), ("b", 2.0), ("c", 2.0))]
    text = fair.ranking_tests_text(records, "figure8", ["a", "b", "c"])
    # a vs b: lower on all 6 seeds, exact p = 2/64; b vs c: all differences zero, p = 1; Holm x2 on the smaller
    assert f"a vs b: p = {2 * 2 / 64:.3g}, n = 6, not significant" in text  # 0.0625 after Holm
    assert "b vs c: p = 1, n = 6, not significant" in text
    assert fair.ranking_tests_text(records, "figure8", ["a"]) == ""


def test_a_failing_row_gets_its_measured_reason_or_the_command_that_measures_it():
    rows = [{"scenario": "cart", "label": "px4", "failed": 10, "trials": 10},
            {"scenario": "staff", "label": "gme-linear (tuned)", "failed": 1, "trials": 10},
            {"scenario": "circle", "label": "indi", "failed": 0, "trials": 10}]
    known, unknown = fair.failure_lines(rows)
    assert known.startswith("- px4 on cart (10 of 10 failed): the rotors reach their limits")
    assert "peer_failures.py --cases staff:gme-linear --seeds 2 --tuned" in unknown


def test_a_robust_row_flies_beside_the_tuned_one_and_is_tested_against_the_defaults():
    px4_t, px4_r = tuned_label("px4"), tuned_label("px4", "robust")
    extra = [(px4_t, "px4", {}), (px4_r, "px4", {"MPC_XY_P": 0.5})]
    assert fair.fair_controllers(extra) == ["px4", extra[0], extra[1]]   # the defaults once
    records = []
    for seed in range(8):
        records += [rec("circle", "px4", seed, 3.0 + 0.1 * seed), rec("circle", px4_t, seed, 2.0 + 0.1 * seed),
                    rec("circle", px4_r, seed, 2.5 + 0.1 * seed)]
    out = fair.fair_results(records, extra, scenarios=("circle",))
    vs = {c["a"]: c for c in out["vs_default"]}
    assert set(vs) == {px4_t, px4_r} and all(c["b"] == "px4" for c in vs.values())
    assert vs[px4_r]["p_holm"] == pytest.approx(2 * 2 / 2 ** 8)   # lower on all 8 seeds; Holm over 2 tests

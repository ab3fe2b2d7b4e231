"""compute_metrics against series whose metrics were worked out by hand."""

import math

import numpy as np
import pytest

from pregme.metrics import compute_metrics

NAN = math.nan


def hand_series():
    # |e| per row: 50, 6, 5, 2, 1 cm
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    err = np.array([[0.30, 0.40, 0.0], [0.06, 0.0, 0.0], [0.03, 0.04, 0.0],
                    [0.0, 0.0, 0.02], [0.0, 0.0, -0.01]])
    rho_p = np.full((5, 3), 0.05)
    rho_p[0] = 1.0          # row 0 inside a wide envelope
    rho_p[3, 2] = 0.02      # row 3 exactly on the envelope: counts as a violation (|e| >= rho)
    q_err_v = np.zeros((5, 3))
    q_err_v[4, 0] = 0.1     # row 4 on the attitude envelope
    rho_q = np.full((5, 3), 0.1)
    delta_v = np.zeros((5, 3))
    delta_hat_v = np.full((5, 3), NAN)
    delta_hat_v[0] = [1.0, 0.0, 0.0]
    delta_hat_v[1] = [0.0, 2.0, 0.0]
    return dict(t=t, err=err, rho_p=rho_p, rho_q=rho_q, q_err_v=q_err_v,
                delta_v=delta_v, delta_hat_v=delta_hat_v,
                delta_w=np.zeros((5, 3)), delta_hat_w=np.full((5, 3), NAN))


def test_error_statistics_match_hand_computation():
    m = compute_metrics(hand_series())
    norms = np.array([50.0, 6.0, 5.0, 2.0, 1.0])
    assert m["n_samples"] == 5
    assert m["mean_err_cm"] == pytest.approx(12.8)
    assert m["max_err_cm"] == pytest.approx(50.0)
    assert m["sd_err_cm"] == pytest.approx(math.sqrt(np.mean((norms - 12.8) ** 2)))
    assert m["mean_abs_err_cm"] == pytest.approx([7.8, 8.8, 0.6])


def test_steady_state_starts_where_every_axis_first_enters_the_band():
    m = compute_metrics(hand_series())
    # row 1 has |e_x| = 6 cm >= 5 cm; row 2 is the first with all axes inside
    assert m["steady_entry_time_s"] == pytest.approx(0.2)
    assert m["steady_mean_err_cm"] == pytest.approx((5.0 + 2.0 + 1.0) / 3.0)
    # and leaving the band later does not restart it
    s = hand_series()
    s["err"][4] = [0.2, 0.0, 0.0]
    assert compute_metrics(s)["steady_mean_err_cm"] == pytest.approx((5.0 + 2.0 + 20.0) / 3.0)


def test_steady_state_is_none_when_the_band_is_never_entered():
    s = hand_series()
    s["err"][:, 0] += 0.1
    assert compute_metrics(s)["steady_mean_err_cm"] is None


def test_envelope_violations_count_position_and_attitude():
    m = compute_metrics(hand_series())
    assert m["envelope_violation_frac_p"] == pytest.approx(2 / 5)   # rows 1 and 3
    assert m["envelope_violation_frac_q"] == pytest.approx(1 / 5)   # row 4
    assert m["envelope_violation_frac"] == pytest.approx(3 / 5)


def test_envelope_metric_is_none_without_an_envelope():
    s = hand_series()
    s["rho_p"][:] = NAN
    m = compute_metrics(s)
    assert m["envelope_violation_frac"] is None and m["envelope_violation_frac_p"] is None


def test_observer_rmse_uses_only_samples_with_an_estimate():
    m = compute_metrics(hand_series())
    assert m["eso_rmse_v"] == pytest.approx(math.sqrt((1.0 + 4.0) / 2.0))
    assert m["eso_rmse_v_axes"] == pytest.approx([math.sqrt(0.5), math.sqrt(2.0), 0.0])
    assert m["eso_rmse_w"] is None


def test_window_selects_the_scored_phase_inclusive():
    m = compute_metrics(hand_series(), window=(0.1, 0.3))
    assert m["n_samples"] == 3
    assert m["mean_err_cm"] == pytest.approx((6.0 + 5.0 + 2.0) / 3.0)
    assert m["max_err_cm"] == pytest.approx(6.0)


def test_empty_window_gives_none_not_nan():
    m = compute_metrics(hand_series(), window=(5.0, 6.0))
    assert m["n_samples"] == 0 and m["mean_err_cm"] is None


def test_band_must_be_positive():
    with pytest.raises(ValueError, match="steady_band_m"):
        compute_metrics(hand_series(), steady_band_m=0.0)


def test_settled_window_is_fixed_whatever_the_entry_time():
    # hand series: |e| 50, 6, 5, 2, 1 cm; enters the 5 cm band at t = 0.2 s
    m = compute_metrics(hand_series(), settled_from_s=0.1)
    assert m["settled_status"] == "settled"
    assert m["settled_mean_err_cm"] == pytest.approx((6.0 + 5.0 + 2.0 + 1.0) / 4.0)  # from 0.1 s, before entry too
    assert m["steady_mean_err_cm"] == pytest.approx((5.0 + 2.0 + 1.0) / 3.0)  # the paper's: from its own entry
    assert m["settled_window_s"] == [0.1, 0.4]
    assert m["max_after_entry_cm"] == pytest.approx(5.0)


def test_a_flight_that_never_enters_the_band_did_not_settle():
    s = hand_series()
    s["err"] = s["err"] + 0.06  # every axis outside the 5 cm band
    m = compute_metrics(s, settled_from_s=0.2)
    assert m["settled_status"] == "did not settle"
    assert m["settled_mean_err_cm"] is None and m["max_after_entry_cm"] is None
    assert m["mean_err_cm"] is not None  # the whole-window mean exists, and is not the settled one


def test_a_flight_cut_before_the_settled_window_has_not_flown_it():
    m = compute_metrics(hand_series(), settled_from_s=1.0)
    assert m["settled_status"] == "not flown" and m["settled_mean_err_cm"] is None
    assert compute_metrics(hand_series())["settled_status"] is None  # no settled window defined

"""A 90 s hover with the arm swinging fast (the short form of benchmarks/robust_long_flight.py, which
flies 10 minutes): the observers do not drift and the error does not grow."""

from __future__ import annotations

import numpy as np
import pytest

from pregme.scenarios import parse_scenario
from pregme.sim.runner import run_trial

DURATION = 90.0  # s
EARLY, LATE = (5.0, 35.0), (60.0, 90.0)


def _stats(series, window):
    t = series["t"]
    w = (t >= window[0]) & (t < window[1])
    ev = series["delta_hat_v"][w] - series["delta_v"][w]
    ew = series["delta_hat_w"][w] - series["delta_w"][w]
    return (ev.mean(axis=0), np.sqrt((ev**2).mean()), ew.mean(axis=0), np.sqrt((ew**2).mean()),
            100 * np.linalg.norm(series["err"][w], axis=1).mean())


@pytest.mark.parametrize("controller", ["pregme-checked"])
def test_observers_do_not_drift_over_a_long_swinging_hover(controller):
    sc = parse_scenario({"name": "long_hover_swing", "duration_s": DURATION, "start_p_W": [0.0, 0.0, -2.5],
                         "segments": [{"kind": "hold", "duration_s": DURATION}],
                         "arm": [{"t_s": 0.0, "profile": "fast_swing"}]})
    r = run_trial(sc, controller, seed=0)
    assert r.status.name == "OK", r.message
    assert np.all(np.isfinite(r.series["rotor_cmd"][1:]))
    mv0, rv0, mw0, rw0, e0 = _stats(r.series, EARLY)
    mv1, rv1, mw1, rw1, e1 = _stats(r.series, LATE)
    # Drift bounds: the mean observer error moves by less than 0.02 m/s² (position) and
    # 0.05 rad/s² (attitude) -- a few % of their RMS --, the RMS and the error by less than 10 %.
    assert np.abs(mv1 - mv0).max() < 0.02, (mv0, mv1)
    assert np.abs(mw1 - mw0).max() < 0.05, (mw0, mw1)
    assert rv1 < 1.1 * rv0 and rw1 < 1.1 * rw0, (rv0, rv1, rw0, rw1)
    assert e1 < 1.1 * e0, (e0, e1)

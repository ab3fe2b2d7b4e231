"""The core against its golden run (tests/core_golden.py): a rewrite for cost keeps its outputs.

The stored outputs are the core's before the cost work of issue 15 item 2, over recorded
closed-loop inputs, for both presets and every ablation switch. Tolerance: RTOL = 1e-9 of each
series' scale (its largest magnitude over the trial, so that values crossing zero are judged
against the size of the signal): the rewrites are algebra (shared exponentials, a product of
decay factors instead of a new exponential, quaternion instead of matrix products), which move a
result by a few ulp (1e-16 relative) per operation; the observers and filters carry that from tick
to tick, and the 1e-9 bound leaves six orders of magnitude for it while a change of any gain by
1e-6 of itself exceeds it (the last test). The status word must match exactly.
"""

from __future__ import annotations

import numpy as np
import pytest

import core_golden as golden

RTOL = 1e-9


@pytest.fixture(scope="module")
def stored():
    return golden.load()


def _worst(now: np.ndarray, ref: np.ndarray) -> float:
    """max |now − ref| / max|ref| per column, the worst column."""
    scale = np.maximum(np.abs(ref).max(axis=0), 1e-12)
    return float((np.abs(now - ref).max(axis=0) / scale).max())


@pytest.mark.parametrize("trial", [t[0] for t in golden.TRIALS])
@pytest.mark.parametrize("config", list(golden.CONFIGS))
def test_the_core_reproduces_its_golden_run(stored, config, trial):
    inputs, params, expected = stored
    cmds, diags = golden.replay(golden.params_from_dict(params[config]), inputs[trial])
    ref = expected[config, trial]
    assert cmds.shape[0] == ref["rotor_thrust"].shape[0] == len(inputs[trial]["dt"]) - 1
    np.testing.assert_array_equal(cmds[:, 8].astype(np.uint32), ref["flags"])
    worst = {"rotor_thrust": _worst(cmds[:, :4], ref["rotor_thrust"])}
    for key in golden.DIAG_KEYS:
        if key in ref:
            n = len(ref[key])
            worst[key] = _worst(diags[key].reshape(n, -1), ref[key].reshape(n, -1))
    bad = {k: v for k, v in worst.items() if v > RTOL}
    assert not bad, bad


def test_the_trials_exercise_the_core(stored):
    """The inputs contain what the configurations differ in: a manoeuvre restart, position ticks
    at 100 Hz, saturated rotors, and with the paper's fixed c a tilt-limited step and a clamped ω_d."""
    inputs, _, expected = stored
    fl = inputs["setpoint"]["flags"]
    assert np.count_nonzero(fl & 8) == 1
    assert 180 <= np.count_nonzero(fl & 1) <= 220
    seen = lambda name, flag: np.any(expected[name, "setpoint"]["flags"] & golden_flag(flag))  # noqa: E731
    assert seen("paper", "thrust_saturated") and seen("paper", "torque_saturated")
    assert seen("fixed_c", "tilt_limited") and seen("fixed_c", "omega_d_clamped")
    assert not seen("no_limits", "tilt_limited")
    # The ablations change the outputs (each row tests something of its own).
    base = expected["paper", "setpoint"]["rotor_thrust"]
    for name in golden.CONFIGS:
        if name != "paper":
            assert _worst(expected[name, "setpoint"]["rotor_thrust"], base) > 1e-4, name


def golden_flag(name: str) -> int:
    from pregme.control.core import STATUS_FLAGS

    return STATUS_FLAGS[name]


def test_the_tolerance_sees_a_gain_change_of_one_part_in_a_million(stored):
    inputs, params, expected = stored
    p = dict(params["paper"])
    p["attitude.K"] = p["attitude.K"] * (1 + 1e-6)
    cmds, _ = golden.replay(golden.params_from_dict(p), inputs["setpoint"])
    assert _worst(cmds[:, :4], expected["paper", "setpoint"]["rotor_thrust"]) > 10 * RTOL

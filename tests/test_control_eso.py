"""The variable-gain ESO through pregme.control (the equations' tests are in cpp/tests/eso_test.cpp)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pregme import _core
from pregme.control import VariableGainESO
from pregme.errors import ConfigError
from reference_pregme import Eso, g_fun

W, D = 0.5, 5.0


def test_gain_function_has_no_overflow_at_large_errors_and_matches_the_formula():
    for e in (1e3, -1e3, 1e8):
        assert _core.gain_function(e, W, D) == pytest.approx(e / W, rel=1e-12)
    for e in np.linspace(-20, 20, 81):
        assert _core.gain_function(e, W, D) == pytest.approx(float(g_fun(e, W, D)), rel=1e-12, abs=1e-15)


def test_converges_to_a_constant_delta():
    eso = VariableGainESO(alpha=1.0, eps=0.25)
    dt, delta = 0.004, np.array([2.0, -1.0, 0.5])
    x = np.zeros(3)
    eso.reset(x)
    for k in range(5000):
        u = np.array([np.cos(k * dt), 0.0, 1.0])
        x = x + dt * (delta + u)  # x' = Δ + u with u held over the interval: exact
        eso.update(x, u, dt)
    np.testing.assert_allclose(eso.estimate, delta, rtol=1e-3)


def test_small_error_bandwidth_is_alpha_over_eps_times_w_plus_half_d():
    eso = VariableGainESO(alpha=[0.1, 1.0, 2.0], eps=[0.5, 0.25, 0.1])
    np.testing.assert_allclose(eso.small_error_bandwidth(),
                               np.array([0.1, 1.0, 2.0]) / (np.array([0.5, 0.25, 0.1]) * (W + D / 2)))
    lin = VariableGainESO(alpha=1.0, eps=0.25, gain="linear")
    np.testing.assert_allclose(lin.small_error_bandwidth(), 1.0 / (0.25 * W))


@settings(max_examples=25, deadline=None)
@given(alpha=st.floats(0.05, 5.0), eps=st.floats(0.01, 0.99), dt=st.floats(1e-4, 0.02),
       seed=st.integers(0, 2**31 - 1))
def test_agrees_with_the_numpy_oracle_on_random_signals(alpha, eps, dt, seed):
    rng = np.random.default_rng(seed)
    core = VariableGainESO(alpha, eps, W, D)
    ref = Eso([alpha] * 3, [eps] * 3, W, D)
    x = rng.normal(size=3)
    core.reset(x)
    ref.reset(x)
    for _ in range(30):
        x = x + rng.normal(scale=3.0, size=3) * dt * 10
        u = rng.normal(scale=5.0, size=3)
        core.update(x, u, dt)
        ref.update(x, u, dt)
        np.testing.assert_allclose(core.estimate, ref.dh, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("kwargs,name", [({"alpha": 0.0}, "alpha"), ({"alpha": -1}, "alpha"),
                                         ({"eps": 0.0}, "eps"), ({"eps": 1.0}, "eps"), ({"eps": 1.5}, "eps"),
                                         ({"w": 0}, "w"), ({"d": -1}, "d"), ({"gain": "cubic"}, "gain"),
                                         ({"alpha": float("nan")}, "alpha")])
def test_bad_parameters_raise_an_error_naming_them(kwargs, name):
    with pytest.raises(ConfigError, match=name):
        VariableGainESO(**kwargs)


def test_bad_input_raises_and_update_needs_reset():
    eso = VariableGainESO()
    with pytest.raises(RuntimeError, match="reset"):
        eso.update(np.zeros(3), np.zeros(3), 0.01)
    eso.reset(np.zeros(3))
    with pytest.raises(ValueError, match="x"):
        eso.update([np.nan, 0, 0], np.zeros(3), 0.01)
    with pytest.raises(ValueError, match="u"):
        eso.update(np.zeros(3), [0, np.inf, 0], 0.01)
    with pytest.raises(ConfigError, match="dt"):
        eso.update(np.zeros(3), np.zeros(3), 0.0)

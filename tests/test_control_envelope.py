"""Envelope ρ(t) and preset trajectory β(t) through pregme.control, with the lemma as a property."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pregme.control import PerformanceEnvelope, PresetTrajectory
from pregme.errors import ConfigError
from reference_pregme import preset


def test_beta_starts_on_the_error_and_its_rate():
    pre = PresetTrajectory(rho0=3.0, rho_inf=0.05, l=1.0, c=5.0)
    xi0, xi0_dot = np.array([0.8, -0.8, 0.8]), np.array([0.1, 0.0, -0.3])
    pre.restart(xi0, xi0_dot)
    b, bd, _ = pre.sample(0.0)
    np.testing.assert_allclose(b, xi0, atol=1e-15)
    np.testing.assert_allclose(bd, xi0_dot, atol=1e-14)
    np.testing.assert_allclose(pre.b, 1.0 * xi0 + xi0_dot)


def test_derivatives_match_finite_differences_and_the_oracle():
    pre = PresetTrajectory(rho0=[3, 3, 3], rho_inf=0.05, l=[0.5, 1.0, 3.0], c=[5.0, 0.3, 12.0])
    xi0, xi0_dot = np.array([0.8, -1.2, 0.05]), np.array([-0.5, 2.0, 0.0])
    pre.restart(xi0, xi0_dot)
    h = 1e-5
    for t in np.linspace(0.01, 6, 25):
        b, bd, bdd = pre.sample(t)
        np.testing.assert_allclose((pre.sample(t + h)[0] - pre.sample(t - h)[0]) / (2 * h), bd, atol=1e-8)
        np.testing.assert_allclose((pre.sample(t + h)[1] - pre.sample(t - h)[1]) / (2 * h), bdd, atol=1e-8)
        rb, rbd, rbdd = preset(xi0, pre.b, np.array([0.5, 1.0, 3.0]), np.array([5.0, 0.3, 12.0]), t)
        np.testing.assert_allclose([b, bd, bdd], [rb, rbd, rbdd], rtol=1e-12, atol=1e-14)


@settings(max_examples=300, deadline=None)
@given(rho_inf=st.floats(0.01, 0.5), extra=st.floats(0.05, 3.0), l=st.floats(0.1, 3.0),
       eps_frac=st.floats(0.0, 0.99), e0_frac=st.floats(-0.999, 0.999), e0_dot=st.floats(-3.0, 3.0),
       c_margin=st.floats(1e-3, 3.0))
def test_lemma_beta_stays_inside_rho_minus_eps(rho_inf, extra, l, eps_frac, e0_frac, e0_dot, c_margin):
    """c > |b|/(ρ0 − |ξ̃(0)| − ε)  ⇒  |β(t)| < ρ(t) − ε for all t >= 0."""
    rho0 = rho_inf + extra
    eps = eps_frac * rho_inf
    e0 = e0_frac * (rho0 - eps)
    b = l * e0 + e0_dot
    c = abs(b) / (rho0 - abs(e0) - eps) * (1 + c_margin) + 1e-6
    pre = PresetTrajectory(rho0, rho_inf, l, c)
    env = PerformanceEnvelope(rho0, rho_inf, l, c)
    pre.restart([e0] * 3, [e0_dot] * 3)
    for t in np.linspace(0.0, 12.0 / l, 400):
        assert abs(pre.sample(t)[0][0]) < env.rho(t)[0] - eps


def test_envelope_and_restart():
    env = PerformanceEnvelope(rho0=0.4, rho_inf=0.06, l=1.0)
    np.testing.assert_allclose(env.rho(0.0), 0.4)
    np.testing.assert_allclose(env.rho(1.0), 0.34 * np.exp(-1) + 0.06)
    pre = PresetTrajectory(rho0=0.4, rho_inf=0.06, l=1.0, c=5.0)
    pre.restart([0.1, 0, 0], [0, 0, 0])
    pre.restart([-0.2, 0.1, 0], [0, 0, 0])  # a new manoeuvre
    np.testing.assert_allclose(pre.sample(0.0)[0], [-0.2, 0.1, 0])


def test_bad_input():
    with pytest.raises(ConfigError, match="rho0"):
        PresetTrajectory(rho0=0.05, rho_inf=0.05, l=1, c=5)
    with pytest.raises(ConfigError, match="c"):
        PresetTrajectory(rho0=1, rho_inf=0.05, l=1, c=0)
    with pytest.raises(ConfigError, match="l"):
        PerformanceEnvelope(rho0=1, rho_inf=0.05, l=-1)
    pre = PresetTrajectory(rho0=1.0, rho_inf=0.05, l=1, c=5)
    with pytest.raises(ValueError, match="rho0"):
        pre.restart([1.0, 0, 0], [0, 0, 0])  # ρ0 <= |ξ̃(0)|
    with pytest.raises(ValueError, match="xi0"):
        pre.restart([np.nan, 0, 0], [0, 0, 0])

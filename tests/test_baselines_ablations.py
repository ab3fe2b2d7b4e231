"""Baselines II and III differ from PreGME only in the switched term.

Baseline II (``baseline-2``): Δ̂ ≡ 0 in both laws. Baseline III (``baseline-3``): β ≡ 0. Each test
feeds PreGME and the ablation the same measurements from the same reset and checks that their
outputs differ by exactly the switched term of the laws (DESIGN.md):
``T_vec = m(g n + Δ̂_v − p_d'' − β_p'' + Λ_p z_p' + K_p s_p)``, ``τ = 2 I Q⁻¹(−f − ½QΔ̂_ω + ...)``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pregme.vehicle import VehicleInfo
from pregme.controllers.registry import make_controller

pytest.importorskip("pregme._core")
from pregme.control.config import get_preset  # noqa: E402
from pregme.control.core import PreGMEController  # noqa: E402

E3 = np.array([0.0, 0.0, 1.0])
DT = 0.004  # the attitude tick of the PreGME adapter (250 Hz)


@pytest.fixture(scope="module")
def vehicle() -> VehicleInfo:
    r = 0.45 / np.sqrt(2.0)
    return VehicleInfo(
        mass_total_kg=7.929, mass_base_kg=5.4, inertia_base_B=np.diag([0.192, 0.189, 0.305]),
        rotor_pos_B=np.array([[r, r, -0.07], [-r, -r, -0.07], [r, -r, -0.07], [-r, r, -0.07]]),
        rotor_spin=np.array([1.0, 1.0, -1.0, -1.0]), yaw_moment_coeff_m=0.025,
        thrust_min_N=0.0, thrust_max_N=41.3, motor_time_constant_s=0.05, gravity_mps2=9.81)


def _fields_that_differ(a, b) -> set[str]:
    return {f.name for f in dataclasses.fields(a) if getattr(a, f.name) != getattr(b, f.name)}


@pytest.mark.parametrize("name, switch", [("baseline-2", "eso_compensation"),
                                          ("baseline-3", "preset_trajectory"),
                                          ("gme-linear", "observer_gain")])
def test_registered_ablation_changes_only_its_switch(vehicle, name, switch):
    ref = make_controller("pregme", vehicle).config
    abl = make_controller(name, vehicle).config
    assert _fields_that_differ(ref, abl) == {switch}


def _pair(vehicle, **switch):
    paper = get_preset("paper")
    return PreGMEController(vehicle, paper), PreGMEController(vehicle, paper.replace(**switch))


# A state off the setpoint, moving and rotating, level: every term of both laws is non-zero.
P0 = np.array([0.3, -0.2, -1.4])
P_D = np.array([0.0, 0.0, -1.5])
Q_LEVEL = np.array([1.0, 0.0, 0.0, 0.0])


def test_baseline_2_thrust_vector_lacks_exactly_m_delta_hat_v(vehicle):
    full, abl = _pair(vehicle, eso_compensation=False)
    for c in (full, abl):
        c.reset(P0, np.zeros(3), Q_LEVEL, np.zeros(3), P_D)
    v1, w1 = np.array([0.05, 0.02, -0.03]), np.array([0.1, -0.05, 0.02])
    for c in (full, abl):
        c.update(P0, v1, Q_LEVEL, w1, P_D, dt=DT, position_tick=True)
    d_full, d_abl = full.diagnostics(), abl.diagnostics()
    # Same observer (it still runs in Baseline II), visibly non-zero.
    np.testing.assert_allclose(d_abl["delta_hat_v"], d_full["delta_hat_v"], rtol=0, atol=1e-15)
    assert np.linalg.norm(d_full["delta_hat_v"]) > 1e-3
    np.testing.assert_allclose(d_full["T_vec"] - d_abl["T_vec"],
                               vehicle.mass_total_kg * d_full["delta_hat_v"], rtol=1e-9, atol=1e-12)
    # Everything else in the position law is the same.
    for key in ("beta_p", "z_p", "s_p", "rho_p"):
        np.testing.assert_allclose(d_full[key], d_abl[key], rtol=0, atol=1e-15)


def test_baseline_2_torque_lacks_exactly_minus_inertia_times_delta_hat_w(vehicle):
    full, abl = _pair(vehicle, eso_compensation=False)
    for c in (full, abl):
        c.reset(P0, np.zeros(3), Q_LEVEL, np.zeros(3), P_D)
    w1 = np.array([0.1, -0.05, 0.02])
    # No position tick: R_d, T and ω_d are the reset's in both, so only the attitude law acts.
    out = [c.update(P0, np.zeros(3), Q_LEVEL, w1, P_D, dt=DT, position_tick=False) for c in (full, abl)]
    d_full, d_abl = full.diagnostics(), abl.diagnostics()
    np.testing.assert_allclose(d_full["R_d"], d_abl["R_d"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(d_abl["delta_hat_w"], d_full["delta_hat_w"], rtol=0, atol=1e-15)
    assert np.linalg.norm(d_full["delta_hat_w"]) > 1e-2
    # τ = 2 I Q⁻¹(... − ½ Q Δ̂_ω) ⇒ the Δ̂ part is −I Δ̂_ω, whatever Q is.
    np.testing.assert_allclose(d_full["torque_cmd"] - d_abl["torque_cmd"],
                               -vehicle.inertia_base_B @ d_full["delta_hat_w"], rtol=1e-9, atol=1e-12)
    assert not np.allclose(out[0].torque, out[1].torque)


def _beta_ddot(t, xi0, xi0_dot, l, c):
    """β'' of β(t) = β0 e^{−lt} + (b/c)(1 − e^{−ct}) e^{−lt}, b = l ξ0 + ξ0' (independent of the core)."""
    b = l * xi0 + xi0_dot
    el, elc = np.exp(-l * t), np.exp(-(l + c) * t)
    return l * l * xi0 * el + (b / c) * (l * l * el - (l + c) ** 2 * elc)


def _position_law_residual(d, vehicle, a_d, lam, k):
    """T_vec/m − g n − Δ̂_v + p_d'' − (Λ + K) s + Λ² z, which the law makes equal to −β''."""
    m, g = vehicle.mass_total_kg, vehicle.gravity_mps2
    return (d["T_vec"] / m - g * E3 - d["delta_hat_v"] + a_d - (lam + k) * d["s_p"] + lam * lam * d["z_p"])


def test_baseline_3_drops_exactly_the_preset_trajectory(vehicle):
    full, abl = _pair(vehicle, preset_trajectory=False)
    pos = get_preset("paper").position
    lam, k, l, c = (np.array(x) for x in (pos.Lambda, pos.K, pos.l, pos.c))
    for ctl in (full, abl):
        ctl.reset(P0, np.zeros(3), Q_LEVEL, np.zeros(3), P_D)
    v1 = np.array([0.05, 0.02, -0.03])
    for ctl in (full, abl):
        ctl.update(P0, v1, Q_LEVEL, np.zeros(3), P_D, dt=DT, position_tick=True)
    d_full, d_abl = full.diagnostics(), abl.diagnostics()
    t = d_full["t_manoeuvre_p"]
    assert t == pytest.approx(DT)
    xi0 = P0 - P_D
    # PreGME: z = ξ̃ − β with β from the initial error; the law carries −β''.
    np.testing.assert_allclose(_position_law_residual(d_full, vehicle, np.zeros(3), lam, k),
                               -_beta_ddot(t, xi0, np.zeros(3), l, c), rtol=1e-6, atol=1e-9)
    # Baseline III: β ≡ 0, z = ξ̃, and the same law without the β'' term.
    np.testing.assert_array_equal(d_abl["beta_p"], np.zeros(3))
    np.testing.assert_allclose(d_abl["z_p"], xi0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(_position_law_residual(d_abl, vehicle, np.zeros(3), lam, k),
                               np.zeros(3), rtol=0, atol=1e-9)
    # And the attitude preset is off too.
    np.testing.assert_array_equal(d_abl["beta_q"], np.zeros(3))
    np.testing.assert_allclose(d_abl["z_q"], d_abl["q_err"][1:], rtol=0, atol=1e-12)


def test_ablations_match_pregme_when_the_switched_term_is_zero(vehicle):
    """At the setpoint and at rest Δ̂ = 0 and β = 0, so all three give the same command."""
    ctls = [PreGMEController(vehicle, get_preset("paper").replace(**kw))
            for kw in ({}, {"eso_compensation": False}, {"preset_trajectory": False})]
    outs = []
    for c in ctls:
        c.reset(P_D, np.zeros(3), Q_LEVEL, np.zeros(3), P_D)
        outs.append(c.update(P_D, np.zeros(3), Q_LEVEL, np.zeros(3), P_D, dt=DT, position_tick=True))
    for o in outs[1:]:
        np.testing.assert_allclose(o.rotor_thrust, outs[0].rotor_thrust, rtol=0, atol=1e-12)

"""The ESC curve of normalised-command controllers (``VehicleInfo.esc_omega_min_ratio``): the map,
its inverse and slope, the vehicle tables, and px4 hovering through it on q940."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pregme.controllers.base import (Reference, SensorData, hover_command, motor_command, motor_thrust_N,
                                     motor_thrust_slope_N)
from pregme.errors import ConfigError
from pregme.sim.plant import Plant


@pytest.fixture(scope="module")
def q940():
    return Plant(vehicle="q940").vehicle_info


@pytest.fixture(scope="module")
def paper():
    return Plant().vehicle_info


def test_the_tables_state_the_curve(paper, q940):
    assert paper.esc_omega_min_ratio is None  # thrust linear in the command
    assert q940.esc_omega_min_ratio == 0.15   # SIM_GZ_EC_MIN / MAX = 150 / 1000 rad/s


def test_q940_curve_is_gazebos_motor_model(q940):
    """thrust = motorConstant ω² with ω = 150 + 850 o rad/s (motorConstant 2.8e-5 N s²)."""
    o = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(motor_thrust_N(o, q940), 2.8e-5 * (150.0 + 850.0 * o) ** 2, rtol=1e-12)
    # Out-of-range commands are clipped like the ESC clips them.
    np.testing.assert_allclose(motor_thrust_N([-1.0, 2.0], q940), [2.8e-5 * 150.0**2, 28.0], rtol=1e-12)


@pytest.mark.parametrize("which", ["paper", "q940"])
def test_inverse_and_slope(which, request):
    vi = request.getfixturevalue(which)
    o = np.linspace(0.0, 1.0, 101)
    np.testing.assert_allclose(motor_command(motor_thrust_N(o, vi), vi), o, atol=1e-12)
    inner = o[1:-1]
    h = 1e-6
    fd = (motor_thrust_N(inner + h, vi) - motor_thrust_N(inner - h, vi)) / (2 * h)
    np.testing.assert_allclose(motor_thrust_slope_N(inner, vi), fd, rtol=1e-6)
    # Hover: four rotors at the hover command carry the weight.
    weight = vi.mass_total_kg * vi.gravity_mps2
    assert 4 * motor_thrust_N(hover_command(vi), vi) == pytest.approx(weight, rel=1e-12)


def test_a_linear_vehicle_is_unchanged(paper):
    o = np.array([0.0, 0.3, 1.0])
    np.testing.assert_array_equal(motor_thrust_N(o, paper), paper.thrust_max_N * o)
    np.testing.assert_array_equal(motor_thrust_slope_N(o, paper), np.full(3, paper.thrust_max_N))


@pytest.mark.parametrize("bad", [1.5, -0.1, True, "0.15"])
def test_bad_ratio_names_the_parameter(monkeypatch, bad):
    from pregme.sim import model_builder as mb

    load = mb.load_parameters

    def patched(vehicle="paper"):
        params = load(vehicle)
        params["rotors"]["esc_omega_min_ratio"] = bad
        return params

    monkeypatch.setattr(mb, "load_parameters", patched)
    with pytest.raises(ConfigError, match=r"esc_omega_min_ratio=.*\[0, 1\)"):
        Plant(vehicle="q940")


def _rest(vi, t):
    return SensorData(t=t, p_W=np.array([0.0, 0.0, -2.0]), v_W=np.zeros(3), q_WB=np.array([1.0, 0, 0, 0]),
                      omega_B=np.zeros(3), accel_B=np.zeros(3), joint_pos=np.zeros(6), joint_vel=np.zeros(6),
                      mocap_stamp=t, mocap_new=True)


def test_px4_hovers_through_the_curve(q940):
    """At rest on the setpoint px4's rotors carry m g / 4 each on q940; with the curve ignored
    (the linear map at the curve's hover command, 0.79) they would give 22 N instead of 19 N."""
    from pregme.controllers.px4 import make_px4

    c = make_px4(q940)
    assert c.params.position.hover_thrust == pytest.approx(hover_command(q940, use_weight=False))
    ref = Reference(p_W=np.array([0.0, 0.0, -2.0]))
    c.reset(_rest(q940, 0.0), ref)
    cmd = None
    for k in range(50):
        cmd = c.update(_rest(q940, k / c.rate_hz), ref, 1.0 / c.rate_hz)
    np.testing.assert_allclose(cmd.rotor_thrust_N, q940.mass_total_kg * q940.gravity_mps2 / 4, rtol=0.02)
    linear = dataclasses.replace(q940, esc_omega_min_ratio=None)
    assert hover_command(linear) * q940.thrust_max_N < 0.9 * hover_command(q940) * q940.thrust_max_N

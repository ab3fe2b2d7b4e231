"""The PX4 and INDI adapters: option checking, the thrust model, never a NaN command."""

from __future__ import annotations

import numpy as np
import pytest

from pregme.controllers.base import Controller, Reference, SensorData
from pregme.vehicle import VehicleInfo
from pregme.errors import ConfigError

pytest.importorskip("pregme._core")
from pregme.controllers.indi import default_gains, make_indi  # noqa: E402
from pregme.controllers.px4 import B_REF, control_effectiveness, make_px4, px4_cascade_params  # noqa: E402

L_ARM = 0.45      # rotor distance from the centre, m
T_MAX = 41.3


@pytest.fixture(scope="module")
def vehicle() -> VehicleInfo:
    r = L_ARM / np.sqrt(2.0)
    return VehicleInfo(
        mass_total_kg=7.929, mass_base_kg=5.4, inertia_base_B=np.diag([0.192, 0.189, 0.305]),
        rotor_pos_B=np.array([[r, r, -0.07], [-r, -r, -0.07], [r, -r, -0.07], [-r, r, -0.07]]),
        rotor_spin=np.array([1.0, 1.0, -1.0, -1.0]), yaw_moment_coeff_m=0.025,
        thrust_min_N=0.0, thrust_max_N=T_MAX, motor_time_constant_s=0.05, gravity_mps2=9.81)


def _sensors(**kw) -> SensorData:
    base = dict(t=0.0, p_W=np.array([0.0, 0.0, -1.5]), v_W=np.zeros(3), q_WB=np.array([1.0, 0, 0, 0]),
                omega_B=np.zeros(3), accel_B=np.array([0.0, 0.0, -9.81]), joint_pos=np.zeros(6),
                joint_vel=np.zeros(6), mocap_stamp=0.0, mocap_new=True)
    base.update(kw)
    return SensorData(**base)


def test_control_effectiveness_matches_the_reference_formula(vehicle):
    b = control_effectiveness(vehicle)
    # Reference §5 (derived): roll/pitch torque per unit command 2·L·T_max; yaw 4·κ·T_max.
    np.testing.assert_allclose(b[0], 2 * L_ARM * T_MAX / 0.192, rtol=1e-5)
    np.testing.assert_allclose(b[1], 2 * L_ARM * T_MAX / 0.189, rtol=1e-5)
    np.testing.assert_allclose(b[2], 4 * 0.025 * T_MAX / 0.305, rtol=1e-5)


def test_rate_gains_are_rescaled_and_the_rest_kept(vehicle):
    p = px4_cascade_params(vehicle)
    scale = B_REF / control_effectiveness(vehicle)
    np.testing.assert_allclose(p.rate.p, np.array([0.15, 0.15, 0.2]) * scale, rtol=1e-12)
    np.testing.assert_allclose(p.rate.i, np.array([0.2, 0.2, 0.1]) * scale, rtol=1e-12)
    np.testing.assert_allclose(p.rate.d, np.array([0.003, 0.003, 0.0]) * scale, rtol=1e-12)
    np.testing.assert_allclose(p.rate.int_lim, 0.3)
    np.testing.assert_allclose(p.attitude.gain, [6.5, 6.5, 2.8])
    np.testing.assert_allclose(p.position.vel_p, [1.8, 1.8, 4.0])
    assert p.position.hover_thrust == pytest.approx(7.929 * 9.81 / (4 * T_MAX))
    unscaled = px4_cascade_params(vehicle, scale_rate_gains=False)
    np.testing.assert_allclose(unscaled.rate.p, [0.15, 0.15, 0.2])


@pytest.mark.parametrize("options, word", [
    ({"MPC_XY_P": -1.0}, "MPC_XY_P"),
    ({"MPC_TILTMAX_AIR": 95.0}, "MPC_TILTMAX_AIR"),
    ({"MPC_XY_VEL_P": 1.0}, "MPC_XY_VEL_P"),
    ({"rate_hz": float("nan")}, "rate_hz"),
    ({"hover_thrust": 0.95}, "hover_thrust"),
])
def test_px4_bad_options_name_the_parameter(vehicle, options, word):
    with pytest.raises(ConfigError, match=word):
        make_px4(vehicle, **options)


@pytest.mark.parametrize("options, word", [
    ({"filter_cutoff_hz": 400.0}, "filter_cutoff_hz"),
    ({"k_att": [1.0, -1.0, 1.0]}, "k_att"),
    ({"gain": 1.0}, "gain"),
    ({"tilt_max_deg": 0.0}, "tilt_max_deg"),
])
def test_indi_bad_options_name_the_parameter(vehicle, options, word):
    with pytest.raises(ConfigError, match=word):
        make_indi(vehicle, **options)


def test_indi_gains_follow_the_actuator_time_constant():
    g = default_gains(0.05)
    np.testing.assert_allclose(g["k_rate"], [10.0, 10.0, 5.0])
    # Without lag the attitude loop s² + K_Ω s + K_η has damping 0.8 on roll/pitch.
    np.testing.assert_allclose(g["k_rate"][0] / (2 * np.sqrt(g["k_att"][0])), 0.8)
    # Position: ω_n = √(K_p K_v) a quarter of the attitude ω_n, damping 0.9.
    np.testing.assert_allclose(np.sqrt(g["k_pos"][0] * g["k_vel"][0]), np.sqrt(g["k_att"][0]) / 4)
    np.testing.assert_allclose(0.5 * np.sqrt(g["k_vel"][0] / g["k_pos"][0]), 0.9)


@pytest.mark.parametrize("make", [make_px4, make_indi])
def test_hover_command_is_the_weight_split_evenly(vehicle, make):
    c = make(vehicle)
    assert isinstance(c, Controller)
    ref = Reference(p_W=np.array([0.0, 0.0, -1.5]))
    c.reset(_sensors(), ref)
    cmd = None
    for k in range(50):
        cmd = c.update(_sensors(t=k / c.rate_hz, mocap_new=(k % 5 == 0)), ref, 1.0 / c.rate_hz)
    weight = vehicle.mass_total_kg * vehicle.gravity_mps2
    np.testing.assert_allclose(cmd.rotor_thrust_N, weight / 4, rtol=0.02)
    # The reported wrench is that of the rotor thrusts (base.py: yaw = spin κ f).
    assert cmd.thrust_N == pytest.approx(cmd.rotor_thrust_N.sum())
    r = vehicle.rotor_pos_B
    f = cmd.rotor_thrust_N
    torque = np.cross(r, np.column_stack([np.zeros(4), np.zeros(4), -f])).sum(axis=0)
    torque[2] += np.sum(vehicle.rotor_spin * vehicle.yaw_moment_coeff_m * f)
    np.testing.assert_allclose(cmd.torque_B, torque, atol=1e-9)


@pytest.mark.parametrize("make", [make_px4, make_indi])
@pytest.mark.parametrize("bad", ["p_W", "v_W", "q_WB", "omega_B", "accel_B"])
def test_a_nan_input_never_becomes_a_nan_command(vehicle, make, bad):
    c = make(vehicle)
    ref = Reference(p_W=np.array([0.0, 0.0, -1.5]))
    c.reset(_sensors(), ref)
    for k in range(10):
        c.update(_sensors(t=k / c.rate_hz), ref, 1.0 / c.rate_hz)
    for k in range(10, 30):
        s = _sensors(t=k / c.rate_hz)
        setattr(s, bad, np.full_like(getattr(s, bad), np.nan))
        cmd = c.update(s, ref, 1.0 / c.rate_hz)
        assert np.all(np.isfinite(cmd.rotor_thrust_N))
        assert np.all((cmd.rotor_thrust_N >= vehicle.thrust_min_N) & (cmd.rotor_thrust_N <= vehicle.thrust_max_N))
        assert np.isfinite(cmd.thrust_N) and np.all(np.isfinite(cmd.torque_B))

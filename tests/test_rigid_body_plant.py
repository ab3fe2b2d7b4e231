"""The non-MuJoCo test plant (pregme.sim.rigid_body): its physics against closed forms."""

import math

import numpy as np
import pytest

from pregme.vehicle import rotor_wrench_matrix
from pregme.errors import ConfigError
from pregme.sim.rigid_body import RigidBodyPlant, quat_mul, quat_to_rot, vehicle_info

VEH = vehicle_info("paper")
HOVER = VEH.mass_total_kg * VEH.gravity_mps2 / 4.0


def test_hover_is_an_equilibrium():
    p = RigidBodyPlant(VEH)
    p.step(np.full(4, HOVER), 1.0)
    assert np.max(np.abs(p.state.p_W - [0.0, 0.0, -2.0])) < 1e-9
    assert np.max(np.abs(p.state.omega_B)) < 1e-9


def test_free_fall_without_lag():
    p = RigidBodyPlant(VEH, motor_tau_s=0.0)
    p.step(np.zeros(4), 0.5)
    assert p.state.p_W[2] == pytest.approx(-2.0 + 0.5 * VEH.gravity_mps2 * 0.25, rel=1e-9)  # NED: falls = +z


def test_rotor_lag_is_first_order_and_exact():
    p = RigidBodyPlant(VEH, motor_tau_s=0.05)
    cmd = np.array([10.0, 20.0, 30.0, 5.0])
    p.step(cmd, 0.03)
    expect = cmd + (HOVER - cmd) * math.exp(-0.03 / 0.05)
    assert np.allclose(p.rotor_thrust, expect, rtol=1e-12)


def test_torque_matches_the_rotor_wrench_matrix_and_com_offset_moves_it():
    f = np.array([HOVER + 1.0, HOVER - 1.0, HOVER + 0.5, HOVER - 0.5])
    W = rotor_wrench_matrix(VEH)  # independent construction of (τ, T) from rotor thrusts
    p = RigidBodyPlant(VEH, motor_tau_s=0.0)
    h = 1e-4
    p.step(f, h)
    wdot = p.state.omega_B / h
    assert np.allclose(VEH.inertia_base_B @ wdot, W[:3] @ f, rtol=1e-3)
    c = np.array([0.02, 0.0, 0.0])
    q = RigidBodyPlant(VEH, motor_tau_s=0.0, com_offset_B=c)
    q.step(np.full(4, HOVER), h)
    # equal thrusts about a centre of mass moved forward: τ = c × (T n)... = −c × (−T n)
    tau = np.cross(-c, np.array([0.0, 0.0, -4.0 * HOVER]))
    assert np.allclose(VEH.inertia_base_B @ (q.state.omega_B / h), tau, rtol=1e-3, atol=1e-9)
    assert tau[1] < 0  # forward CoM pitches the nose down (negative about y in FRD)


def test_quaternion_helpers_agree():
    a = np.array([math.cos(0.3), math.sin(0.3), 0.0, 0.0])
    b = np.array([math.cos(0.2), 0.0, math.sin(0.2), 0.0])
    assert np.allclose(quat_to_rot(quat_mul(a, b)), quat_to_rot(a) @ quat_to_rot(b), atol=1e-12)


def test_bad_plant_numbers_name_the_parameter():
    with pytest.raises(ConfigError, match="motor_tau_s"):
        RigidBodyPlant(VEH, motor_tau_s=-1.0)
    with pytest.raises(ConfigError, match="inertia_scale"):
        RigidBodyPlant(VEH, inertia_scale=0.0)
    with pytest.raises(ConfigError, match="com_offset_B"):
        RigidBodyPlant(VEH, com_offset_B=(math.nan, 0, 0))

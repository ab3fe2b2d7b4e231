"""Every registered controller on a hexa-X and an octo-X built by hand (issue 22: N rotors through
the controllers): finite (N,) thrusts inside the limits, a hover that holds the weight, the
commanded wrench equal to W f; a layout without independent roll, pitch, yaw and thrust, or a rotor
count the cores are not built for, refused in one line."""

import math

import numpy as np
import pytest

from pregme.controllers.base import Reference, SensorData, hover_command, rotor_count
from pregme.controllers.registry import CONTROLLERS, make_controller
from pregme.errors import ConfigError
from pregme.vehicle import VehicleInfo, rotor_wrench_matrix

MASS, G = 2.1, 9.81


def _t_max(n: int) -> float:
    """Per-rotor maximum with the hover at half of it (inside every preset's thrust range)."""
    return MASS * G / (0.5 * n)


def _ring(n: int, radius: float = 0.25, tilt_deg: float = 0.0) -> VehicleInfo:
    """n rotors on a ring, the first at +30° (hexa-X) or +22.5° (octo-X) from the nose, alternating
    CCW/CW around the ring; optional alternating tilt about the radial line (axes stay unit)."""
    phi = np.pi / n + 2.0 * np.pi * np.arange(n) / n
    pos = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), np.full(n, -0.03)])
    spin = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    axes = None
    if tilt_deg:
        t = np.radians(tilt_deg) * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
        # −z_B turned by t about the radial line (cos φ, sin φ, 0): the tangential component ∓ sin t
        axes = np.column_stack([np.sin(t) * np.sin(phi), -np.sin(t) * np.cos(phi), -np.cos(t)])
    return VehicleInfo(mass_total_kg=MASS, mass_base_kg=1.6, inertia_base_B=np.diag([0.03, 0.03, 0.055]),
                       rotor_pos_B=pos, rotor_spin=spin, yaw_moment_coeff_m=0.016, thrust_min_N=0.0,
                       thrust_max_N=_t_max(n), motor_time_constant_s=0.03, gravity_mps2=G,
                       arm_joint_names=("j1", "j2", "j3"), rotor_axis_B=axes)


def _sensors(k: int, t: float = 0.0, p=(0.0, 0.0, -1.5)) -> SensorData:
    return SensorData(t=t, p_W=np.array(p, float), v_W=np.zeros(3), q_WB=np.array([1.0, 0, 0, 0]),
                      omega_B=np.zeros(3), accel_B=np.array([0.0, 0.0, -G]), joint_pos=np.zeros(k),
                      joint_vel=np.zeros(k), mocap_stamp=t, mocap_new=True)


@pytest.mark.parametrize("n", [6, 8])
@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_every_controller_hovers_an_n_rotor_vehicle_with_finite_n_thrusts(name, n):
    v = _ring(n)
    ctrl = make_controller(name, v)
    ref = Reference(p_W=np.array([0.0, 0.0, -1.5]))
    ctrl.reset(_sensors(3), ref)
    dt = 1.0 / ctrl.rate_hz
    W = rotor_wrench_matrix(v)
    for i in range(1, 60):
        cmd = ctrl.update(_sensors(3, t=i * dt), ref, dt)
        f = np.asarray(cmd.rotor_thrust_N)
        assert f.shape == (n,)
        assert np.all(np.isfinite(f)) and np.all(f >= -1e-12) and np.all(f <= _t_max(n) + 1e-12)
        np.testing.assert_allclose(W @ f, np.r_[cmd.torque_B, cmd.thrust_N], atol=1e-9)
    # At hover on the setpoint: the collective carries the weight (to the loops' transients).
    assert cmd.thrust_N == pytest.approx(MASS * G, rel=0.05)
    assert np.max(np.abs(cmd.torque_B)) < 0.05 * MASS * G * 0.25


def test_the_hover_command_shares_the_weight_among_the_n_rotors():
    for n in (4, 6, 8):
        assert hover_command(_ring(n), use_weight=False) == pytest.approx(0.5)


def test_a_tilted_hexa_flies_every_controller_with_finite_thrusts():
    # The controllers model upright rotors: tilt is the plant's model error, never a NaN.
    v = _ring(6, tilt_deg=10.0)
    for name in sorted(CONTROLLERS):
        ctrl = make_controller(name, v)
        ref = Reference(p_W=np.array([0.0, 0.0, -1.5]))
        ctrl.reset(_sensors(3), ref)
        cmd = ctrl.update(_sensors(3, t=0.004), ref, 0.004)
        assert np.asarray(cmd.rotor_thrust_N).shape == (6,) and np.all(np.isfinite(cmd.rotor_thrust_N))


def _coaxial_without_yaw(n: int = 6) -> VehicleInfo:
    # Every rotor spins the same way: no yaw torque independent of thrust (rank 3).
    v = _ring(n)
    return VehicleInfo(**{**v.__dict__, "rotor_spin": np.ones(n)})


def _collinear_hexa() -> VehicleInfo:
    # Six rotors on the body's x axis: no roll torque (rank 3).
    v = _ring(6)
    pos = np.column_stack([np.linspace(-0.3, 0.3, 6), np.zeros(6), np.zeros(6)])
    return VehicleInfo(**{**v.__dict__, "rotor_pos_B": pos})


@pytest.mark.parametrize("vehicle", [_coaxial_without_yaw(), _collinear_hexa()], ids=["one-spin", "collinear"])
@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_a_rank_deficient_layout_is_refused_in_one_line(vehicle, name):
    with pytest.raises(ConfigError) as e:
        make_controller(name, vehicle)
    msg = str(e.value)
    assert "\n" not in msg and "roll, pitch, yaw and thrust independently" in msg and "N = 6" in msg


def test_a_rotor_count_the_cores_are_not_built_for_is_refused():
    v = _ring(6)
    five = VehicleInfo(**{**v.__dict__, "rotor_pos_B": v.rotor_pos_B[:5], "rotor_spin": v.rotor_spin[:5]})
    with pytest.raises(ConfigError, match=r"rotor_pos_B: shape \(5, 3\); the controllers fly N = 4, 6 or 8"):
        rotor_count(five)
    for name in sorted(CONTROLLERS):
        with pytest.raises(ConfigError):
            make_controller(name, five)


def test_the_cores_refuse_another_rotor_count_with_one_clear_error():
    from pregme import _core

    g = _core.RotorGeometry()
    g.pos_B, g.spin = np.zeros((5, 3)), np.ones(5)
    with pytest.raises(ValueError, match="5 rotors; the controllers are built for 4, 6 or 8"):
        _core.Allocator().configure(g)
    p = _core.Px4CascadeParams()
    p.rotor_pos, p.rotor_spin = np.zeros((6, 3)), np.ones(5)
    with pytest.raises(ValueError, match="5 spins for 6 rotor positions"):
        _core.Px4Cascade(p)


def test_px4_mixer_scales_keep_the_quad_x_table_and_normalise_a_hexa_as_px4_does():
    from pregme import _core

    pos = np.array([[1, 1, 0], [-1, -1, 0], [1, -1, 0], [-1, 1, 0]], float) * 0.2
    s = np.asarray(_core.px4_mixer_scales(pos, np.array([1.0, 1, -1, -1])))
    np.testing.assert_array_equal(s[0], [-0.707107, 0.707107, 0.707107, -0.707107])
    np.testing.assert_array_equal(s[2], [1.0, 1.0, -1.0, -1.0])
    hexa = _ring(6)
    s = np.asarray(_core.px4_mixer_scales(hexa.rotor_pos_B, hexa.rotor_spin))
    # The normalised pseudo-inverse of A = [-y; x; 0.05 spin; 1]: A s_k ∝ e_k (each column commands one axis).
    A = np.vstack([-hexa.rotor_pos_B[:, 1], hexa.rotor_pos_B[:, 0], 0.05 * hexa.rotor_spin, np.ones(6)])
    M = A @ s.T
    np.testing.assert_allclose(M - np.diag(np.diag(M)), 0.0, atol=1e-12)
    assert np.max(s[2]) == pytest.approx(1.0) and np.mean(s[3]) == pytest.approx(1.0)
    rp = max(np.linalg.norm(s[0]), np.linalg.norm(s[1]))
    assert rp == pytest.approx(math.sqrt(6 / 2))


def test_the_feasibility_check_judges_a_hexa_with_the_right_inverse_the_allocation_takes():
    from pregme.control.config import get_preset
    from pregme.control.feasibility import _wrench_inverse, check_manoeuvre

    v = _ring(6)
    Winv = _wrench_inverse(v)
    np.testing.assert_allclose(rotor_wrench_matrix(v) @ Winv, np.eye(4), atol=1e-12)
    np.testing.assert_allclose(Winv[:, 3], np.full(6, 1.0 / 6.0), atol=1e-12)  # hover: equal shares
    rep = check_manoeuvre(get_preset("paper"), v, step=np.array([0.8, -0.8, 0.8]))
    demands = {d.name: d for d in rep.checks}
    assert demands["collective thrust"].limit == pytest.approx(6 * _t_max(6))
    assert 0.0 < demands["max rotor thrust"].demand < 2.0 * _t_max(6)


def test_the_px4_margin_model_of_a_hexa_has_six_rotors_of_vertical_gain_and_stable_loops():
    from pregme.controllers.peer_margins import analyse_controller_margins, px4_axis_models

    v = _ring(6)
    k_z = px4_axis_models(v)["vertical"].k_z
    # N s T_hover / (m g) on a linear ESC curve: s = T_max, T_hover = 0.5 (hover at half of the maximum)
    assert k_z == pytest.approx(6 * _t_max(6) * 0.5 / (MASS * 9.80665))
    rep = analyse_controller_margins("px4", v)
    assert len(rep.rows) > 0 and rep.ok

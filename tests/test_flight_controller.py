"""pregme-flight: the arm's CoM model against MuJoCo, presets, bad input, and short closed loops."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from pregme.controllers.registry import make_controller
from pregme.errors import ConfigError
from pregme.sim.plant import Plant


@pytest.fixture(scope="module")
def paper_plant():
    return Plant()


@pytest.fixture(scope="module")
def q940_plant():
    return Plant(vehicle="q940")


@pytest.mark.parametrize("which", ["paper_plant", "q940_plant"])
def test_com_offset_matches_mujoco_kinematics(which, request):
    """p_C from the controller-side arm model equals MuJoCo's subtree centre of mass (FRD, base frame)."""
    from pregme.controllers.flight import arm_model

    plant = request.getfixturevalue(which)
    arm = arm_model(plant.vehicle_info)
    m, d = plant.model, plant.data
    rng = np.random.default_rng(7)
    base = m.body("base").id
    C = np.diag([1.0, -1.0, -1.0])
    qadr = [m.jnt_qposadr[m.joint(n).id] for n in plant.joint_names]
    for _ in range(5):
        q = rng.uniform(-1.2, 1.2, 6)
        d.qpos[qadr] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        R = d.xmat[base].reshape(3, 3)
        com_W = d.subtree_com[base]
        expected = C @ (R.T @ (com_W - d.xipos[base]))
        np.testing.assert_allclose(arm.com_offset(q), expected, atol=1e-12)
    plant.reset(p_W=np.array([0.0, 0.0, -1.5]))


def test_rate_feedforward_is_the_gravity_torque_of_the_bent_arm(q940_plant):
    """Bent arm, level base: I Δω_c equals m_tot p_C × g (the offset CoM's gravity torque)."""
    from pregme import _core
    from pregme.controllers.flight import arm_model

    plant = q940_plant
    vi = plant.vehicle_info
    arm = arm_model(vi)
    q = np.array([0.0, 0.9, 0.0, 0.0, 0.0, 0.0])
    p_C = arm.com_offset(q)
    assert np.linalg.norm(p_C[:2]) > 0.01  # the bent arm moves the CoM sideways
    dw = _core.flight_com_rate_feedforward(p_C, vi.mass_total_kg, np.eye(3), np.linalg.inv(vi.inertia_base_B))
    # Gravity (down, +z FRD) at an offset r gives τ = m r × g: roll from y-offset, pitch from x-offset.
    tau = vi.mass_total_kg * np.cross(p_C, [0.0, 0.0, 9.8066])
    np.testing.assert_allclose(vi.inertia_base_B @ dw, tau, rtol=1e-12, atol=1e-12)


def test_presets_differ_where_the_reference_says():
    from pregme.controllers.flight import PRESETS

    a, b = PRESETS["v1.13-port"], PRESETS["latest"]
    assert a["k_p"] == 1.0 and b["k_p"] == 0.0  # preset trajectory on in the port, off in the latest
    assert not a["injection_protection"] and b["injection_protection"]
    assert a["eso_height_gate"] and not b["eso_height_gate"]
    assert not a["com_feedforward"] and b["com_feedforward"]
    assert a["tau_coe"] == 38.0 and b["tau_coe"] == 45.0
    assert a["thrust_z_slew"] == 0.0 and b["thrust_z_slew"] == 10.0  # the module's in-flight slew


@pytest.mark.parametrize("opts, word", [
    ({"K_p": [1.0, -1.0, 1.0]}, "K_p"), ({"thr_max": 1.5}, "thr_max"), ({"bogus": 1}, "bogus"),
    ({"preset": "v2"}, "preset"), ({"com_feedforward": "yes"}, "com_feedforward"),
    ({"rate_hz": 0.0}, "rate_hz"), ({"tilt_max": 2.0}, "tilt_max"),
])
def test_bad_options_name_the_parameter(paper_plant, opts, word):
    with pytest.raises(ConfigError, match=word):
        make_controller("pregme-flight", paper_plant.vehicle_info, **opts)


def _sensors(plant, t, p=None, q=None):
    from pregme.controllers.base import SensorData

    tr = plant.truth()
    return SensorData(t=t, p_W=tr.p_W if p is None else p, v_W=tr.v_W, q_WB=tr.q_WB if q is None else q,
                      omega_B=tr.omega_B, accel_B=np.zeros(3), joint_pos=tr.joint_pos, joint_vel=tr.joint_vel,
                      mocap_stamp=t)


@pytest.mark.parametrize("which", ["paper_plant", "q940_plant"])
@pytest.mark.parametrize("name", ["pregme-flight", "pregme-flight-latest"])
def test_hover_at_the_setpoint_commands_hover_thrust_and_nan_never_reaches_the_rotors(which, name, request):
    """At rest on the setpoint the rotors carry the weight: on q940 only if the motor outputs go
    through its ESC curve (a linear map at the curve's hover command gives 0.79 T_max = 22 N, not 19 N)."""
    from pregme.controllers.base import Reference

    plant = request.getfixturevalue(which)
    plant.reset(p_W=np.array([0.0, 0.0, -2.0]))
    vi = plant.vehicle_info
    ctrl = make_controller(name, vi)
    ref = Reference(p_W=np.array([0.0, 0.0, -2.0]))
    ctrl.reset(_sensors(plant, 0.0), ref)
    cmd = ctrl.update(_sensors(plant, 0.004), ref, 0.004)
    assert cmd.thrust_N == pytest.approx(vi.mass_total_kg * vi.gravity_mps2, rel=1e-3)
    bad = ctrl.update(_sensors(plant, 0.008, p=np.array([np.nan, 0.0, -2.0])), ref, 0.004)
    assert np.all(np.isfinite(bad.rotor_thrust_N))
    np.testing.assert_array_equal(bad.rotor_thrust_N, cmd.rotor_thrust_N)
    assert bad.log["status"] & 1  # STATUS_INVALID_INPUT


@pytest.mark.parametrize("vehicle, name", [("paper", "pregme-flight"), ("q940", "pregme-flight-latest")])
def test_short_setpoint_flight_is_ok_and_settles(vehicle, name):
    from pregme.sim.runner import run_trial

    r = run_trial("setpoint", name, seed=3, vehicle=vehicle, duration_s=8.0)
    assert r.status.name == "OK", r.one_line()
    err = np.linalg.norm(r.series["err"], axis=1)
    assert err[-100:].mean() < 0.10  # within 10 cm over the last second (step of 1.39 m at t = 2 s)


def test_arm_gravity_variant_switches_gravity_off_on_the_links_only():
    full = Plant(vehicle="q940")
    light = Plant(vehicle="q940:no-arm-gravity")
    assert full.vehicle_info.mass_total_kg == pytest.approx(light.vehicle_info.mass_total_kg)
    links = [full.model.jnt_bodyid[full.model.joint(n).id] for n in full.joint_names]
    assert np.all(full.model.body_gravcomp[links] == 0.0)
    assert np.all(light.model.body_gravcomp[links] == 1.0)
    assert light.model.body_gravcomp[light.model.body("arm_base").id] == 0.0
    with pytest.raises(ConfigError, match="variant"):
        Plant(vehicle="q940:no-gravity")


def test_unit_torque_is_the_mixers_roll_torque_about_hover(paper_plant, q940_plant):
    """A small roll command δ about hover, through the mixer scales and the ESC curve, gives δ times
    the unit torque (a central difference of the curve, independent of its analytic slope)."""
    from pregme.controllers.base import hover_command, motor_thrust_N
    from pregme.controllers.flight import flight_params, unit_torque_Nm

    for plant in (paper_plant, q940_plant):
        vi = plant.vehicle_info
        h = hover_command(vi)
        # Roll: rotors 2, 3 (left, y < 0 in FRD) up by 0.707 δ, rotors 1, 4 down.
        scales = np.array([-0.707107, 0.707107, 0.707107, -0.707107])
        delta = 1e-4
        df = (motor_thrust_N(h + delta * scales, vi) - motor_thrust_N(h - delta * scales, vi)) / (2 * delta)
        tau = np.sum(np.cross(vi.rotor_pos_B, np.column_stack([np.zeros(4), np.zeros(4), -df])), axis=0)
        assert unit_torque_Nm(vi) == pytest.approx(abs(tau[0]), rel=1e-6)
        assert flight_params(vi, tau_coe="vehicle").tau_coe == pytest.approx(unit_torque_Nm(vi))
    assert unit_torque_Nm(paper_plant.vehicle_info) == pytest.approx(37.2, abs=0.1)
    assert unit_torque_Nm(q940_plant.vehicle_info) == pytest.approx(28.05, abs=0.05)


def test_weight_excludes_gravity_free_links_and_sets_the_hover_thrust():
    from pregme.controllers.flight import flight_params

    full = Plant(vehicle="q940").vehicle_info
    light = Plant(vehicle="q940:no-arm-gravity").vehicle_info
    assert full.weight_N is None
    links = sum(link.mass_kg for link in light.arm.links)
    assert light.weight_N == pytest.approx((light.mass_total_kg - links) * light.gravity_mps2, rel=1e-12)
    # Hover command on the ESC curve 28 (0.15 + 0.85 o)² N: o = (sqrt(W / 4 / 28) − 0.15) / 0.85.
    for vi, weight in ((light, light.weight_N), (full, full.mass_total_kg * full.gravity_mps2)):
        expected = (np.sqrt(weight / 4 / vi.thrust_max_N) - 0.15) / 0.85
        assert flight_params(vi).thrust.hover == pytest.approx(expected, rel=1e-12)
    assert flight_params(full).thrust.hover == pytest.approx(0.793, abs=1e-3)


@pytest.mark.parametrize("name", ["pregme-flight", "pregme-flight-latest"])
def test_garbage_input_never_raises_and_never_reaches_the_rotors_as_nan(paper_plant, name):
    from pregme.controllers.base import Reference, SensorData

    vi = paper_plant.vehicle_info
    rng = np.random.default_rng(11)
    specials = np.array([np.nan, np.inf, -np.inf, 1e300, -1e300, 1e-300])

    def val(scale):
        return float(rng.choice(specials)) if rng.integers(0, 6) == 0 else float(rng.uniform(-scale, scale))

    def vec(n, scale):
        return np.array([val(scale) for _ in range(n)])

    p0 = np.array([0.0, 0.0, -2.0])
    for _ in range(20):
        ctrl = make_controller(name, vi)
        ctrl.reset(SensorData(t=0.0, p_W=p0, v_W=np.zeros(3), q_WB=np.array([1.0, 0, 0, 0]), omega_B=np.zeros(3),
                              accel_B=np.zeros(3), joint_pos=np.zeros(6), joint_vel=np.zeros(6), mocap_stamp=0.0),
                   Reference(p_W=p0))
        for k in range(30):
            s = SensorData(t=k * 0.004, p_W=p0 + vec(3, 2), v_W=vec(3, 2), q_WB=np.array([1.0, 0, 0, 0]) + vec(4, 0.3),
                           omega_B=vec(3, 3), accel_B=vec(3, 5), joint_pos=vec(6, 1.5), joint_vel=vec(6, 5),
                           mocap_stamp=0.0, mocap_new=bool(rng.integers(0, 2)))
            r = Reference(p_W=p0 + vec(3, 2), v_W=vec(3, 1), a_W=vec(3, 2), yaw=val(3.2))
            cmd = ctrl.update(s, r, 0.004 if rng.integers(0, 6) else val(0.05))
            f = np.asarray(cmd.rotor_thrust_N)
            assert f.shape == (4,) and np.all(np.isfinite(f))
            assert np.all(f >= vi.thrust_min_N) and np.all(f <= vi.thrust_max_N)
            assert np.isfinite(cmd.thrust_N) and np.all(np.isfinite(cmd.torque_B))


@pytest.mark.parametrize("yaws, dt", [((1e308, -1.7e308, 1.7e308), 0.004), ((0.0, 3.0, -3.0), 1e-320)])
def test_reference_yaw_steps_beyond_float_range_never_raise(paper_plant, yaws, dt):
    """Finite yaws whose difference overflows, or a finite step over a denormal time (the fuzzer's
    find): the yaw-rate feed-forward falls back to 0 instead of raising or going non-finite."""
    from pregme.controllers.base import Reference, SensorData

    vi = paper_plant.vehicle_info
    ctrl = make_controller("pregme-flight", vi)
    p0 = np.array([0.0, 0.0, -2.0])

    def sensors(t):
        return SensorData(t=t, p_W=p0, v_W=np.zeros(3), q_WB=np.array([1.0, 0, 0, 0]), omega_B=np.zeros(3),
                          accel_B=np.zeros(3), joint_pos=np.zeros(6), joint_vel=np.zeros(6), mocap_stamp=t)

    ctrl.reset(sensors(0.0), Reference(p_W=p0))
    for k, yaw in enumerate(yaws):
        cmd = ctrl.update(sensors((k + 1) * 0.004), Reference(p_W=p0, yaw=yaw), dt)
        assert np.all(np.isfinite(cmd.rotor_thrust_N)) and math.isfinite(ctrl._yaw_rate)


def test_log_values_are_the_diagnostics(q940_plant):
    from pregme.controllers.base import Reference

    plant = q940_plant
    plant.reset(p_W=np.array([0.1, -0.1, -2.0]))
    ctrl = make_controller("pregme-flight-latest", plant.vehicle_info)
    ref = Reference(p_W=np.array([0.0, 0.0, -2.0]))
    ctrl.reset(_sensors(plant, 0.0), ref)
    s = _sensors(plant, 0.004)
    s.joint_pos = np.array([0.2, 0.5, -0.3, 0.1, 0.4, 0.0])
    cmd = ctrl.update(s, ref, 0.004)
    d = ctrl._core.diagnostics()
    for key, dkey in (("delta_hat_v", "delta_hat_v"), ("delta_hat_w", "delta_hat_w"), ("delta_inj_v", "delta_inj"),
                      ("beta_p", "k_beta_p"), ("beta_q", "k_beta_q"), ("com_offset_B", "p_C")):
        np.testing.assert_array_equal(cmd.log[key], d[dkey])
    np.testing.assert_array_equal(cmd.log["q_err_v"], d["q_err"][1:])
    assert np.linalg.norm(cmd.log["com_offset_B"]) > 1e-3  # the bent arm moved the CoM

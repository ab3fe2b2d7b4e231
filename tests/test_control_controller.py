"""The PreGME controller through pregme.control: agreement with the numpy oracle, closed loop on
ideal rigid-body dynamics (with the checker's verdict), ablations, bad input, the adapters."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from pregme.control import PreGMEController, check_conditions, get_preset, status_names
from pregme.controllers.base import Command, Controller, Reference, SensorData
from pregme.controllers.registry import make_controller
from pregme.errors import ConfigError
from reference_pregme import ReferencePreGME, paper_like_vehicle, params_from, quat_from_rot, rot_from_quat

VEHICLE = paper_like_vehicle()
ATT_DT = 1.0 / 250.0


def _smooth_states(rng: np.random.Generator, n: int, dt: float):
    """Random smooth state and setpoint sequences (not a flight: the oracle needs no plant)."""
    f = rng.uniform(0.2, 1.5, size=(4, 3))
    ph = rng.uniform(0, 2 * np.pi, size=(4, 3))
    amp = rng.uniform(0.05, 0.4, size=(4, 3))
    for k in range(n):
        t = k * dt
        s = amp * np.sin(2 * np.pi * f * t + ph)
        c = amp * 2 * np.pi * f * np.cos(2 * np.pi * f * t + ph)
        rv = s[2]
        angle = np.linalg.norm(rv)
        axis = rv / angle if angle > 0 else np.array([1.0, 0, 0])
        q = np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])
        x = {"p": np.array([0, 0, -1.5]) + s[0], "v": c[0], "q": q, "w": c[2] + 0.1 * s[3]}
        sp = {"p": np.array([0.2, -0.1, -1.6]) + 0.3 * s[1], "v": 0.3 * c[1], "a": 0.1 * s[3], "yaw": 0.2 * s[1, 0]}
        yield x, sp


#: The oracle has no manoeuvre-restart logic (feasible preset rate, attitude-envelope restart).
NO_RESTART_LOGIC = {"feasible_preset": False, "restart_attitude_envelope": False}


@pytest.mark.parametrize("preset,changes", [
    ("paper", {}), ("tuned", {}), ("paper", {"eso_compensation": False}),
    ("paper", {"preset_trajectory": False}), ("tuned", {"observer_gain": "linear"}),
    ("tuned", {"motor_model": False}), ("paper", {"saturation_limits": False}),
    ("tuned", {"tilt_max_rad": 0.05, "thrust_max_share": 0.55}),  # the limits bite on most ticks
])
def test_core_agrees_with_the_independent_numpy_implementation(preset, changes):
    cfg = get_preset(preset).replace(**{**NO_RESTART_LOGIC, **changes})
    rng = np.random.default_rng(12345)
    core = PreGMEController(VEHICLE, cfg)
    ref = ReferencePreGME(params_from(cfg, VEHICLE))
    worst_f = worst_diag = 0.0
    for k, (x, sp) in enumerate(_smooth_states(rng, 150, ATT_DT)):
        args = (x["p"], x["v"], x["q"], x["w"], sp["p"], sp["v"], sp["a"], sp["yaw"])
        if k == 0:
            core.reset(*args)
            ref.reset(x, sp)
            continue
        tick = k % 5 in (0, 2)  # 100 Hz position ticks between 250 Hz attitude ticks
        out = core.update(*args, dt=ATT_DT, position_tick=tick)
        f, T, tau = ref.update(x, sp, ATT_DT, tick)
        worst_f = max(worst_f, np.max(np.abs(out.rotor_thrust - f)))
        d = core.diagnostics()
        worst_diag = max(worst_diag, np.max(np.abs(d["delta_hat_v"] - ref.eso_v.dh)),
                         np.max(np.abs(d["delta_hat_w"] - ref.eso_w.dh)),
                         np.max(np.abs(d["beta_p"] - ref.beta_p)), np.max(np.abs(d["beta_q"] - ref.beta_q)),
                         np.max(np.abs(d["rho_q"] - ref.rho_q)), np.max(np.abs(d["q_err"] - ref.q_err)),
                         np.max(np.abs(d["R_d"] - ref.R_d)))
    assert worst_f < 1e-7, worst_f
    assert worst_diag < 1e-8, worst_diag


class _RigidBody:
    """p' = v, v' = −T R n/m + g n + Δ_v, q' = ½ q ⊗ (0, ω), ω' = I⁻¹(τ − ω×Iω) + Δ_ω; RK4."""

    def __init__(self, vehicle, coupling: float):
        self.m, self.g = vehicle.mass_total_kg, vehicle.gravity_mps2
        self.I = np.asarray(vehicle.inertia_base_B, float)
        self.Iinv = np.linalg.inv(self.I)
        self.coupling = coupling
        self.x = np.concatenate([[0, 0, -1.5], np.zeros(3), [1, 0, 0, 0], np.zeros(3)])

    def delta(self, t):
        dv = self.coupling * np.array([0.8 * np.sin(2 * np.pi * 0.7 * t), 0.6 * np.cos(2 * np.pi * 0.5 * t) - 0.6,
                                       0.5 * np.sin(2 * np.pi * 1.1 * t)])
        dw = self.coupling * np.array([3 * np.sin(2 * np.pi * t), 2 * np.sin(2 * np.pi * 0.8 * t),
                                       np.sin(2 * np.pi * 0.6 * t)])
        return dv, dw

    def deriv(self, t, x, T, tau):
        v, q, w = x[3:6], x[6:10], x[10:13]
        dv, dw = self.delta(t)
        R = rot_from_quat(q)
        qw = np.array([-q[1:] @ w, *(q[0] * w + np.cross(q[1:], w))])
        return np.concatenate([v, -T * R[:, 2] / self.m + self.g * np.array([0, 0, 1.0]) + dv, 0.5 * qw,
                               self.Iinv @ (tau - np.cross(w, self.I @ w)) + dw])

    def step(self, t, h, T, tau):
        x = self.x
        k1 = self.deriv(t, x, T, tau)
        k2 = self.deriv(t + h / 2, x + h / 2 * k1, T, tau)
        k3 = self.deriv(t + h / 2, x + h / 2 * k2, T, tau)
        k4 = self.deriv(t + h, x + h * k3, T, tau)
        self.x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.x[6:10] /= np.linalg.norm(self.x[6:10])


@functools.lru_cache(maxsize=8)
def _fly(cfg, target, duration=6.0, coupling=1.0, hover_s=1.0):
    """Hover, then a setpoint step (a new manoeuvre). Returns the largest |e_i|/ρ_i per loop and
    the largest |p̃ − β_p| from 2 s after the step on."""
    ctrl = PreGMEController(VEHICLE, cfg)
    body = _RigidBody(VEHICLE, coupling)
    p_d = body.x[:3].copy()
    z = np.zeros(3)
    st = lambda: (body.x[:3], body.x[3:6], body.x[6:10], body.x[10:13])  # noqa: E731
    ctrl.reset(*st(), p_d, z, z, 0.0)
    out = None
    T, tau = VEHICLE.mass_total_kg * VEHICLE.gravity_mps2, np.zeros(3)
    worst_p = worst_q = late_dev = 0.0
    t, last_tick, stepped = 0.0, 0, False
    while t < hover_s + duration - 1e-9:
        for k in range(2):
            body.step(t + k * ATT_DT / 2, ATT_DT / 2, T, tau)
        t += ATT_DT
        if not stepped and t >= hover_s - 1e-9:
            stepped, p_d = True, np.asarray(target, float)
            ctrl.restart_manoeuvre(*st(), p_d, z, z, 0.0)
        tick = math.floor(t * 100 + 1e-9)
        out = ctrl.update(*st(), p_d, z, z, 0.0, dt=ATT_DT, position_tick=tick != last_tick)
        last_tick = tick
        T, tau = out.thrust, out.torque
        d = ctrl.diagnostics()
        err = body.x[:3] - p_d
        worst_p = max(worst_p, np.max(np.abs(err) / d["rho_p"]))
        worst_q = max(worst_q, np.max(np.abs(d["q_err"][1:]) / d["rho_q"]))
        if t > hover_s + 2:
            late_dev = max(late_dev, np.max(np.abs(err - d["beta_p"])))
    return worst_p, worst_q, late_dev


TARGET = (0.3, -0.3, -1.8)


def test_closed_loop_stays_inside_the_envelopes_when_the_checker_says_the_conditions_hold():
    cfg = get_preset("tuned")
    report = check_conditions(cfg, initial_error=np.array([0, 0, -1.5]) - np.array(TARGET))
    assert report.ok, report.failures()
    worst_p, worst_q, _ = _fly(cfg, TARGET, duration=5.0)
    assert worst_p < 1.0 and worst_q < 1.0, (worst_p, worst_q)


def test_without_eso_compensation_the_same_flight_leaves_the_envelope():
    cfg = get_preset("tuned")
    with_p, _, with_dev = _fly(cfg, TARGET, duration=5.0)
    without_p, _, without_dev = _fly(cfg.replace(eso_compensation=False), TARGET, duration=5.0)
    assert without_p > 1.0 > with_p
    assert without_dev > 3 * with_dev


def test_the_paper_preset_fails_the_checker_on_convergence_time():
    report = check_conditions(get_preset("paper"))
    assert not report.ok
    failing = {(a.loop, c) for a in report.axes for c, ok in (("a", a.ok_a), ("b", a.ok_b), ("c", a.ok_c)) if not ok}
    assert failing == {("position", "c"), ("attitude", "c")}


def test_hover_gives_identity_attitude_zero_torque_and_weight_thrust():
    ctrl = PreGMEController(VEHICLE, "paper")
    p = np.array([0.5, -0.2, -1.0])
    z = np.zeros(3)
    ctrl.reset(p, z, [1, 0, 0, 0], z, p)
    out = ctrl.update(p, z, [1, 0, 0, 0], z, p, dt=ATT_DT)
    d = ctrl.diagnostics()
    np.testing.assert_allclose(d["R_d"], np.eye(3), atol=1e-12)
    np.testing.assert_allclose(out.torque, 0, atol=1e-9)
    assert out.thrust == pytest.approx(VEHICLE.mass_total_kg * VEHICLE.gravity_mps2, rel=1e-12)
    assert out.status == 0


@pytest.mark.parametrize("field,index", [("p_W", 0), ("v_W", 1), ("q_WB", 2), ("omega_B", 3), ("p_d", 4),
                                         ("v_d", 5), ("a_d", 6)])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_input_raises_an_error_naming_the_field(field, index, bad):
    ctrl = PreGMEController(VEHICLE, "paper")
    args = [np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3)]
    ctrl.reset(*args)
    args[index] = args[index].copy()
    args[index][0] = bad
    with pytest.raises(ValueError, match=field):
        ctrl.update(*args, dt=ATT_DT)
    with pytest.raises(ValueError, match="yaw"):
        ctrl.update(*[np.zeros(3), np.zeros(3), np.array([1.0, 0, 0, 0])] + [np.zeros(3)] * 4, yaw=np.nan, dt=ATT_DT)


def test_unchecked_non_finite_input_holds_the_last_finite_command():
    ctrl = PreGMEController(VEHICLE, "paper")
    z = np.zeros(3)
    q = np.array([1.0, 0, 0, 0])
    ctrl.reset(z, z, q, z, [0.1, 0, 0])
    good = ctrl.update(z, z, q, z, [0.1, 0, 0], dt=ATT_DT)
    bad = ctrl.update(z, [np.nan, 0, 0], q, z, [0.1, 0, 0], dt=ATT_DT, check=False)
    assert "invalid_input" in status_names(bad.status)
    np.testing.assert_array_equal(bad.rotor_thrust, good.rotor_thrust)


@pytest.mark.parametrize("changes,name", [
    ({"position": {"K": (3.0, 0.0, 3.0)}}, "position.K"),
    ({"attitude": {"eps": 1.0}}, "attitude.eps"),
    ({"attitude": {"eps": 0.0}}, "attitude.eps"),
    ({"position": {"alpha": -1.0}}, "position.alpha"),
    ({"position": {"rho0": 0.01}}, "position.rho0"),
    ({"w": 0.0}, "w"),
    ({"observer_gain": "cubic"}, "observer_gain"),
    ({"q0_min": 1.5}, "q0_min"),
])
def test_bad_parameters_get_a_clear_error(changes, name):
    with pytest.raises(ConfigError, match=name):
        get_preset("paper").replace(**changes)


def test_dt_must_be_positive():
    ctrl = PreGMEController(VEHICLE, "paper")
    z = np.zeros(3)
    ctrl.reset(z, z, [1, 0, 0, 0], z, z)
    for dt in (0.0, -1e-3, np.nan):
        with pytest.raises(ConfigError, match="dt"):
            ctrl.update(z, z, [1, 0, 0, 0], z, z, dt=dt)


def _sensors(p, q=(1.0, 0, 0, 0), mocap_new=True):
    z = np.zeros(3)
    return SensorData(t=0.0, p_W=np.asarray(p, float), v_W=z, q_WB=np.asarray(q, float), omega_B=z,
                      accel_B=np.array([0, 0, -9.81]), joint_pos=np.zeros(6), joint_vel=np.zeros(6),
                      mocap_stamp=0.0, mocap_new=mocap_new)


@pytest.mark.parametrize("name", ["pregme", "pregme-checked", "baseline-2", "baseline-3", "gme-linear"])
def test_registered_adapters_implement_the_controller_protocol_and_log_internals(name):
    ctrl = make_controller(name, VEHICLE)
    assert isinstance(ctrl, Controller)
    assert ctrl.name == name and ctrl.rate_hz == 250.0
    ref = Reference(p_W=np.array([0.2, -0.2, -1.6]))
    ctrl.reset(_sensors([0, 0, -1.5]), ref)
    cmd = ctrl.update(_sensors([0, 0, -1.5]), ref, ATT_DT)
    assert isinstance(cmd, Command)
    assert cmd.rotor_thrust_N.shape == (4,) and np.all(np.isfinite(cmd.rotor_thrust_N))
    assert set(cmd.log) >= {"rho_p", "beta_p", "delta_hat_v", "delta_hat_w", "rho_q", "beta_q", "q_err_v", "status"}
    assert np.all((cmd.rotor_thrust_N >= VEHICLE.thrust_min_N) & (cmd.rotor_thrust_N <= VEHICLE.thrust_max_N))
    # A NaN from the sensors never becomes a NaN command.
    bad = _sensors([np.nan, 0, -1.5])
    cmd2 = ctrl.update(bad, ref, ATT_DT)
    assert np.all(np.isfinite(cmd2.rotor_thrust_N))
    assert "invalid_input" in status_names(cmd2.log["status"])


def test_adapter_options_select_ablations_rate_and_fields():
    assert make_controller("baseline-2", VEHICLE).config.eso_compensation is False
    assert make_controller("baseline-3", VEHICLE).config.preset_trajectory is False
    assert make_controller("gme-linear", VEHICLE).config.observer_gain == "linear"
    assert make_controller("pregme-checked", VEHICLE).config.name == "tuned"
    c = make_controller("pregme", VEHICLE, rate_hz=500, position={"eps": 0.2})
    assert c.rate_hz == 500 and c.config.position.eps == (0.2, 0.2, 0.2)
    with pytest.raises(ConfigError, match="rate_hz"):
        make_controller("pregme", VEHICLE, rate_hz=0)


def test_position_loop_runs_only_on_new_motion_capture_samples():
    ctrl = make_controller("pregme", VEHICLE)
    ref = Reference(p_W=np.array([0.5, 0.0, -1.5]))
    ctrl.reset(_sensors([0, 0, -1.5]), ref)
    a = ctrl.update(_sensors([0, 0, -1.5], mocap_new=True), ref, ATT_DT).log["beta_p"].copy()
    b = ctrl.update(_sensors([0, 0, -1.5], mocap_new=False), ref, ATT_DT).log["beta_p"].copy()
    c = ctrl.update(_sensors([0, 0, -1.5], mocap_new=True), ref, ATT_DT).log["beta_p"].copy()
    np.testing.assert_array_equal(a, b)  # held between samples
    assert not np.array_equal(b, c)


def test_quaternion_oracle_matches_the_core_conversion():
    from pregme import _core

    rng = np.random.default_rng(4)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        q = q if q[0] >= 0 else -q
        R = rot_from_quat(q)
        np.testing.assert_allclose(_core.quat_from_rotation(R), q, atol=1e-12)
        np.testing.assert_allclose(quat_from_rot(R), q, atol=1e-12)


def test_an_initial_error_beyond_rho0_is_an_error_in_python_and_a_flag_in_flight():
    ctrl = PreGMEController(VEHICLE, "paper")
    z = np.zeros(3)
    q = [1.0, 0, 0, 0]
    with pytest.raises(ValueError, match=r"position.rho0.*3\.5"):
        ctrl.reset(z, z, q, z, [3.5, 0, 0])  # |p̃(0)| = 3.5 m >= ρ0 = 3 m
    flags = ctrl.reset(z, z, q, z, [3.5, 0, 0], strict=False)
    assert "envelope_too_small" in status_names(flags)
    ctrl.reset(z, z, q, z, z)
    with pytest.raises(ValueError, match="position.rho0"):
        ctrl.restart_manoeuvre(z, z, q, z, [0, -4.0, 0])
    adapter = make_controller("pregme", VEHICLE)
    adapter.reset(_sensors([0, 0, -1.5]), Reference(p_W=np.array([4.0, 0, -1.5])))  # no exception


def test_desired_attitude_rejects_a_zero_thrust_vector():
    from pregme.control import desired_attitude

    np.testing.assert_allclose(desired_attitude([0, 0, 70.0], 0.0), np.eye(3), atol=1e-15)
    with pytest.raises(ValueError, match="zero thrust vector"):
        desired_attitude([0, 0, 0], 0.0)
    with pytest.raises(ValueError, match="heading"):
        desired_attitude([5.0, 0, 0], 0.0)
    with pytest.raises(ValueError, match="T_vec"):
        desired_attitude([np.nan, 0, 1], 0.0)


def test_log_values_are_the_diagnostics_subset():
    ctrl = PreGMEController(VEHICLE, "tuned")
    z = np.zeros(3)
    ctrl.reset([0, 0, -1.5], z, [1, 0, 0, 0], [0.1, 0, 0], [0.3, 0, -1.5])
    ctrl.update([0.01, 0, -1.5], [0.1, 0, 0], [0.999, 0.01, 0, 0], [0.2, 0, 0], [0.3, 0, -1.5], dt=ATT_DT)
    d, log = ctrl.diagnostics(), ctrl.log_values()
    for key in ("rho_p", "beta_p", "delta_hat_v", "delta_hat_w", "rho_q", "beta_q"):
        np.testing.assert_array_equal(log[key], d[key])
    np.testing.assert_array_equal(log["q_err_v"], d["q_err"][1:])


def test_a_setpoint_step_gets_a_feasible_preset_rate_and_the_papers_fixed_c_is_a_switch():
    hover = dict(v_W=np.zeros(3), q_WB=np.array([1.0, 0, 0, 0]), omega_B=np.zeros(3))
    start, target = np.array([0.0, 0.0, -1.5]), np.array([0.8, -0.8, -0.7])  # the setpoint scenario's step
    for feasible in (True, False):
        ctrl = PreGMEController(VEHICLE, get_preset("paper").replace(feasible_preset=feasible))
        ctrl.reset(start, hover["v_W"], hover["q_WB"], hover["omega_B"], start)
        ctrl.restart_manoeuvre(start, hover["v_W"], hover["q_WB"], hover["omega_B"], target)
        d = ctrl.diagnostics()
        if not feasible:
            assert np.allclose(d["c_p"], 5.0)
            continue
        c = d["c_p"]
        assert np.all(c < 5.0) and np.all(c > 0.8 / (3.0 - 0.8 - 0.025))  # below the paper's, above the Lemma's
        assert np.allclose(d["peak_accel_p"], 1.0 * (c + 1.0) * 0.8)        # from rest: l (c + l) |ξ̃(0)|
        assert "preset_infeasible" not in status_names(ctrl.status)
        assert np.allclose(d["rho_p"], 3.0)  # the restarted envelope shows from this tick on




def test_the_tilt_limit_caps_the_desired_attitude_of_a_large_step():
    cfg = get_preset("tuned").replace(tilt_max_rad=0.3, feasible_preset=False)
    ctrl = PreGMEController(VEHICLE, cfg)
    p0 = np.array([0.0, 0.0, -1.5])
    ctrl.reset(p0, np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), p0 + np.array([2.0, 0.0, 0.0]),
               strict=False)
    out = ctrl.update(p0, np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), p0 + np.array([2.0, 0.0, 0.0]),
                      dt=ATT_DT)
    d = ctrl.diagnostics()
    tilt = math.atan2(np.hypot(*d["T_vec"][:2]), d["T_vec"][2])
    demand_tilt = math.atan2(np.hypot(*d["T_vec_demand"][:2]), d["T_vec_demand"][2])
    assert demand_tilt > 0.4 and tilt == pytest.approx(0.3, abs=1e-9)
    assert "tilt_limited" in status_names(out.status)

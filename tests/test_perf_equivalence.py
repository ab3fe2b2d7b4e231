"""The fast paths reproduce the slow, obvious ones.

* Motor lag and joint PID run inside MuJoCo (``filterexact`` rotor actuators, the ``mujoco.pid``
  plugin with a rate feed-forward torque and the joints' ``actuatorfrcrange``): compared step by
  step with a plain Python implementation of the table's definitions (``arm_pid`` and ``rotors``
  in ``vehicle_paper.toml``).
* ``Plant.step(n)`` is ``n`` single steps, bit for bit, and a whole trial is the same when the
  runner's batches are split into single steps.
* The lazily computed truth: the end-effector acceleration against finite differences of the
  recorded relative velocity and against a configuration-difference reference that does not use
  ``mj_jacDot``; ``imu_truth`` against ``truth``; the truth survives plant calls that recompute
  MuJoCo's kinematics.
"""

import math

import mujoco
import numpy as np
import pytest
from hover_controller import HoverController

from pregme.scenarios.arm_profiles import get_profile
from pregme.sim.plant import Plant
from pregme.sim.runner import run_trial


def test_native_motor_lag_is_the_exact_first_order_discretisation():
    plant = Plant()
    tau = plant.vehicle_info.motor_time_constant_s
    alpha = 1.0 - math.exp(-plant.physics_dt / tau)
    rng = np.random.default_rng(11)
    f = plant.truth().rotor_thrust_N.copy()
    worst = 0.0
    for k in range(300):
        if k % 7 == 0:
            cmd = rng.uniform(-5.0, 50.0, size=4)  # beyond both limits at times
            plant.set_rotor_commands(cmd)
            u = np.clip(cmd, plant.vehicle_info.thrust_min_N, plant.vehicle_info.thrust_max_N)
        f = f + alpha * (u - f)  # applied during this step (the Python lag the plant used to run)
        plant.step()
        worst = max(worst, np.max(np.abs(plant.truth().rotor_thrust_N - f)))
        # ... and what MuJoCo applied is that thrust: its actuator force
        np.testing.assert_allclose(plant.data.actuator_force[:4], plant.truth().rotor_thrust_N, rtol=0, atol=1e-12)
    assert worst < 1e-12, worst


def test_asymmetric_motor_lag_uses_the_spin_down_constant_when_the_thrust_falls():
    """q940: 12.5 ms up, 25 ms down; the Python reference picks the constant every step."""
    plant = Plant(vehicle="q940")
    rot = plant.params["rotors"]
    up, down = rot["motor_time_constant_s"], rot["motor_time_constant_down_s"]
    assert up != down
    a_up, a_down = (1.0 - math.exp(-plant.physics_dt / t) for t in (up, down))
    rng = np.random.default_rng(4)
    f = plant.truth().rotor_thrust_N.copy()
    worst = 0.0
    rises = falls = 0
    for k in range(400):
        if k % 40 == 0:
            u = rng.uniform(plant.vehicle_info.thrust_min_N, plant.vehicle_info.thrust_max_N, size=4)
            plant.set_rotor_commands(u)
        rises += int(np.sum(u > f))
        falls += int(np.sum(u < f))
        f = f + np.where(u >= f, a_up, a_down) * (u - f)
        plant.step()
        worst = max(worst, np.max(np.abs(plant.truth().rotor_thrust_N - f)))
    assert rises > 100 and falls > 100
    assert worst < 1e-12, worst


def _python_pid_torque(plant, integral, q_ref, qd_ref):
    """One step of the table's PID: integral clamped first, then kp e + ki I + kd (qd_ref - qd), clipped."""
    p = plant.params["arm_pid"]
    kp, ki, kd = (np.asarray(p[k], dtype=float) for k in ("kp", "ki", "kd"))
    i_lim = np.asarray(p["integral_limit_Nm"], dtype=float) / ki
    tau_lim = np.asarray(plant.params["arm"]["drive"]["torque_limit_Nm"], dtype=float)
    q, qd = plant.joint_state()
    e = q_ref - q
    integral = np.clip(integral + e * plant.physics_dt, -i_lim, i_lim)
    tau = kp * e + ki * integral + kd * (qd_ref - qd)
    return np.clip(tau, -tau_lim, tau_lim), integral, tau


def test_native_joint_pid_matches_the_python_pid_with_limits_and_anti_windup():
    plant = Plant()
    q0 = np.array([0.2, 0.5, -0.4, 0.3, 0.2, 0.1])
    plant.reset(p_W=[0.0, 0.0, -1.5], joint_pos=q0)
    plant.hold_base(True)
    ki = np.asarray(plant.params["arm_pid"]["ki"], dtype=float)
    integral = plant._integral_state()  # the preload set by reset (static torques / ki)
    assert np.max(np.abs(ki * integral)) > 0.1  # N·m: a real preload
    prof = get_profile("fast_swing")
    worst = 0.0
    saturated = wound_up = 0
    i_lim = np.asarray(plant.params["arm_pid"]["integral_limit_Nm"], dtype=float) / ki
    for k in range(1500):
        if k < 300:  # a far step on every joint: saturates the torques and winds the integral up
            q_ref, qd_ref = q0 + np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0]), np.zeros(6)
        else:
            q_ref, qd_ref = prof.reference(0.8 + k * plant.physics_dt)
        if k % 4 == 0:  # references held over 4 steps, as the runner sets them
            plant.set_arm_reference(q_ref, qd_ref)
            held = (np.array(q_ref, dtype=float), np.array(qd_ref, dtype=float))
        tau_ref, integral, raw = _python_pid_torque(plant, integral, *held)
        plant.step()
        worst = max(worst, np.max(np.abs(plant.truth().joint_torque - tau_ref)))
        saturated += int(np.any(np.abs(raw) > np.abs(tau_ref) + 1e-9))
        wound_up += int(np.any(np.isclose(np.abs(integral), i_lim, rtol=0, atol=1e-15)))
        np.testing.assert_allclose(plant._integral_state(), integral, rtol=0, atol=1e-12)
    assert saturated > 20 and wound_up > 20  # both limits were exercised (else the test is weak)
    assert worst < 1e-9, worst


def test_step_n_is_n_single_steps_bit_for_bit():
    a, b = Plant(), Plant()
    prof = get_profile("shake")
    rng = np.random.default_rng(5)
    for k in range(0, 200, 5):
        cmd = a.vehicle_info.mass_total_kg * 9.81 / 4 * (1.0 + 0.1 * rng.uniform(-1, 1, size=4))
        ref = prof.reference(0.3 + k * a.physics_dt)
        for p in (a, b):
            p.set_rotor_commands(cmd)
            p.set_arm_reference(*ref)
        a.step(5)
        for _ in range(5):
            b.step()
    np.testing.assert_array_equal(a.data.qpos, b.data.qpos)
    np.testing.assert_array_equal(a.data.qvel, b.data.qvel)
    np.testing.assert_array_equal(a.data.act, b.data.act)
    ta, tb = a.truth(), b.truth()
    for name in ("a_W", "delta_v_W", "delta_w_B", "ee_acc_rel_B", "joint_torque", "rotor_thrust_N"):
        np.testing.assert_array_equal(getattr(ta, name), getattr(tb, name))


@pytest.mark.parametrize("n", [0, -3, 2.0, True, None])
def test_step_refuses_a_bad_step_count(n):
    plant = Plant()
    with pytest.raises(ValueError, match=r"n=.* physics steps must be an integer >= 1"):
        plant.step(n)


def test_a_trial_is_the_same_when_its_batches_are_single_steps(monkeypatch):
    vehicle = Plant().vehicle_info
    fast = run_trial("circle", HoverController(vehicle), seed=3, duration_s=0.6)
    original = Plant.step
    calls = {"batched": 0}

    def single_steps(self, n=1):
        calls["batched"] += n > 1
        for _ in range(n):
            original(self, 1)

    monkeypatch.setattr(Plant, "step", single_steps)
    slow = run_trial("circle", HoverController(vehicle), seed=3, duration_s=0.6)
    assert calls["batched"] > 50  # the runner did batch steps
    assert fast.status is slow.status and fast.info["steps"] == slow.info["steps"]
    for k, v in fast.series.items():
        np.testing.assert_array_equal(v, slow.series[k], err_msg=k)


def _ee_vel_rel_by_configuration(plant, side, qpos, qvel):
    """Base-frame relative ee velocity at (qpos, qvel): R^T J_arm qd_arm from a fresh kinematics pass."""
    m = plant.model
    side.qpos[:] = qpos
    mujoco.mj_kinematics(m, side)
    mujoco.mj_comPos(m, side)
    jacp = np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, side, jacp, None, m.site("ee").id)
    R = side.xmat[m.body("base").id].reshape(3, 3)
    dadr = plant._dadr
    return R.T @ (jacp[:, dadr] @ qvel[dadr])


def test_end_effector_acceleration_is_the_rate_of_the_relative_velocity():
    """Against (1) the forward difference of the recorded velocity (O(dt)) and (2) an exact
    reference: d/dt v(q, qd) = v(q, qdd) + [v(q + h qd, qd) - v(q - h qd, qd)] / 2h (v linear in qd)."""
    plant = Plant()
    m = plant.model
    side = mujoco.MjData(m)
    prof = get_profile("fast_swing")
    plant.reset(p_W=[0.0, 0.0, -1.5], joint_pos=prof.reference(1.0)[0])  # on the profile: no start jolt
    hover = plant.vehicle_info.mass_total_kg * 9.81 / 4
    rng = np.random.default_rng(9)
    acc, vel, exact_err, scale = [], [], 0.0, 0.0
    flip = np.array([1.0, -1.0, -1.0])
    for k in range(600):
        plant.set_arm_reference(*prof.reference(1.0 + k * plant.physics_dt))
        if k % 25 == 0:  # the base rotates too: the relative velocity is in a moving frame
            plant.set_rotor_commands(hover * (1.0 + 0.1 * rng.uniform(-1, 1, size=4)))
        qpos0, qvel0 = plant.data.qpos.copy(), plant.data.qvel.copy()
        plant.step()
        tr = plant.truth()
        acc.append(tr.ee_acc_rel_B)
        vel.append(tr.ee_vel_rel_B)
        if k % 50 == 10:
            h = 1e-6
            qacc = plant.data.qacc.copy()
            qp, qm = qpos0.copy(), qpos0.copy()
            mujoco.mj_integratePos(m, qp, qvel0, h)
            mujoco.mj_integratePos(m, qm, qvel0, -h)
            ref = (_ee_vel_rel_by_configuration(plant, side, qpos0, qacc)
                   + (_ee_vel_rel_by_configuration(plant, side, qp, qvel0)
                      - _ee_vel_rel_by_configuration(plant, side, qm, qvel0)) / (2 * h))
            exact_err = max(exact_err, np.max(np.abs(tr.ee_acc_rel_B - flip * ref)))
            scale = max(scale, np.max(np.abs(ref)))
    acc, vel = np.array(acc), np.array(vel)
    assert scale > 2.0  # m/s²: a real acceleration
    assert exact_err < 1e-6 * scale, (exact_err, scale)
    fd = np.diff(vel, axis=0) / plant.physics_dt  # v at the starts of steps k and k+1
    rms = np.sqrt(np.mean(acc[:-1] ** 2))
    err = np.sqrt(np.mean((fd - acc[:-1]) ** 2))
    # O(dt) (the step's jerk); measured 0.34 % of the RMS acceleration (the backward difference,
    # which the plant used to report, is 5 % off: it lags half a step)
    assert err < 0.01 * rms, (err, rms)


@pytest.mark.parametrize("stepped", [False, True])
def test_imu_truth_is_the_truth_s_imu_fields(stepped):
    a, b = Plant(), Plant()
    for p in (a, b):
        p.reset(p_W=[0.1, -0.2, -1.4], yaw=0.7, joint_pos=[0.3, 0.5, -0.2, 0.1, 0.4, 0.0])
        p.set_rotor_commands([20.0, 15.0, 22.0, 18.0])
        if stepped:
            p.step(7)
    q, w, f = a.imu_truth()  # computed without the TruthState
    tr = b.truth()
    np.testing.assert_allclose(q, tr.q_WB, rtol=0, atol=1e-15)
    np.testing.assert_allclose(w, tr.omega_B, rtol=0, atol=1e-15)
    np.testing.assert_allclose(f, tr.specific_force_B, rtol=0, atol=1e-12)
    assert np.linalg.norm(f) > 5.0


def test_truth_is_kept_when_a_plant_call_recomputes_the_kinematics():
    a, b = Plant(), Plant()
    prof = get_profile("fast_swing")
    for p in (a, b):
        for k in range(40):
            p.set_arm_reference(*prof.reference(1.0 + k * p.physics_dt))
            p.step()
    a.gripper_grasp_point_W()  # mj_kinematics at the step's end state
    ta, tb = a.truth(), b.truth()
    for name in ("ee_acc_rel_B", "ee_vel_rel_B", "delta_v_W", "specific_force_B"):
        np.testing.assert_array_equal(getattr(ta, name), getattr(tb, name))

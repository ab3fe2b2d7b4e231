"""Physics of the plant: conservation laws, hover, static arm torque, payload mass, rotor torques.

Each test compares MuJoCo's result with an independent, hand-derived expectation.
"""

import mujoco
import numpy as np
import pytest

from pregme.sim import frames
from pregme.scenarios.arm_profiles import get_profile
from pregme.sim.plant import Plant

G = 9.81


def _system_momentum(model, data):
    """Total mass, centre of mass, linear momentum and angular momentum about the CoM (MuJoCo world).

    Computed body by body from each body's CoM velocity (mj_objectVelocity) and rotated inertia,
    not from MuJoCo's subtree quantities.
    """
    mujoco.mj_forward(model, data)
    masses = model.body_mass[1:]
    pos = data.xipos[1:]
    M = masses.sum()
    com = masses @ pos / M
    P = np.zeros(3)
    H = np.zeros(3)
    vel = np.zeros(6)
    for b in range(1, model.nbody):
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, b, vel, 0)
        w, v = vel[:3], vel[3:]
        R = data.ximat[b].reshape(3, 3)
        P += model.body_mass[b] * v
        H += np.cross(data.xipos[b] - com, model.body_mass[b] * v) + R @ (model.body_inertia[b] * (R.T @ w))
    return M, com, P, H


def _conservation_errors(integrator: str, seconds: float = 1.5, physics_dt: float = 0.001):
    """Zero gravity, zero thrust, the arm doing its fast swing: largest drift of CoM, P and H."""
    plant = Plant(physics_dt=physics_dt)
    m, d = plant.model, plant.data
    m.opt.gravity[:] = 0.0
    m.opt.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{integrator}")
    plant.reset(p_W=[0.0, 0.0, -1.5])
    plant.set_rotor_commands(np.zeros(4))
    plant._thrust[:] = 0.0  # motors already stopped: no external force at all
    _, com0, P0, H0 = _system_momentum(m, _copy(m, d))
    base0 = d.qpos[0:3].copy()
    prof = get_profile("fast_swing")
    dcom = dP = dH = P_arm = F_coupling = 0.0
    arm = [b for b in range(m.nbody) if b > m.body("base").id]
    for k in range(int(seconds / plant.physics_dt)):
        plant.set_arm_reference(*prof.reference(1.0 + k * plant.physics_dt))
        plant.step()
        if k % 10 == 0:
            d2 = _copy(m, d)
            _, com, P, H = _system_momentum(m, d2)
            dcom = max(dcom, np.linalg.norm(com - com0))
            dP = max(dP, np.linalg.norm(P - P0))
            dH = max(dH, np.linalg.norm(H - H0))
            vel = np.zeros(6)
            P_a = np.zeros(3)
            for b in arm:
                mujoco.mj_objectVelocity(m, d2, mujoco.mjtObj.mjOBJ_BODY, b, vel, 0)
                P_a += m.body_mass[b] * vel[3:]
            P_arm = max(P_arm, np.linalg.norm(P_a))
            # Zero gravity and thrust: the base accelerates by the arm alone (its Δ_v, physically).
            F_coupling = max(F_coupling, plant.vehicle_info.mass_total_kg * np.linalg.norm(plant.truth().a_W))
    assert np.allclose(P0, 0.0, atol=1e-12) and np.allclose(H0, 0.0, atol=1e-12)
    return dcom, dP, dH, F_coupling * seconds, np.linalg.norm(d.qpos[0:3] - base0)


def test_zero_gravity_zero_thrust_conserves_com_and_momentum_while_the_arm_swings():
    """With RK4 the model conserves them up to RK4's truncation error: no spurious external force or torque.

    The joint PID runs inside MuJoCo, so under RK4 its torque varies within a step and the drift
    is RK4's 4th-order truncation error: measured CoM drift 4.4e-7 m at 1 ms, 2.5e-8 m at 0.5 ms,
    1.5e-9 m at 0.25 ms (a spurious external force would not vanish like dt^4). Hence: the bounds
    at 0.5 ms, and the convergence order from 1 ms to 0.5 ms.
    """
    dcom_coarse = _conservation_errors("RK4", physics_dt=0.001)[0]
    dcom, dP, dH, impulse, base_moved = _conservation_errors("RK4", physics_dt=0.0005)
    assert dcom_coarse / dcom > 8.0  # at least 3rd order (measured 17)
    assert base_moved > 1e-3  # the base is pushed around by the arm (else the test is vacuous)
    assert impulse > 5.0  # N·s: peak arm-base force times duration, the scale of what moves
    assert dcom < 1e-7  # m
    assert dP < 1e-6  # kg·m/s
    assert dH < 1e-6  # kg·m²/s


def test_the_euler_integrator_used_for_ground_truth_conserves_momentum_to_first_order():
    """Semi-implicit Euler at 1 kHz (the plant's integrator) drifts O(dt): measured 0.65 mm of CoM and
    0.013 kg·m/s over 1.5 s of fast swing (started as a step), i.e. 0.02 % of the peak arm-base force
    (39 N) times the duration."""
    dcom, dP, dH, impulse, base_moved = _conservation_errors("EULER")
    assert dcom < 0.5 * base_moved
    assert dP < 2e-3 * impulse
    assert dH < 1e-2


def _copy(m, d):
    d2 = mujoco.MjData(m)
    d2.qpos[:] = d.qpos
    d2.qvel[:] = d.qvel
    return d2


def _settle_held(plant, thrust_each, seconds=1.5):
    """Hold the base with the world weld, run, return the weld's force (world, z up) and torque (base frame) on the base."""
    plant.hold_base(True)
    plant.set_rotor_commands(np.full(4, thrust_each))
    for _ in range(int(seconds / plant.physics_dt)):
        plant.step()
    m, d = plant.model, plant.data
    mujoco.mj_forward(m, d)
    assert not mujoco.mj_isSparse(m)
    hold = m.equality("hold_base").id
    rows = np.flatnonzero((d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (d.efc_id == hold))
    J = d.efc_J.reshape(d.nefc, m.nv)[rows]
    qfrc = J.T @ d.efc_force[rows]  # generalized force of this weld alone
    return qfrc[0:3], qfrc[3:6]


def test_hover_thrust_equals_total_weight():
    plant = Plant()
    weight = plant.vehicle_info.mass_total_kg * G
    assert weight == pytest.approx((5.40 + 2.323 + 0.206) * G, rel=1e-9)
    f_zero, _ = _settle_held(plant, 0.0)
    np.testing.assert_allclose(f_zero, [0.0, 0.0, weight], rtol=1e-6, atol=1e-6)  # the weld carries all
    f_hover, _ = _settle_held(plant, weight / 4)
    # Measured residual: 0.016 N sideways (0.02 % of the weight), the soft weld still settling after
    # the thrust step (1.2 mN after 6 s).
    np.testing.assert_allclose(f_hover, 0.0, atol=5e-4 * weight)  # the rotors carry all


def test_static_arm_offset_gives_the_gravity_torque_m_r_cross_g_on_the_base():
    plant = Plant()
    q = np.array([0.3, 0.9, -0.5, 0.2, 0.6, 0.0])
    plant.reset(p_W=[0.0, 0.0, -1.5], joint_pos=q)
    plant.set_arm_reference(q)
    _, tau_weld_B = _settle_held(plant, plant.vehicle_info.mass_total_kg * G / 4, seconds=2.0)
    m, d = plant.model, plant.data
    mujoco.mj_forward(m, d)
    base = m.body("base").id
    arm = [b for b in range(m.nbody) if b > base]
    # Gravity torque of the arm about the base CoM (world, z up), by hand: Σ m_k r_k × g.
    tau_g = sum(np.cross(d.xipos[b] - d.xpos[base], m.body_mass[b] * np.array([0, 0, -G])) for b in arm)
    R = d.xmat[base].reshape(3, 3)
    assert np.linalg.norm(tau_g) > 0.5  # a real offset: about 1 N·m
    # The weld holds the base still, so it supplies minus the arm's gravity torque.
    np.testing.assert_allclose(tau_weld_B, -R.T @ tau_g, atol=1e-3 * np.linalg.norm(tau_g))


@pytest.mark.parametrize("payload", ["shaker", "staff"])
def test_attaching_a_payload_adds_its_weight_and_releasing_removes_it(payload):
    plant = Plant(payload=payload)
    mass = plant.params["payloads"][payload]["mass"]
    hover = plant.vehicle_info.mass_total_kg * G / 4
    plant.reset(p_W=[0.0, 0.0, -1.5], payload_attached=True)
    assert plant.attached == payload
    f_held, _ = _settle_held(plant, hover)
    np.testing.assert_allclose(f_held, [0.0, 0.0, mass * G], atol=2e-2 * mass * G)
    plant.release()
    assert plant.attached is None
    f_free, _ = _settle_held(plant, hover, seconds=0.3)
    np.testing.assert_allclose(f_free, 0.0, atol=2e-2 * mass * G)
    # The released payload falls freely.
    assert plant.object_grasp_point_W(payload)[2] > plant.gripper_grasp_point_W()[2] + 0.3


def test_reset_with_a_payload_starts_at_its_hover_thrust():
    plant = Plant(payload="shaker")
    tr_thrust = plant._thrust  # before any step: the motor state set by reset
    expected = (plant.vehicle_info.mass_total_kg + 0.220) * G / 4
    np.testing.assert_allclose(tr_thrust, expected, rtol=1e-12)


def test_attach_refuses_an_object_out_of_reach():
    from pregme.errors import ConfigError

    plant = Plant(payload="shaker")
    plant.reset(p_W=[0.0, 0.0, -1.5], payload_attached=False)
    plant.place_object("shaker", [2.0, 0.0, -0.1])
    with pytest.raises(ConfigError, match="shaker"):
        plant.attach("shaker")


def test_applied_rotor_wrench_in_mujoco_matches_the_torque_formula():
    """MuJoCo's actuator wrench on the base (from the MJCF gear) equals Plant.rotor_torque_B, and a CCW rotor yaws the frame clockwise (positive about FRD z)."""
    plant = Plant()
    plant.model.opt.gravity[:] = 0.0
    rng = np.random.default_rng(3)
    m, d = plant.model, plant.data
    for f in [np.array([10.0, 0.0, 0.0, 0.0]), rng.uniform(0.0, 40.0, size=4)]:
        d.ctrl[:4] = f
        d.act[:4] = f  # the rotors' lag state (their thrust) already at the command
        d.ctrl[4:] = 0.0
        mujoco.mj_forward(m, d)
        force_W = frames.vec_mj_to_ned(d.qfrc_actuator[0:3])
        torque_B = frames.vec_mj_to_ned(d.qfrc_actuator[3:6])
        np.testing.assert_allclose(force_W, [0.0, 0.0, -f.sum()], atol=1e-9)
        np.testing.assert_allclose(torque_B, plant.rotor_torque_B(f), atol=1e-9)
    d.ctrl[:4] = [10.0, 0.0, 0.0, 0.0]  # rotor 1: front-right, CCW
    d.act[:4] = d.ctrl[:4]
    mujoco.mj_forward(m, d)
    tz = frames.vec_mj_to_ned(d.qfrc_actuator[3:6])
    assert tz[2] == pytest.approx(0.025 * 10.0)  # +κ f about down: CCW drag turns the frame CW
    assert tz[0] < 0 and tz[1] > 0  # lifting the front-right corner rolls left and pitches up


def test_motor_lag_is_first_order_with_the_stated_time_constant():
    plant = Plant()
    tau = plant.vehicle_info.motor_time_constant_s
    f0 = plant._thrust[0]
    plant.set_rotor_commands(np.full(4, 30.0))
    n = int(round(tau / plant.physics_dt))
    for _ in range(n):
        plant.step()
    f = plant.truth().rotor_thrust_N
    np.testing.assert_allclose(f, 30.0 - (30.0 - f0) * np.exp(-1.0), rtol=1e-9)


def test_rotor_commands_are_clipped_to_the_limits_and_nan_is_refused():
    plant = Plant()
    plant.set_rotor_commands([100.0, -5.0, 20.0, 20.0])
    np.testing.assert_array_equal(plant._thrust_cmd, [41.3, 0.0, 20.0, 20.0])
    with pytest.raises(ValueError, match="thrust_cmd_N"):
        plant.set_rotor_commands([np.nan, 1.0, 1.0, 1.0])


def test_arm_reference_out_of_range_names_the_joint():
    from pregme.errors import ConfigError

    plant = Plant()
    with pytest.raises(ConfigError, match=r"q_ref\[1\] \(j2\).*valid: \[-1.00, 1.00\]"):
        plant.set_arm_reference([0.0, 2.5, 0.0, 0.0, 0.0, 0.0])


def test_free_flight_equilibrium_when_rotors_balance_the_arm_gravity_torque():
    """T = total weight and rotor torque = -Σ m r × g of the arm about the base CoM: nothing moves.

    Solved by hand from the rotor geometry (FRD: thrust along -z at r_i, yaw torque spin κ f), so a
    wrong rotor position, spin sign or frame flip would make the vehicle drift or turn.
    """
    plant = Plant()
    q = np.array([0.0, 0.6, -0.4, 0.0, 0.3, 0.0])
    plant.reset(p_W=[0.0, 0.0, -1.5], joint_pos=q)
    info = plant.vehicle_info
    m, d = plant.model, plant.data
    mujoco.mj_forward(m, d)
    base = m.body("base").id
    arm = [b for b in range(m.nbody) if b > base]
    tau_g_mj = sum(np.cross(d.xipos[b] - d.xpos[base], m.body_mass[b] * np.array([0, 0, -G])) for b in arm)
    tau_g_B = frames.vec_mj_to_ned(tau_g_mj)  # base is level: world and body axes coincide
    r = info.rotor_pos_B
    # r × (0, 0, -f) = (-r_y f, r_x f, 0); yaw: spin κ f; and the collective thrust.
    A = np.vstack([-r[:, 1], r[:, 0], info.rotor_spin * info.yaw_moment_coeff_m, np.ones(4)])
    f = np.linalg.solve(A, np.concatenate([-tau_g_B, [info.mass_total_kg * G]]))
    assert np.ptp(f) > 0.1  # the thrusts really differ
    plant._thrust[:] = f
    plant.set_rotor_commands(f)
    for _ in range(1000):
        plant.step()
    tr = plant.truth()
    assert np.linalg.norm(tr.p_W - [0.0, 0.0, -1.5]) < 1e-4
    assert np.linalg.norm(tr.omega_B) < 1e-4
    assert abs(tr.q_WB[0]) > 1 - 1e-8


@pytest.mark.parametrize("payload", [None, "shaker", "staff"])
def test_reset_starts_the_arm_at_rest_holding_its_pose(payload):
    """The PID integral starts at the static joint torques (arm and held payload): no sag."""
    plant = Plant(payload=payload)
    q = np.array([0.4, 0.8, -0.6, 0.3, 0.5, 0.2])
    plant.reset(p_W=[0.0, 0.0, -1.5], joint_pos=q)
    plant.hold_base(True)
    worst = 0.0
    for _ in range(500):
        plant.step()
        worst = max(worst, np.max(np.abs(plant.truth().joint_pos - q)))
    assert worst < 2e-4, worst  # rad; measured 2e-5 (4e-5 with the shaker); without the preload 0.05 (0.12)

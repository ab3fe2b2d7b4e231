"""The ground-truth coupling from the plant agrees with an independent Newton-Euler computation.

Derivation (world frame, z up as in MuJoCo; "arm" = every body below the base body: arm base
plate, six links, gripper; no payload, no contact, so the only external forces are gravity and
the rotors):

* Linear. ``m_B a_B + m_R a_R = -T R n + m g n`` (NED) with ``a_R`` the arm's CoM acceleration and
  ``m = m_B + m_R``. The paper's ``g n - T R n / m`` is then the system CoM's acceleration, so
  ``Δ_v = a_B - a_G = -(m_R / m) d/dt (ċ_R - v_B)``: minus the rate of change of the arm's
  momentum relative to the base, over the total mass.
* Angular. The arm's Euler equation about the moving base CoM B gives the moment the base exerts
  on it, ``M_BA = dH_A/dt + v_B × P_A - Σ_k r_k × m_k g`` with ``H_A = Σ_k (r_k × m_k v_k + I_k ω_k)``,
  ``r_k = x_k - p_B``, ``P_A = Σ_k m_k v_k``. The base feels ``-M_BA``, so
  ``Δ_ω = I⁻¹ Rᵀ (-M_BA)``.

Both time derivatives are taken along the recorded trajectory. ``x(q, v)`` is linear in the
velocity, so ``dx/dt = ∂x/∂v · v̇ + ∂x/∂q · v``: the first part is
``[x(q_k, v_k+1) - x(q_k, v_k)] / dt`` (the velocity change of the step at fixed configuration),
the second a central difference along the velocity, ``[x(q_k ⊕ h v_k, v_k) - x(q_k ⊖ h v_k, v_k)] / 2h``
(``⊕``: ``mj_integratePos``, h = 1 µs). Nothing here uses the thrust, the rotor torque, the
controller's frames, the nominal mass split or MuJoCo's qacc, which is what the plant's
``delta_*`` come from.
"""

import mujoco
import numpy as np
import pytest

from pregme.sim import frames
from pregme.scenarios.arm_profiles import get_profile
from pregme.sim.plant import Plant

G = 9.81


def _arm_quantities(model, data_side, qpos, qvel, base, arm):
    """Arm CoM offset from the base CoM, and the Newton-Euler terms, at one state (MuJoCo world)."""
    data_side.qpos[:] = qpos
    data_side.qvel[:] = qvel
    mujoco.mj_forward(model, data_side)
    pB = data_side.xpos[base].copy()
    vel = np.zeros(6)
    mujoco.mj_objectVelocity(model, data_side, mujoco.mjtObj.mjOBJ_BODY, base, vel, 0)
    vB = vel[3:].copy()
    mR = model.body_mass[arm].sum()
    cR = model.body_mass[arm] @ data_side.xipos[arm] / mR
    H = np.zeros(3)
    P = np.zeros(3)
    grav = np.zeros(3)
    for b in arm:
        mujoco.mj_objectVelocity(model, data_side, mujoco.mjtObj.mjOBJ_BODY, b, vel, 0)
        w, v = vel[:3], vel[3:]
        r = data_side.xipos[b] - pB
        R = data_side.ximat[b].reshape(3, 3)
        H += np.cross(r, model.body_mass[b] * v) + R @ (model.body_inertia[b] * (R.T @ w))
        P += model.body_mass[b] * v
        grav += np.cross(r, model.body_mass[b] * np.array([0.0, 0.0, -G]))
    return P / mR - vB, H, np.cross(vB, P) - grav, data_side.xmat[base].reshape(3, 3).copy()


def _coupling_errors(physics_dt: float, seconds: float = 0.8):
    """Relative RMS difference between the plant's Δ_v, Δ_ω and the Newton-Euler reference."""
    plant = Plant(physics_dt=physics_dt)
    m = plant.model
    info = plant.vehicle_info
    base = m.body("base").id
    arm = np.array([b for b in range(m.nbody) if b > base])
    mR = m.body_mass[arm].sum()
    assert np.isclose(info.mass_total_kg, m.body_mass[base] + mR)
    dt = plant.physics_dt
    prof = get_profile("fast_swing")
    rng = np.random.default_rng(7)
    plant.reset(p_W=[0.0, 0.0, -2.0])
    hover = info.mass_total_kg * G / 4
    qpos, qvel, dv, dw = [], [], [], []
    n = int(round(seconds / dt))
    for k in range(n):
        plant.set_arm_reference(*prof.reference(1.2 + k * dt))
        if k % 50 == 0:  # uneven thrust too, so T R n and the rotor torque matter
            plant.set_rotor_commands(hover * (1.0 + 0.05 * rng.uniform(-1, 1, size=4)))
        qpos.append(plant.data.qpos.copy())
        qvel.append(plant.data.qvel.copy())
        plant.step()
        tr = plant.truth()
        dv.append(tr.delta_v_W)  # belongs to the state recorded just before the step
        dw.append(tr.delta_w_B)
    side = mujoco.MjData(m)
    I = info.inertia_base_B
    dv_ref, dw_ref, dv_sim, dw_sim = [], [], [], []
    h = 1e-6
    for k in range(1, n - 1):
        rd, H, cross, R_mj = _arm_quantities(m, side, qpos[k], qvel[k], base, arm)
        rd_v, H_v, _, _ = _arm_quantities(m, side, qpos[k], qvel[k + 1], base, arm)
        q_plus, q_minus = qpos[k].copy(), qpos[k].copy()
        mujoco.mj_integratePos(m, q_plus, qvel[k], h)
        mujoco.mj_integratePos(m, q_minus, qvel[k], -h)
        rd_p, H_p, _, _ = _arm_quantities(m, side, q_plus, qvel[k], base, arm)
        rd_m, H_m, _, _ = _arm_quantities(m, side, q_minus, qvel[k], base, arm)
        rdd = (rd_v - rd) / dt + (rd_p - rd_m) / (2 * h)
        H_dot = (H_v - H) / dt + (H_p - H_m) / (2 * h)
        dv_mj = -(mR / info.mass_total_kg) * rdd
        M_BA = H_dot + cross
        tau_arm_B = frames.vec_mj_to_ned(R_mj.T @ (-M_BA))
        dv_ref.append(frames.vec_mj_to_ned(dv_mj))
        dw_ref.append(np.linalg.solve(I, tau_arm_B))
        dv_sim.append(dv[k])
        dw_sim.append(dw[k])
    dv_ref, dw_ref, dv_sim, dw_sim = map(np.array, (dv_ref, dw_ref, dv_sim, dw_sim))
    # The coupling is large here (the test would be vacuous otherwise) ...
    assert np.sqrt(np.mean(dv_sim**2)) > 0.1  # m/s²
    assert np.sqrt(np.mean(dw_sim**2)) > 0.5  # rad/s²
    err_v = np.sqrt(np.mean((dv_sim - dv_ref) ** 2)) / np.sqrt(np.mean(dv_sim**2))
    err_w = np.sqrt(np.mean((dw_sim - dw_ref) ** 2)) / np.sqrt(np.mean(dw_sim**2))
    return err_v, err_w


@pytest.mark.slow
def test_true_coupling_matches_newton_euler_on_the_arm():
    # Measured at 1 kHz over 0.8 s of fast swing with uneven thrust: 1.1e-5 (Δ_v) and 4.1e-6 (Δ_ω)
    # relative RMS; every sample but one agrees to 1e-8, that one (k = 583) differs by 1.3e-4 m/s²
    # in Δ_v, independently of the difference step h (not explained).
    err_v, err_w = _coupling_errors(0.001)
    assert err_v < 1e-4, err_v
    assert err_w < 1e-4, err_w


def test_hover_at_rest_has_the_paper_model_exact_and_no_coupling():
    """Arm straight and still, no gravity torque beyond the arm's small offset: Δ_v ≈ 0 at hover."""
    plant = Plant()
    plant.step()
    tr = plant.truth()
    # At rest, thrust = weight: the system CoM does not accelerate; the base only by the arm's response.
    np.testing.assert_allclose(tr.a_W, tr.delta_v_W, atol=1e-12)  # T = m g exactly: model term is zero
    np.testing.assert_allclose(tr.specific_force_B, [0.0, 0.0, -G] + tr.a_W, atol=1e-3)
    assert tr.thrust_N == plant.vehicle_info.mass_total_kg * G


def test_true_accelerations_are_exactly_the_velocity_change_of_the_step():
    """a_W and omega_dot_B are what moved v_W and omega_B through the step (semi-implicit Euler)."""
    plant = Plant()
    prof = get_profile("shake")
    rng = np.random.default_rng(2)
    hover = plant.vehicle_info.mass_total_kg * G / 4
    v_prev = np.zeros(3)
    w_prev = np.zeros(3)
    worst_v = worst_w = 0.0
    for k in range(400):
        plant.set_arm_reference(*prof.reference(0.5 + k * plant.physics_dt))
        plant.set_rotor_commands(hover * (1.0 + 0.1 * rng.uniform(-1, 1, size=4)))
        plant.step()
        tr = plant.truth()
        worst_v = max(worst_v, np.max(np.abs((tr.v_W - v_prev) / plant.physics_dt - tr.a_W)))
        worst_w = max(worst_w, np.max(np.abs((tr.omega_B - w_prev) / plant.physics_dt - tr.omega_dot_B)))
        v_prev, w_prev = tr.v_W, tr.omega_B
    assert worst_v < 1e-9
    assert worst_w < 1e-9

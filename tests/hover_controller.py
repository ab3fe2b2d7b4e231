"""A small geometric hover/tracking controller for the runner's tests (not shipped as a peer).

Position PD with reference feed-forward gives the wanted acceleration ``a_c``; the thrust vector
follows from ``v' = -T R n / m + g n``: ``T R n = m (g n - a_c)``. Attitude: ``R_d`` with columns
``b1, b2, b3`` (DESIGN.md), torque ``τ = -K_R e_R - K_ω ω + ω × I ω`` with
``e_R = ½ (R_dᵀR - RᵀR_d)^∨``; allocation by inverting the quad-X mixer of ``VehicleInfo``.
It reads only SensorData, like every controller.
"""

from __future__ import annotations

import numpy as np

from pregme.controllers.base import Command, Reference, SensorData
from pregme.vehicle import VehicleInfo

N = np.array([0.0, 0.0, 1.0])


def quat_to_rot(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def mixer(vehicle: VehicleInfo) -> np.ndarray:
    """``[T, τx, τy, τz] = A f`` for rotor thrusts f (FRD, thrust along -z_B)."""
    r = vehicle.rotor_pos_B
    return np.vstack([np.ones(4), -r[:, 1], r[:, 0], vehicle.rotor_spin * vehicle.yaw_moment_coeff_m])


class HoverController:
    name = "test-hover"

    def __init__(self, vehicle: VehicleInfo, rate_hz: float = 250.0, kp: float = 6.0, kd: float = 4.5,
                 att_bandwidth: float = 15.0):
        self.vehicle = vehicle
        self.rate_hz = rate_hz
        self.m = vehicle.mass_total_kg
        self.I = vehicle.inertia_base_B
        self.kp, self.kd = kp, kd
        self.a_max = 3.0  # m/s²
        Id = np.diag(self.I)
        self.K_R = Id * att_bandwidth**2
        self.K_w = Id * 2 * 0.8 * att_bandwidth
        self.A_inv = np.linalg.inv(mixer(vehicle))

    def reset(self, sensors: SensorData, ref: Reference) -> None:
        pass

    def update(self, s: SensorData, ref: Reference, dt: float) -> Command:
        g = self.vehicle.gravity_mps2
        a_c = ref.a_W + self.kp * (ref.p_W - s.p_W) + self.kd * (ref.v_W - s.v_W)
        norm = np.linalg.norm(a_c)
        if norm > self.a_max:  # keeps a setpoint step gentle (tilt below ~17 deg)
            a_c *= self.a_max / norm
        t_vec = self.m * (g * N - a_c)
        T = float(np.linalg.norm(t_vec))
        b3 = t_vec / T
        a = np.array([np.cos(ref.yaw), np.sin(ref.yaw), 0.0])
        b2 = np.cross(b3, a)
        b2 /= np.linalg.norm(b2)
        b1 = np.cross(b2, b3)
        R_d = np.column_stack([b1, b2, b3])
        R = quat_to_rot(s.q_WB)
        E = 0.5 * (R_d.T @ R - R.T @ R_d)
        e_R = np.array([E[2, 1], E[0, 2], E[1, 0]])
        w = s.omega_B
        tau = -self.K_R * e_R - self.K_w * w + np.cross(w, self.I @ w)
        f = self.A_inv @ np.concatenate([[T], tau])
        f = np.clip(f, self.vehicle.thrust_min_N, self.vehicle.thrust_max_N)
        A = mixer(self.vehicle)
        u = A @ f
        return Command(rotor_thrust_N=f, thrust_N=float(u[0]), torque_B=u[1:],
                       log={"rho_p": np.full(3, 0.5)})


def make_hover_controller(vehicle: VehicleInfo, **options) -> HoverController:
    return HoverController(vehicle, **options)


class ConstantController:
    """Commands the same rotor thrusts every tick (NaN, full or zero thrust for the ExitStatus tests)."""

    name = "test-constant"
    rate_hz = 250.0

    def __init__(self, thrust_N):
        self.f = np.asarray(thrust_N, dtype=float)

    def reset(self, sensors, ref):
        pass

    def update(self, s, ref, dt):
        return Command(rotor_thrust_N=self.f.copy(), thrust_N=float(np.sum(self.f)), torque_B=np.zeros(3))

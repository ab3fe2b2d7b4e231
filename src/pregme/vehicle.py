"""What a controller may know about the vehicle: its nominal numbers (a leaf module).

The simulator builds :class:`VehicleInfo` from a vehicle table (``pregme.sim.plant.Plant.vehicle_info``),
a user from their own airframe; the controller library (``pregme.control``) and every controller
adapter (``pregme.controllers``) read it. It imports nothing of the package, so every layer may use it.

Frames: body FRD, relative to the base's centre of mass; SI units. Rotor order and spin directions
are the vehicle file's (PX4's quad-X for the shipped vehicles, see :mod:`pregme.controllers.base`);
N rotors (4, 6 or 8) and k arm joints (0 to 8; 0: no arm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ArmLinkInfo:
    """One arm link and the revolute joint that moves it (controller-side kinematic model).

    Attributes
    ----------
    joint : str
        Joint name (as in ``VehicleInfo.arm_joint_names``).
    origin_pos : ndarray, shape (3,)
        Joint frame origin in the parent link's frame, m.
    origin_R : ndarray, shape (3, 3)
        Joint frame orientation at zero angle, parent frame (maps joint-frame vectors to the parent's).
    axis : ndarray, shape (3,)
        Unit rotation axis, joint (= link) frame.
    mass_kg : float
        Link mass, kg.
    com : ndarray, shape (3,)
        Link centre of mass, link frame, m.
    """

    joint: str
    origin_pos: np.ndarray
    origin_R: np.ndarray
    axis: np.ndarray
    mass_kg: float
    com: np.ndarray


@dataclass(frozen=True)
class ArmInfo:
    """Nominal kinematics and masses of the arm, for controllers with centre-of-mass terms.

    The arm's base frame ``A`` sits at ``mount_pos_B`` with orientation ``mount_R_B`` (FRD, from the
    base's centre of mass); ``links`` follow in joint order, each relative to its parent (``A`` for
    the first). Link frames are the model's own (not FRD); only the mount is expressed in FRD.

    Attributes
    ----------
    mount_pos_B : ndarray, shape (3,)
        Origin of frame ``A``, FRD, m, relative to the base's centre of mass.
    mount_R_B : ndarray, shape (3, 3)
        Maps frame-``A`` vectors to FRD.
    base_mass_kg : float
        The arm's base plate (fixed to the mount), kg.
    base_com : ndarray, shape (3,)
        Its centre of mass, frame ``A``, m.
    links : tuple of ArmLinkInfo
        The moving links, in joint order.
    tool_mass_kg : float
        Rigid tool on the last link (gripper; no payload), kg.
    tool_com : ndarray, shape (3,)
        Its centre of mass, last link's frame, m.
    """

    mount_pos_B: np.ndarray
    mount_R_B: np.ndarray
    base_mass_kg: float
    base_com: np.ndarray
    links: tuple[ArmLinkInfo, ...]
    tool_mass_kg: float
    tool_com: np.ndarray


@dataclass(frozen=True)
class VehicleInfo:
    """What a controller is allowed to know about the vehicle (nominal values).

    Attributes
    ----------
    mass_total_kg : float
        ``m_B + m_R``: base, arm and gripper (no payload), kg.
    mass_base_kg : float
        Base (quadcopter) alone, kg.
    inertia_base_B : ndarray, shape (3, 3)
        Inertia of the base about its centre of mass, FRD, kg·m². The paper's ``I``.
    rotor_pos_B : ndarray, shape (N, 3)
        Rotor positions relative to the base's centre of mass, FRD, m, in the vehicle's rotor order.
    rotor_spin : ndarray, shape (N,)
        +1 for CCW (seen from above), -1 for CW.
    yaw_moment_coeff_m : float
        Rotor drag torque per unit thrust, m (a vehicle whose rotors differ: their mean; the
        spread is the plant's, as model error).
    thrust_min_N, thrust_max_N : float
        Per-rotor thrust limits, N (rotors that differ: the largest minimum, the smallest maximum).
    motor_time_constant_s : float
        First-order motor lag, s (rotors that differ: their mean).
    gravity_mps2 : float
        Gravitational acceleration, m/s².
    arm_joint_names : tuple of str
        Arm joints in the order of ``SensorData.joint_pos``.
    arm : ArmInfo or None
        The arm's kinematics and masses (for centre-of-mass feedforwards), if known.
    weight_N : float or None
        Gravitational force on base, arm and gripper, N, where it differs from
        ``mass_total_kg * gravity_mps2`` (e.g. arm links without gravity); None: equal. What a
        converged hover-thrust estimator finds.
    rotor_axis_B : ndarray, shape (N, 3), or None
        Unit direction of each rotor's thrust force, FRD: None for every rotor along −z_B (upright
        rotors); a tilted rotor's thrust also pushes sideways and its drag torque acts about its axis.
    esc_omega_min_ratio : float or None
        For controllers that output a normalised motor command ``o`` in [0, 1] (PX4's mixer
        output): ``None``, rotor thrust is linear in it, ``thrust_max_N · o``; a number ``r`` in
        [0, 1), the command sets the rotor speed linearly from ``r ω_max`` to ``ω_max`` (an ESC
        range such as Gazebo's SIM_GZ_EC_MIN/MAX) and thrust goes with ω², so
        ``thrust_max_N · (r + (1 − r) o)²``. See :func:`motor_thrust_N`.
    """

    mass_total_kg: float
    mass_base_kg: float
    inertia_base_B: np.ndarray
    rotor_pos_B: np.ndarray
    rotor_spin: np.ndarray
    yaw_moment_coeff_m: float
    thrust_min_N: float
    thrust_max_N: float
    motor_time_constant_s: float
    gravity_mps2: float = 9.81
    arm_joint_names: tuple[str, ...] = ()
    arm: ArmInfo | None = None
    weight_N: float | None = None
    esc_omega_min_ratio: float | None = None
    rotor_axis_B: np.ndarray | None = None

    @property
    def n_rotors(self) -> int:
        """N, the number of rotors."""
        return int(np.asarray(self.rotor_pos_B).shape[0])


def rotor_wrench_matrix(vehicle: VehicleInfo) -> np.ndarray:
    """``W`` (4, N) with ``W @ f = (τ_x, τ_y, τ_z, T)`` for rotor thrusts ``f`` (N): the body torque
    (FRD, N·m) of thrust ``f_i`` along its axis ``a_i`` (−z_B when upright) at ``rotor_pos_B[i]``,
    ``r_i × a_i f_i``, plus its drag torque ``−spin_i κ f_i a_i`` (``spin_i κ f_i`` about z_B when
    upright), and the collective thrust along −z_B, ``−a_i,z f_i``."""
    r = np.asarray(vehicle.rotor_pos_B, dtype=float)
    spin = np.asarray(vehicle.rotor_spin, dtype=float)
    if vehicle.rotor_axis_B is None:
        return np.vstack([-r[:, 1], r[:, 0], spin * vehicle.yaw_moment_coeff_m, np.ones(len(r))])
    a = np.asarray(vehicle.rotor_axis_B, dtype=float)
    tau = np.cross(r, a) - (spin * vehicle.yaw_moment_coeff_m)[:, None] * a
    return np.vstack([tau.T, -a[:, 2]])

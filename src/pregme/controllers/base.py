"""The contract between the simulator (or a real vehicle) and every controller.

Frames: world NED (``_W``), body FRD (``_B``). Quaternions scalar-first ``(w, x, y, z)``,
``q_WB`` maps body vectors to world. SI units. Rotor order and spin directions are PX4's
quad-X: 1 front-right (CCW), 2 rear-left (CCW), 3 front-left (CW), 4 rear-right (CW),
"CCW" as seen from above. The yaw torque (about +z_B, i.e. down) of rotor i is
``spin_i * yaw_moment_coeff_m * f_i`` with ``spin = +1`` for CCW rotors: a CCW rotor's drag
turns the frame clockwise seen from above, which is positive about the down axis.

The simulator calls :meth:`Controller.update` at ``controller.rate_hz`` with the newest
sensor data; the controller runs its slower loops (e.g. position at 100 Hz on each new
motion-capture sample, ``SensorData.mocap_new``) inside. It returns per-rotor thrust
commands; the simulator's motors then lag behind them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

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
    rotor_pos_B : ndarray, shape (4, 3)
        Rotor positions relative to the base's centre of mass, FRD, m, PX4 order.
    rotor_spin : ndarray, shape (4,)
        +1 for CCW (seen from above), -1 for CW.
    yaw_moment_coeff_m : float
        Rotor drag torque per unit thrust, m.
    thrust_min_N, thrust_max_N : float
        Per-rotor thrust limits, N.
    motor_time_constant_s : float
        First-order motor lag, s.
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


def motor_thrust_N(command, vehicle: VehicleInfo) -> np.ndarray:
    """Rotor thrust, N, of normalised motor commands (clipped to [0, 1]) on ``vehicle``'s ESC curve."""
    o = np.clip(np.asarray(command, dtype=float), 0.0, 1.0)
    r = vehicle.esc_omega_min_ratio
    if r is None:
        return vehicle.thrust_max_N * o
    return vehicle.thrust_max_N * (r + (1.0 - r) * o) ** 2


def motor_command(thrust_N, vehicle: VehicleInfo) -> np.ndarray:
    """Normalised motor command in [0, 1] that gives ``thrust_N`` (the inverse of :func:`motor_thrust_N`,
    clipped to the curve's range)."""
    x = np.clip(np.asarray(thrust_N, dtype=float) / vehicle.thrust_max_N, 0.0, 1.0)
    r = vehicle.esc_omega_min_ratio
    if r is None:
        return x
    return np.clip((np.sqrt(x) - r) / (1.0 - r), 0.0, 1.0)


def motor_thrust_slope_N(command, vehicle: VehicleInfo) -> np.ndarray:
    """d(thrust)/d(command), N per unit command, at ``command``: ``thrust_max_N`` on a linear curve."""
    o = np.clip(np.asarray(command, dtype=float), 0.0, 1.0)
    r = vehicle.esc_omega_min_ratio
    if r is None:
        return np.full_like(o, vehicle.thrust_max_N)
    return 2.0 * vehicle.thrust_max_N * (1.0 - r) * (r + (1.0 - r) * o)


def rotor_wrench_matrix(vehicle: VehicleInfo) -> np.ndarray:
    """``W`` (4, 4) with ``W @ f = (τ_x, τ_y, τ_z, T)`` for rotor thrusts ``f`` (N): the body torque
    (FRD, N·m) of thrust ``f_i`` along −z_B at ``rotor_pos_B[i]`` plus its drag torque
    ``spin_i κ f_i`` about z_B, and the collective thrust."""
    r = np.asarray(vehicle.rotor_pos_B, dtype=float)
    return np.vstack([-r[:, 1], r[:, 0], np.asarray(vehicle.rotor_spin, dtype=float) * vehicle.yaw_moment_coeff_m,
                      np.ones(4)])


def hover_command(vehicle: VehicleInfo, *, use_weight: bool = True) -> float:
    """Normalised motor command at which the four rotors carry the vehicle (``weight_N`` if set and
    ``use_weight``, else ``mass_total_kg · gravity_mps2``): what PX4's hover-thrust estimator
    converges to."""
    weight = (vehicle.weight_N if use_weight and vehicle.weight_N is not None
              else vehicle.mass_total_kg * vehicle.gravity_mps2)
    return float(motor_command(weight / 4.0, vehicle))


@dataclass
class SensorData:
    """What the controller sees at one tick: sensor data and the onboard estimate, never the truth.

    Attributes
    ----------
    t : float
        Time of this tick, s.
    p_W : ndarray (3,)
        Position of the base, NED, m (newest motion-capture sample).
    v_W : ndarray (3,)
        Velocity estimate, NED, m/s (onboard estimator from motion capture and IMU).
    q_WB : ndarray (4,)
        Attitude estimate, scalar-first.
    omega_B : ndarray (3,)
        Gyro angular rate, FRD, rad/s.
    accel_B : ndarray (3,)
        Accelerometer specific force (acceleration minus gravity), FRD, m/s²: ``[0, 0, -9.81]`` in level hover.
    joint_pos, joint_vel : ndarray (6,)
        Measured arm joint angles (rad) and rates (rad/s).
    mocap_stamp : float
        Time at which the newest motion-capture sample was taken, s (latency: ``t - mocap_stamp``).
    mocap_new : bool
        A motion-capture sample arrived since the previous tick.
    mocap_valid, imu_valid : bool
        False while the sensor is out (dropout) or its data failed a sanity check.
    """

    t: float
    p_W: np.ndarray
    v_W: np.ndarray
    q_WB: np.ndarray
    omega_B: np.ndarray
    accel_B: np.ndarray
    joint_pos: np.ndarray
    joint_vel: np.ndarray
    mocap_stamp: float
    mocap_new: bool = True
    mocap_valid: bool = True
    imu_valid: bool = True

    def mocap_age(self) -> float:
        """Age of the newest motion-capture sample, ``t - mocap_stamp``, s; NaN if either is not a
        number (the controllers' cores then count the sample as stale)."""
        try:
            return float(self.t) - float(self.mocap_stamp)
        except (TypeError, ValueError):
            return math.nan


@dataclass
class Reference:
    """The setpoint of the base at one tick (NED).

    Attributes
    ----------
    p_W, v_W, a_W : ndarray (3,)
        Desired position (m), velocity (m/s), acceleration (m/s²).
    yaw : float
        Desired heading ψ_d, rad.
    new_manoeuvre : bool
        True on the tick where a new manoeuvre starts (a setpoint step): controllers with a
        performance envelope / preset trajectory restart them here.
    """

    p_W: np.ndarray
    v_W: np.ndarray = field(default_factory=lambda: np.zeros(3))
    a_W: np.ndarray = field(default_factory=lambda: np.zeros(3))
    yaw: float = 0.0
    new_manoeuvre: bool = False


@dataclass
class Command:
    """A controller's output at one tick.

    Attributes
    ----------
    rotor_thrust_N : ndarray (4,)
        Commanded thrust per rotor, N, PX4 order, inside [thrust_min_N, thrust_max_N].
    thrust_N : float
        Collective thrust actually allocated, N.
    torque_B : ndarray (3,)
        Body torque actually allocated, FRD, N·m.
    log : dict
        Optional internals for the result time series, by name: e.g. ``rho_p`` (3,),
        ``beta_p`` (3,), ``delta_hat_v`` (3,), ``delta_hat_w`` (3,), ``status`` (int flags).
    """

    rotor_thrust_N: np.ndarray
    thrust_N: float
    torque_B: np.ndarray
    log: dict = field(default_factory=dict)


@runtime_checkable
class Controller(Protocol):
    """Every controller (PreGME, its ablations, PX4, the peers) implements this."""

    name: str
    rate_hz: float

    def reset(self, sensors: SensorData, ref: Reference) -> None:
        """Start from the first measurement: observers initialised, integrators cleared."""
        ...

    def update(self, sensors: SensorData, ref: Reference, dt: float) -> Command:
        """One tick, ``dt`` seconds after the previous one. Never returns NaN."""
        ...

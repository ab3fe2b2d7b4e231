"""The contract between the simulator (or a real vehicle) and every controller.

Frames: world NED (``_W``), body FRD (``_B``). Quaternions scalar-first ``(w, x, y, z)``,
``q_WB`` maps body vectors to world. SI units. N rotors (4, 6 or 8) in the vehicle's rotor order
(``VehicleInfo.rotor_pos_B``; the shipped quads: PX4's quad-X, 1 front-right (CCW), 2 rear-left
(CCW), 3 front-left (CW), 4 rear-right (CW)), "CCW" as seen from above; k arm joints (0 to 8) in
the order of ``VehicleInfo.arm_joint_names``. The yaw torque (about +z_B, i.e. down) of rotor i is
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

from pregme.errors import ConfigError
from pregme.vehicle import VehicleInfo

#: The rotor counts the C++ controllers are built for (cpp/include/pregme/rotor_count.hpp).
ROTOR_COUNTS = (4, 6, 8)


def rotor_count(vehicle: VehicleInfo) -> int:
    """N of ``vehicle``, checked: 4, 6 or 8 finite rotor positions (N, 3) with N spins of ±1, and a
    layout that can produce roll, pitch, yaw and thrust independently (the allocation's
    effectiveness of rank 4, as the C++ core judges it). Else a ConfigError saying why."""
    from pregme import _core

    pos = np.asarray(vehicle.rotor_pos_B, dtype=float)
    spin = np.asarray(vehicle.rotor_spin, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 3 or pos.shape[0] not in ROTOR_COUNTS:
        raise ConfigError(f"vehicle.rotor_pos_B: shape {pos.shape}; the controllers fly N = 4, 6 or 8 rotors, (N, 3)")
    if not np.all(np.isfinite(pos)):
        raise ConfigError(f"vehicle.rotor_pos_B={pos.tolist()!r}: must be finite")
    if spin.shape != (pos.shape[0],) or not np.all(np.abs(spin) == 1.0):
        raise ConfigError(f"vehicle.rotor_spin={spin.tolist()!r}: must be {pos.shape[0]} values of +1 (CCW) or -1 (CW)")
    g = _core.RotorGeometry()
    g.pos_B, g.spin = pos, spin
    g.yaw_moment_coeff = float(vehicle.yaw_moment_coeff_m)
    g.thrust_min, g.thrust_max = float(vehicle.thrust_min_N), float(vehicle.thrust_max_N)
    a = _core.Allocator()
    if not a.configure(g):
        raise ConfigError(f"vehicle rotors (N = {pos.shape[0]}, positions {np.round(pos, 4).tolist()}, "
                          f"spins {spin.astype(int).tolist()}): {a.problem}")
    return int(pos.shape[0])


def arm_joint_count(vehicle: VehicleInfo) -> int:
    """k, the arm's joint count (0 without an arm): the length of ``arm_joint_names``, at most 8."""
    k = len(vehicle.arm_joint_names)
    if k > 8:
        raise ConfigError(f"vehicle.arm_joint_names: {k} joints; the controllers model at most 8")
    return k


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


def hover_command(vehicle: VehicleInfo, *, use_weight: bool = True) -> float:
    """Normalised motor command at which the N rotors carry the vehicle (``weight_N`` if set and
    ``use_weight``, else ``mass_total_kg · gravity_mps2``): what PX4's hover-thrust estimator
    converges to."""
    weight = (vehicle.weight_N if use_weight and vehicle.weight_N is not None
              else vehicle.mass_total_kg * vehicle.gravity_mps2)
    return float(motor_command(weight / vehicle.n_rotors, vehicle))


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
    joint_pos, joint_vel : ndarray (k,)
        Measured arm joint angles (rad) and rates (rad/s), k = ``len(VehicleInfo.arm_joint_names)``.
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
    rotor_thrust_N : ndarray (N,)
        Commanded thrust per rotor, N, in the vehicle's rotor order, inside [thrust_min_N, thrust_max_N].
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

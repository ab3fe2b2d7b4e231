"""INDI peer: incremental nonlinear dynamic inversion for attitude and position (C++ core
``pregme._core.Indi``, ``cpp/include/pregme/indi.hpp``).

References: E. J. J. Smeur, Q. P. Chu, G. C. H. E. de Croon, "Adaptive incremental nonlinear
dynamic inversion for attitude control of micro air vehicles", J. Guidance, Control, and Dynamics
39(3):450–461, 2016 (the inner loop, its filtering and actuator synchronisation; without the
adaptive effectiveness); E. Tal, S. Karaman, "Accurate tracking of aggressive quadrotor trajectories
using incremental nonlinear dynamic inversion and differential flatness", IEEE Trans. Control
Systems Technology, 2021 (the torque form and the nonlinear thrust-vector increment); E. J. J.
Smeur, G. C. H. E. de Croon, Q. P. Chu, "Cascaded incremental nonlinear dynamic inversion for MAV
disturbance rejection", Control Engineering Practice 73:79–90, 2018 (the outer loop's increment
bounds). Specification: ``reference/indi-and-linear-eso.md`` §A.

Choices (see also the header):

* Input ``u`` = rotor thrust (N), so the effectiveness is constant: rotor positions, spin
  directions and ``yaw_moment_coeff_m`` from :class:`VehicleInfo`, inertia = the base's (the only
  one a controller is given; the arm's reaction is what INDI measures and cancels).
* Actuator state from a first-order model with the vehicle's nominal ``motor_time_constant_s``
  (no rotor-speed feedback), driven by the clipped command and filtered by the same
  2nd-order Butterworth ``H`` as the angular acceleration, the acceleration and the thrust vector.
  No spin-up (G2) term: the rotor inertia is not in the vehicle description.
* Gains from the actuator time constant τ_m (reference §A6): roll/pitch ``K_Ω = 0.5/τ_m``,
  ``K_η = (K_Ω/1.6)²`` (damping 0.8 without lag); yaw half of that ``K_Ω``; position
  ``ω = √K_η / 4``, ``K_p = ω/1.8``, ``K_v = 1.8 ω`` (damping 0.9). With τ_m = 50 ms: K_Ω = 10 s⁻¹,
  K_η ≈ 39 s⁻², K_p ≈ 0.87 s⁻¹, K_v ≈ 2.8 s⁻¹.
* Everything at every call, ``rate_hz`` = 500 Hz by default (the simulated IMU rate); ``H`` cutoff
  ``filter_cutoff_hz`` = 10 Hz (delay ≈ 22 ms; the Crazyflie and PX4 ports use 8–10 Hz).
* **Sensor validity** (in the core, ``indi.hpp``). The motion capture is *stale* when
  ``SensorData.mocap_valid`` is False or its sample is older than ``max_position_age_s`` (default
  0.1 s, the simulated sensors' ``mocap_max_age_s``; age = ``t − mocap_stamp``): the outer loop does
  not run and its last attitude setpoint and collective thrust are held, while the inner loop and
  the filters (fed by the IMU and the actuator model) go on; there is no integrator to wind up, so
  the outer loop resumes on the current measurements. ``SensorData.imu_valid`` False: the rotor
  command is held, the actuator model follows it, no filter is fed; at the next valid sample the
  filters restart there (Ω̇_f = 0, no increment from a derivative across the gap). Status bits
  (``Command.log["status"]``): ``STATUS_POSITION_STALE`` (1 << 10), ``STATUS_IMU_INVALID``
  (1 << 11), the positions of the PreGME core's ``position_stale`` and ``attitude_stale``.

Options of :func:`make_indi`: ``rate_hz``, ``filter_cutoff_hz``, ``k_att``, ``k_rate``, ``k_pos``,
``k_vel`` (each 3 values), ``tilt_max_deg``, ``rate_max``, ``vel_max_xy``, ``vel_max_z``,
``max_position_age_s`` (s, in (0, 10]).

Parameter space (:data:`INDI_SPACE`, for ``pregme tune --controller indi``): the four gains (roll
and pitch apart from yaw for ``k_att``, ``k_rate``; horizontal apart from vertical for ``k_pos``,
``k_vel``) and the filter cut-off ``filter_cutoff_hz``. Defaults: the gains derived from the
vehicle's motor time constant (:func:`default_gains`; bounds wide enough for the paper's 50 ms and
q940's 12.5 ms), 10 Hz. Limits (tilt, rate, velocities) stay as above.
"""

from __future__ import annotations

import math

import numpy as np

from pregme.controllers.base import Command, Reference, SensorData, rotor_count
from pregme.vehicle import VehicleInfo
from pregme.controllers.space import Parameter, ParameterSpace
from pregme.errors import ConfigError

STATUS_INPUT_INVALID = 1
STATUS_SATURATED = 2
STATUS_POSITION_STALE = 1 << 10  # motion capture stale or invalid: outer loop frozen, q_sp and T_c held
STATUS_IMU_INVALID = 1 << 11     # IMU invalid: rotor command held, filters not fed


def _number(name: str, value, low: float, high: float) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name}={value!r} must be a number in ({low:g}, {high:g}]") from None
    if not (math.isfinite(x) and low < x <= high):
        raise ConfigError(f"{name}={value!r} must be in ({low:g}, {high:g}]")
    return x


def _vec3(name: str, value, low: float, high: float) -> np.ndarray:
    try:
        v = np.broadcast_to(np.asarray(value, dtype=float), (3,)).copy()
    except (TypeError, ValueError):
        raise ConfigError(f"{name}={value!r} must be 3 numbers in ({low:g}, {high:g}]") from None
    if not np.all(np.isfinite(v) & (v > low) & (v <= high)):
        raise ConfigError(f"{name}={value!r} must be 3 numbers in ({low:g}, {high:g}]")
    return v


def default_gains(motor_time_constant_s: float) -> dict[str, np.ndarray]:
    """The gains derived from the actuator time constant (see the module docstring)."""
    k_rate_rp = 0.5 / motor_time_constant_s
    k_rate_y = 0.5 * k_rate_rp
    k_att = np.array([(k_rate_rp / 1.6) ** 2] * 2 + [(k_rate_y / 1.6) ** 2])
    w_pos = math.sqrt(k_att[0]) / 4.0
    return {"k_att": k_att, "k_rate": np.array([k_rate_rp, k_rate_rp, k_rate_y]),
            "k_pos": np.full(3, w_pos / 1.8), "k_vel": np.full(3, 1.8 * w_pos)}


def _space_defaults(vehicle: VehicleInfo) -> dict[str, float]:
    g = default_gains(float(vehicle.motor_time_constant_s))
    out = {}
    for key in ("k_att", "k_rate", "k_pos", "k_vel"):
        out[f"{key}_xy"], out[f"{key}_z"] = float(g[key][0]), float(g[key][2])
    return out


#: What ``pregme tune --controller indi`` searches (module docstring).
INDI_SPACE = ParameterSpace("indi", (
    Parameter("k_att_xy", "1/s²", 4.0, 4000.0, "log", None, (("k_att", (0, 1)),), "roll/pitch attitude gain K_η"),
    Parameter("k_att_z", "1/s²", 1.0, 1000.0, "log", None, (("k_att", (2,)),), "yaw attitude gain K_η"),
    Parameter("k_rate_xy", "1/s", 1.0, 200.0, "log", None, (("k_rate", (0, 1)),), "roll/pitch rate gain K_Ω"),
    Parameter("k_rate_z", "1/s", 0.5, 100.0, "log", None, (("k_rate", (2,)),), "yaw rate gain K_Ω"),
    Parameter("k_pos_xy", "1/s", 0.1, 20.0, "log", None, (("k_pos", (0, 1)),), "horizontal position gain"),
    Parameter("k_pos_z", "1/s", 0.1, 20.0, "log", None, (("k_pos", (2,)),), "vertical position gain"),
    Parameter("k_vel_xy", "1/s", 0.3, 50.0, "log", None, (("k_vel", (0, 1)),), "horizontal velocity gain"),
    Parameter("k_vel_z", "1/s", 0.3, 50.0, "log", None, (("k_vel", (2,)),), "vertical velocity gain"),
    Parameter("filter_cutoff_hz", "Hz", 1.0, 50.0, "log", 10.0, (("filter_cutoff_hz", None),),
              "cut-off of the 2nd-order Butterworth H on every fed-back signal"),
), vehicle_defaults=_space_defaults, note="gain defaults derived from the vehicle's motor time constant")


def indi_params(vehicle: VehicleInfo, *, rate_hz: float = 500.0, filter_cutoff_hz: float = 10.0,
                tilt_max_deg: float = 35.0, rate_max: float = 3.5, vel_max_xy: float = 3.0,
                vel_max_z: float = 2.0, max_position_age_s: float = 0.1, **gains):
    """The core's ``IndiParams`` for ``vehicle``; returns ``(params, rate_hz)``."""
    from pregme import _core

    unknown = sorted(set(gains) - {"k_att", "k_rate", "k_pos", "k_vel"})
    if unknown:
        raise ConfigError(f"indi option {unknown[0]!r} is not known; valid: rate_hz, filter_cutoff_hz, "
                          "tilt_max_deg, rate_max, vel_max_xy, vel_max_z, max_position_age_s, k_att, k_rate, "
                          "k_pos, k_vel")
    rotor_count(vehicle)
    tau = _number("vehicle.motor_time_constant_s", vehicle.motor_time_constant_s, 0.0, 1.0)
    rate_hz = _number("rate_hz", rate_hz, 20.0, 10000.0)
    g = default_gains(tau)
    p = _core.IndiParams()
    p.mass = _number("vehicle.mass_total_kg", vehicle.mass_total_kg, 0.0, 1e4)
    p.inertia = np.asarray(vehicle.inertia_base_B, dtype=float)
    p.rotor_pos = np.asarray(vehicle.rotor_pos_B, dtype=float)
    p.rotor_spin = np.asarray(vehicle.rotor_spin, dtype=float)
    p.yaw_moment_coeff = float(vehicle.yaw_moment_coeff_m)
    p.thrust_min = float(vehicle.thrust_min_N)
    p.thrust_max = float(vehicle.thrust_max_N)
    p.motor_time_constant = tau
    p.gravity = float(vehicle.gravity_mps2)
    p.filter_cutoff_hz = _number("filter_cutoff_hz", filter_cutoff_hz, 0.0, 0.5 * rate_hz)
    p.k_att = _vec3("k_att", gains.get("k_att", g["k_att"]), 0.0, 1e4)
    p.k_rate = _vec3("k_rate", gains.get("k_rate", g["k_rate"]), 0.0, 1e3)
    p.k_pos = _vec3("k_pos", gains.get("k_pos", g["k_pos"]), 0.0, 100.0)
    p.k_vel = _vec3("k_vel", gains.get("k_vel", g["k_vel"]), 0.0, 100.0)
    p.tilt_max = math.radians(_number("tilt_max_deg", tilt_max_deg, 0.0, 80.0))
    p.rate_max = _number("rate_max", rate_max, 0.0, 50.0)
    p.vel_max_xy = _number("vel_max_xy", vel_max_xy, 0.0, 50.0)
    p.vel_max_z = _number("vel_max_z", vel_max_z, 0.0, 20.0)
    p.max_position_age = _number("max_position_age_s", max_position_age_s, 0.0, 10.0)
    return p, rate_hz


class IndiController:
    """INDI as a :class:`~pregme.controllers.base.Controller` (see the module docstring)."""

    name = "indi"

    def __init__(self, vehicle: VehicleInfo, params, rate_hz: float):
        from pregme import _core

        self.rate_hz = float(rate_hz)
        self.params = params
        self._core = _core.Indi(params)
        if not self._core.effectiveness_ok:
            raise ConfigError(f"vehicle rotors (N = {self._core.rotors}): the rotor layout cannot produce roll, "
                              "pitch, yaw and thrust independently (rank B < 4)")
        n = vehicle.n_rotors
        self._hover = np.full(n, vehicle.mass_total_kg * vehicle.gravity_mps2 / n)
        self._wrench = np.asarray(self._core.effectiveness())

    def reset(self, sensors: SensorData, ref: Reference) -> None:
        self._core.reset(np.asarray(sensors.p_W, float), np.asarray(sensors.v_W, float),
                         np.asarray(sensors.q_WB, float), np.asarray(sensors.omega_B, float),
                         np.asarray(sensors.accel_B, float), self._hover)

    def update(self, sensors: SensorData, ref: Reference, dt: float) -> Command:
        f = np.asarray(self._core.update(
            np.asarray(sensors.p_W, float), np.asarray(sensors.v_W, float), np.asarray(sensors.q_WB, float),
            np.asarray(sensors.omega_B, float), np.asarray(sensors.accel_B, float),
            np.asarray(ref.p_W, float), np.asarray(ref.v_W, float), np.asarray(ref.a_W, float),
            float(ref.yaw), float(dt), position_valid=bool(sensors.mocap_valid),
            position_age=sensors.mocap_age(), imu_valid=bool(sensors.imu_valid)))
        input_invalid, saturated, position_stale, imu_invalid = self._core.status_flags()
        flags = ((STATUS_INPUT_INVALID if input_invalid else 0) | (STATUS_SATURATED if saturated else 0)
                 | (STATUS_POSITION_STALE if position_stale else 0) | (STATUS_IMU_INVALID if imu_invalid else 0))
        w = self._wrench @ f
        return Command(rotor_thrust_N=f.copy(), thrust_N=float(w[3]), torque_B=w[:3].copy(), log={"status": flags})


def make_indi(vehicle: VehicleInfo, **options) -> IndiController:
    """The INDI peer for ``vehicle`` (options: see the module docstring)."""
    params, rate_hz = indi_params(vehicle, **options)
    return IndiController(vehicle, params, rate_hz)

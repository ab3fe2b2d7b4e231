"""Baseline I: the PX4 v1.13 multicopter cascade (C++ core ``pregme._core.Px4Cascade``).

What runs (``cpp/include/pregme/px4/``, specified by ``reference/px4-v1.13-cascade.md``):
position P with constrainXY priority -> velocity PID (D on the 5 Hz filtered velocity derivative)
-> thrust vector with hover thrust and 45° tilt limit -> vertical-first saturation with the 0.3
horizontal margin, both anti-windup schemes, the integrator's z clamp -> bodyzToAttitude ->
reduced-attitude P with yaw weight 0.4 and rate limits -> rate PID (D on the 30 Hz filtered angular
acceleration, integrator frozen on the mixer's saturation flags) -> quad-X mixer, airmode 0.

Choices, all stated here once:

* **Loop rates.** Rate loop and mixer on every call, ``rate_hz`` = 1000 Hz by default. PX4 runs
  the rate loop on each new gyro sample, at most ``IMU_GYRO_RATEMAX`` = 800 Hz in v1.13's
  multicopter defaults (rc.mc_defaults); 800 Hz does not divide the simulator's 1 kHz physics,
  and 1 kHz is the nearest rate that does (the simulated IMU samples at the controller's rate
  unless a scenario says otherwise; with a slower IMU, set ``rate_hz`` to its rate, as PX4 would
  run). Attitude loop at 250 Hz (``att_rate_hz``; SITL's ``IMU_INTEG_RATE``). Position loop on
  each new motion-capture sample (``SensorData.mocap_new``, 100 Hz, the EKF2 output rate), or on
  the held sample if none came for 1.5 periods.
* **Hover thrust estimator off** (``MPC_USE_HTE = 0``): ``MPC_THR_HOVER`` is set to the vehicle's
  nominal hover command (the motor command for ``m g / 4`` per rotor: about 0.47 on the paper's
  vehicle) unless ``hover_thrust`` is given, so the baseline is deterministic; the velocity
  integrator takes up the rest (payload, arm offsets).
* **Thrust model: the vehicle's ESC curve** (:func:`~pregme.controllers.base.motor_thrust_N`).
  Motor value ``o_i`` in [0, 1] -> rotor thrust ``T_max · o_i`` N on a vehicle without an ESC
  curve (the paper's: PX4's ``THR_MDL_FAC = 0`` assumption made exact), ``T_max (r + (1 − r) o_i)²``
  on one with (q940: Gazebo's 150..1000 rad/s ESC range, ``THR_MDL_FAC = 0`` as its airframe
  leaves it), then clipped to ``[thrust_min_N, thrust_max_N]``. ``Command.thrust_N``/``torque_B``
  are those of the clipped rotor thrusts.
* **Rate gains rescaled for this vehicle** (reference §5): PX4's defaults are tuned on an
  iris-class vehicle with control effectiveness ``b_ref`` = (130, 120, 40) rad/s² per unit
  normalised torque (roll and pitch from the reference; yaw derived here the same way from the
  SITL iris numbers: ``4 · 0.06 m · 9.23 N/unit / 0.055 kg m²`` ≈ 40). For this vehicle ``b`` is
  computed from the mixer scales, rotor positions, ``T_max``, ``yaw_moment_coeff_m`` and the base
  inertia (the only inertia a controller is given; the hanging arm adds more, which makes the
  rescaled loop somewhat slower than the reference's). P, I and D of each axis are multiplied by
  ``b_ref / b``; ``INT_LIM``, FF, the attitude gains, position/velocity gains, tilt and rate
  limits are kept (they are in physical or normalised-authority units).
* Always in flight (no take-off ramp or landing detector), no trajectory generator (FlightTasks):
  the scenario's reference (position, velocity and acceleration feed-forward, yaw) is the PX4
  trajectory setpoint; the yaw-rate feed-forward is 0.
* **Sensor validity** (in the core, ``cascade.hpp``). The motion capture is *stale* when
  ``SensorData.mocap_valid`` is False or its sample is older than ``max_position_age_s``
  (default 0.1 s, the simulated sensors' ``mocap_max_age_s``; age = ``t − mocap_stamp``). While
  stale the position loop does not run, as if EKF2 had declared its position invalid: the velocity
  integrator and D filter are frozen and the last thrust vector and attitude setpoint are held
  (the vehicle keeps its last attitude and collective; no velocity-damping fallback, because the
  velocity estimate without position aiding is dead reckoning that drifts). A dropped frame alone
  is not stale: within the age limit PX4's behaviour is kept (the loop runs on the held sample
  after 1.5 periods). When valid data returns the loop runs at once with the nominal step and the
  D filter restarted (no integrator or D kick). ``SensorData.imu_valid`` False: the motor values
  are held, no loop runs and no filter is fed; at the next valid sample the gyro filters go on
  from their state and the first derivative sample is 0 (no D kick from the gap).
  Status bits (``Command.log["status"]``): ``STATUS_POSITION_STALE`` (1 << 10) and
  ``STATUS_IMU_INVALID`` (1 << 11), the positions of the PreGME core's ``position_stale`` and
  ``attitude_stale``.

Options (keyword arguments of :func:`make_px4`): ``rate_hz``, ``att_rate_hz``, ``hover_thrust``,
``scale_rate_gains`` (bool, default True), ``max_position_age_s`` (s, in (0, 10]) and any PX4
parameter below by its PX4 name (its PX4 unit: degrees where PX4 uses degrees), e.g.
``MPC_XY_P=1.2``. Rate-loop gains given by name are the reference-vehicle values and are rescaled
like the defaults unless ``scale_rate_gains=False``.

Parameter space (:data:`PX4_SPACE`, for ``pregme tune --controller px4``): position P (xy, z),
velocity PID (xy and z: P, I, D), attitude P (roll and pitch tied, yaw), rate PID (roll and pitch
tied: P, I, D; yaw: P, I) and the D term's filter cut-off ``IMU_DGYRO_CUTOFF``; by PX4 name and
unit, bounds inside PX4's own ranges (:data:`PX4_PARAMS`), defaults v1.13's. Rate gains are in
the reference vehicle's units and rescaled as above. Limits (tilt, rates, velocities, thrust) stay
v1.13's: they are safety settings, not gains.
"""

from __future__ import annotations

import math

import numpy as np

from pregme.controllers.base import (Command, Reference, SensorData, hover_command, motor_thrust_N, rotor_count,
                                     motor_thrust_slope_N)
from pregme.vehicle import VehicleInfo, rotor_wrench_matrix
from pregme.controllers.space import Parameter, ParameterSpace
from pregme.errors import ConfigError

#: Control effectiveness of the reference vehicle, rad/s² per unit normalised torque (see above).
B_REF = np.array([130.0, 120.0, 40.3])

# PX4 parameter -> (v1.13 default, valid range, unit conversion to the core's SI value).
_DEG = math.pi / 180.0
PX4_PARAMS: dict[str, tuple[float, tuple[float, float], float]] = {
    "MPC_XY_P": (0.95, (0.0, 2.0), 1.0),
    "MPC_Z_P": (1.0, (0.0, 1.5), 1.0),
    "MPC_XY_VEL_P_ACC": (1.8, (1.2, 5.0), 1.0),
    "MPC_XY_VEL_I_ACC": (0.4, (0.0, 60.0), 1.0),
    "MPC_XY_VEL_D_ACC": (0.2, (0.1, 2.0), 1.0),
    "MPC_Z_VEL_P_ACC": (4.0, (2.0, 15.0), 1.0),
    "MPC_Z_VEL_I_ACC": (2.0, (0.2, 3.0), 1.0),
    "MPC_Z_VEL_D_ACC": (0.0, (0.0, 2.0), 1.0),
    "MPC_XY_VEL_MAX": (12.0, (0.0, 20.0), 1.0),
    "MPC_Z_VEL_MAX_UP": (3.0, (0.5, 8.0), 1.0),
    "MPC_Z_VEL_MAX_DN": (1.0, (0.5, 4.0), 1.0),
    "MPC_THR_MIN": (0.12, (0.05, 1.0), 1.0),
    "MPC_THR_MAX": (1.0, (0.0, 1.0), 1.0),
    "MPC_THR_XY_MARG": (0.3, (0.0, 0.5), 1.0),
    "MPC_TILTMAX_AIR": (45.0, (20.0, 89.0), _DEG),
    "MPC_VELD_LP": (5.0, (0.0, 10.0), 1.0),
    "MC_ROLL_P": (6.5, (0.0, 12.0), 1.0),
    "MC_PITCH_P": (6.5, (0.0, 12.0), 1.0),
    "MC_YAW_P": (2.8, (0.0, 5.0), 1.0),
    "MC_YAW_WEIGHT": (0.4, (0.0, 1.0), 1.0),
    "MC_ROLLRATE_MAX": (220.0, (0.0, 1800.0), _DEG),
    "MC_PITCHRATE_MAX": (220.0, (0.0, 1800.0), _DEG),
    "MC_YAWRATE_MAX": (200.0, (0.0, 1800.0), _DEG),
    "MC_ROLLRATE_P": (0.15, (0.01, 0.5), 1.0),
    "MC_ROLLRATE_I": (0.2, (0.0, 10.0), 1.0),
    "MC_ROLLRATE_D": (0.003, (0.0, 0.01), 1.0),
    "MC_ROLLRATE_FF": (0.0, (0.0, 10.0), 1.0),
    "MC_ROLLRATE_K": (1.0, (0.01, 5.0), 1.0),
    "MC_PITCHRATE_P": (0.15, (0.01, 0.6), 1.0),
    "MC_PITCHRATE_I": (0.2, (0.0, 10.0), 1.0),
    "MC_PITCHRATE_D": (0.003, (0.0, 0.01), 1.0),
    "MC_PITCHRATE_FF": (0.0, (0.0, 10.0), 1.0),
    "MC_PITCHRATE_K": (1.0, (0.01, 5.0), 1.0),
    "MC_YAWRATE_P": (0.2, (0.0, 0.6), 1.0),
    "MC_YAWRATE_I": (0.1, (0.0, 10.0), 1.0),
    "MC_YAWRATE_D": (0.0, (0.0, 0.01), 1.0),
    "MC_YAWRATE_FF": (0.0, (0.0, 10.0), 1.0),
    "MC_YAWRATE_K": (1.0, (0.0, 5.0), 1.0),
    "MC_RR_INT_LIM": (0.3, (0.0, 1.0), 1.0),
    "MC_PR_INT_LIM": (0.3, (0.0, 1.0), 1.0),
    "MC_YR_INT_LIM": (0.3, (0.0, 1.0), 1.0),
    "IMU_GYRO_CUTOFF": (40.0, (0.0, 1000.0), 1.0),
    "IMU_DGYRO_CUTOFF": (30.0, (0.0, 1000.0), 1.0),
}



def _px4_parameter(name: str, unit: str, low: float, high: float, what: str, *, targets=None,
                   scale: str = "log") -> Parameter:
    targets = targets or (name,)
    return Parameter(name, unit, low, high, scale, PX4_PARAMS[targets[0]][0], tuple((t, None) for t in targets),
                     what)


#: What ``pregme tune --controller px4`` searches (module docstring).
PX4_SPACE = ParameterSpace("px4", (
    _px4_parameter("MPC_XY_P", "1/s", 0.2, 2.0, "horizontal position P"),
    _px4_parameter("MPC_Z_P", "1/s", 0.2, 1.5, "vertical position P"),
    _px4_parameter("MPC_XY_VEL_P_ACC", "1/s", 1.2, 5.0, "horizontal velocity P (m/s² per m/s)"),
    _px4_parameter("MPC_XY_VEL_I_ACC", "1/s²", 0.05, 10.0, "horizontal velocity I"),
    _px4_parameter("MPC_XY_VEL_D_ACC", "1", 0.1, 2.0, "horizontal velocity D"),
    _px4_parameter("MPC_Z_VEL_P_ACC", "1/s", 2.0, 15.0, "vertical velocity P"),
    _px4_parameter("MPC_Z_VEL_I_ACC", "1/s²", 0.2, 3.0, "vertical velocity I"),
    _px4_parameter("MPC_Z_VEL_D_ACC", "1", 0.0, 2.0, "vertical velocity D (v1.13 default 0)", scale="linear"),
    _px4_parameter("MC_ROLLPITCH_P", "1/s", 1.0, 12.0, "roll and pitch attitude P (tied)",
                   targets=("MC_ROLL_P", "MC_PITCH_P")),
    _px4_parameter("MC_YAW_P", "1/s", 0.5, 5.0, "yaw attitude P"),
    _px4_parameter("MC_ROLLPITCHRATE_P", "1", 0.03, 0.5, "roll and pitch rate P (reference-vehicle units)",
                   targets=("MC_ROLLRATE_P", "MC_PITCHRATE_P")),
    _px4_parameter("MC_ROLLPITCHRATE_I", "1/s", 0.02, 2.0, "roll and pitch rate I",
                   targets=("MC_ROLLRATE_I", "MC_PITCHRATE_I")),
    _px4_parameter("MC_ROLLPITCHRATE_D", "s", 0.0003, 0.01, "roll and pitch rate D",
                   targets=("MC_ROLLRATE_D", "MC_PITCHRATE_D")),
    _px4_parameter("MC_YAWRATE_P", "1", 0.05, 0.6, "yaw rate P"),
    _px4_parameter("MC_YAWRATE_I", "1/s", 0.01, 1.0, "yaw rate I"),
    _px4_parameter("IMU_DGYRO_CUTOFF", "Hz", 5.0, 100.0, "low-pass cut-off of the rate loop's D term"),
), note="limits (tilt, rates, velocities, thrust) and feed-forwards stay v1.13's")

# Status bits in Command.log["status"].
STATUS_POSITION_INVALID = 1
STATUS_RATE_SATURATED = 2  # the mixer flagged a roll/pitch/yaw saturation (rate integrators held)
STATUS_POSITION_STALE = 1 << 10  # motion capture stale or invalid: position loop frozen, setpoints held
STATUS_IMU_INVALID = 1 << 11     # IMU invalid: motor values held


def _number(name: str, value, low: float, high: float, *, low_open: bool = False) -> float:
    """A finite float in [low, high] (or (low, high]), else a ConfigError naming it."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name}={value!r} must be a number in [{low:g}, {high:g}]") from None
    ok = math.isfinite(x) and (x > low if low_open else x >= low) and x <= high
    if not ok:
        bracket = "(" if low_open else "["
        raise ConfigError(f"{name}={value!r} must be in {bracket}{low:g}, {high:g}]")
    return x


def control_effectiveness(vehicle: VehicleInfo) -> np.ndarray:
    """Angular acceleration per unit normalised roll, pitch, yaw command, rad/s², shape (3,).

    The mixer's scales (``_core.px4_mixer_scales``: PX4's quad_x table on a quad X, the control
    allocator's normalised pseudo-inverse on other layouts) map a unit command to motor changes,
    which change the rotor thrust by the ESC curve's slope at the hover command (``T_max`` on a
    linear curve); the torque of rotor i is ``r_i × (0, 0, -f_i) + spin_i κ f_i e3`` (FRD).
    """
    from pregme import _core

    r = np.asarray(vehicle.rotor_pos_B, dtype=float)
    spin = np.asarray(vehicle.rotor_spin, dtype=float)
    n = rotor_count(vehicle)
    mix = np.asarray(_core.px4_mixer_scales(r, spin))
    scales = {"roll": mix[0], "pitch": mix[1], "yaw": mix[2]}
    inertia = np.asarray(vehicle.inertia_base_B, dtype=float)
    slope = float(motor_thrust_slope_N(hover_command(vehicle, use_weight=False), vehicle))
    b = np.empty(3)
    for k, axis in enumerate(("roll", "pitch", "yaw")):
        f = slope * scales[axis]
        torque = np.cross(r, np.column_stack([np.zeros(n), np.zeros(n), -f])).sum(axis=0)
        torque[2] += float(np.sum(spin * vehicle.yaw_moment_coeff_m * f))
        b[k] = float(np.linalg.solve(inertia, torque)[k])
    return b


def px4_cascade_params(vehicle: VehicleInfo, *, rate_hz: float = 1000.0, att_rate_hz: float = 250.0,
                       hover_thrust: float | None = None, scale_rate_gains: bool = True,
                       max_position_age_s: float = 0.1, **px4_params) -> "object":
    """The core's ``Px4CascadeParams`` for ``vehicle`` (see the module docstring)."""
    from pregme import _core

    unknown = sorted(set(px4_params) - set(PX4_PARAMS))
    if unknown:
        raise ConfigError(f"px4 option {unknown[0]!r} is not known; valid: rate_hz, att_rate_hz, "
                          f"hover_thrust, scale_rate_gains, max_position_age_s, {', '.join(sorted(PX4_PARAMS))}")
    rotor_count(vehicle)
    v = {}
    for name, (default, (low, high), unit) in PX4_PARAMS.items():
        v[name] = _number(name, px4_params.get(name, default), low, high) * unit
    rate_hz = _number("rate_hz", rate_hz, 50.0, 8000.0)
    att_rate_hz = _number("att_rate_hz", att_rate_hz, 10.0, rate_hz)
    if hover_thrust is None:
        hover_thrust = hover_command(vehicle, use_weight=False)
        if not 0.1 <= hover_thrust <= 0.9:
            raise ConfigError(f"hover command {hover_thrust:.3f} (m g / N per rotor) of this vehicle is outside "
                              "PX4's MPC_THR_HOVER range [0.1, 0.9]")
    hover_thrust = _number("hover_thrust", hover_thrust, 0.1, 0.9)

    p = _core.Px4CascadeParams()
    p.rotor_pos = np.asarray(vehicle.rotor_pos_B, dtype=float)
    p.rotor_spin = np.asarray(vehicle.rotor_spin, dtype=float)
    pos = p.position
    pos.pos_p = np.array([v["MPC_XY_P"], v["MPC_XY_P"], v["MPC_Z_P"]])
    pos.vel_p = np.array([v["MPC_XY_VEL_P_ACC"], v["MPC_XY_VEL_P_ACC"], v["MPC_Z_VEL_P_ACC"]])
    pos.vel_i = np.array([v["MPC_XY_VEL_I_ACC"], v["MPC_XY_VEL_I_ACC"], v["MPC_Z_VEL_I_ACC"]])
    pos.vel_d = np.array([v["MPC_XY_VEL_D_ACC"], v["MPC_XY_VEL_D_ACC"], v["MPC_Z_VEL_D_ACC"]])
    pos.vel_max_xy = v["MPC_XY_VEL_MAX"]
    pos.vel_max_up = v["MPC_Z_VEL_MAX_UP"]
    pos.vel_max_down = v["MPC_Z_VEL_MAX_DN"]
    pos.thr_min = v["MPC_THR_MIN"]
    pos.thr_max = v["MPC_THR_MAX"]
    pos.thr_xy_margin = v["MPC_THR_XY_MARG"]
    pos.tilt_max = v["MPC_TILTMAX_AIR"]
    pos.hover_thrust = hover_thrust
    p.position = pos

    att = p.attitude
    att.gain = np.array([v["MC_ROLL_P"], v["MC_PITCH_P"], v["MC_YAW_P"]])
    att.yaw_weight = v["MC_YAW_WEIGHT"]
    att.rate_max = np.array([v["MC_ROLLRATE_MAX"], v["MC_PITCHRATE_MAX"], v["MC_YAWRATE_MAX"]])
    p.attitude = att

    scale = B_REF / control_effectiveness(vehicle) if scale_rate_gains else np.ones(3)
    if not np.all(np.isfinite(scale) & (scale > 0)):
        raise ConfigError(f"vehicle: control effectiveness {control_effectiveness(vehicle)} rad/s² per unit "
                          "must be positive on every axis to rescale the rate gains")
    axes = ("ROLL", "PITCH", "YAW")
    k = np.array([v[f"MC_{a}RATE_K"] for a in axes])
    rate = p.rate
    rate.p = k * np.array([v[f"MC_{a}RATE_P"] for a in axes]) * scale
    rate.i = k * np.array([v[f"MC_{a}RATE_I"] for a in axes]) * scale
    rate.d = k * np.array([v[f"MC_{a}RATE_D"] for a in axes]) * scale
    rate.ff = np.array([v[f"MC_{a}RATE_FF"] for a in axes])
    rate.int_lim = np.array([v["MC_RR_INT_LIM"], v["MC_PR_INT_LIM"], v["MC_YR_INT_LIM"]])
    p.rate = rate

    p.rate_loop_hz = rate_hz
    p.att_rate_hz = att_rate_hz
    p.pos_rate_hz = 100.0
    p.gyro_cutoff_hz = v["IMU_GYRO_CUTOFF"]
    p.dgyro_cutoff_hz = v["IMU_DGYRO_CUTOFF"]
    p.vel_deriv_cutoff_hz = v["MPC_VELD_LP"]
    p.max_position_age = _number("max_position_age_s", max_position_age_s, 0.0, 10.0, low_open=True)
    return p


class Px4Controller:
    """The PX4 v1.13 cascade as a :class:`~pregme.controllers.base.Controller`.

    Parameters
    ----------
    vehicle : VehicleInfo
    params : pregme._core.Px4CascadeParams
        From :func:`px4_cascade_params`.
    """

    name = "px4"

    def __init__(self, vehicle: VehicleInfo, params):
        from pregme import _core

        self.rate_hz = float(params.rate_loop_hz)
        self.params = params
        self._core = _core.Px4Cascade(params)
        if not self._core.layout_ok:
            raise ConfigError(f"vehicle rotors (N = {self._core.rotors}): the rotor layout cannot produce roll, "
                              "pitch, yaw and thrust independently (PX4's mixer, rank A < 4)")
        self._vehicle = vehicle
        self._tmax = float(vehicle.thrust_max_N)
        self._tmin = float(vehicle.thrust_min_N)
        self._wrench = rotor_wrench_matrix(vehicle)  # rotor thrusts -> (torque FRD, collective)
        n = vehicle.n_rotors
        self._last = np.full(n, vehicle.mass_total_kg * vehicle.gravity_mps2 / n)

    def reset(self, sensors: SensorData, ref: Reference) -> None:
        self._core.reset(np.asarray(sensors.p_W, float), np.asarray(sensors.v_W, float),
                         np.asarray(sensors.q_WB, float), np.asarray(sensors.omega_B, float))

    def update(self, sensors: SensorData, ref: Reference, dt: float) -> Command:
        motors = self._core.update(
            np.asarray(sensors.p_W, float), np.asarray(sensors.v_W, float), np.asarray(sensors.q_WB, float),
            np.asarray(sensors.omega_B, float), bool(sensors.mocap_new and sensors.mocap_valid),
            np.asarray(ref.p_W, float), np.asarray(ref.v_W, float), np.asarray(ref.a_W, float),
            float(ref.yaw), 0.0, float(dt), position_valid=bool(sensors.mocap_valid),
            position_age=sensors.mocap_age(), imu_valid=bool(sensors.imu_valid))
        f = np.clip(motor_thrust_N(motors, self._vehicle), self._tmin, self._tmax)
        if not math.isfinite(sum(f.tolist())):  # cannot happen (the core sanitises); never pass a NaN on
            f = self._last
        self._last = f
        w = self._wrench @ f
        position_invalid, rate_saturated, position_stale, imu_invalid = self._core.status_flags()
        flags = ((STATUS_POSITION_INVALID if position_invalid else 0) | (STATUS_RATE_SATURATED if rate_saturated else 0)
                 | (STATUS_POSITION_STALE if position_stale else 0) | (STATUS_IMU_INVALID if imu_invalid else 0))
        return Command(rotor_thrust_N=f, thrust_N=float(w[3]), torque_B=w[:3].copy(), log={"status": flags})


def make_px4(vehicle: VehicleInfo, **options) -> Px4Controller:
    """Baseline I, the PX4 v1.13 cascade for ``vehicle`` (options: see the module docstring)."""
    return Px4Controller(vehicle, px4_cascade_params(vehicle, **options))

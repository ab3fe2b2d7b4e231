"""pregme-flight: PreGME as the public PX4 implementation flies it (C++ core ``pregme._core.FlightController``).

What runs is specified in ``cpp/include/pregme/flight/controller.hpp`` (from
``reference/pregme-public-flight-code.md``): a two-stage cascade ESO on the measured position, a
single-stage rate ESO, the clamped gain function, the weighted preset trajectory with its restart
rule, the protected injection, the one-step-delayed estimates, PX4's hover-thrust mapping with tilt
and thrust limits, the torque normalised by ``tau_coe``, the centre-of-mass feedforwards from the
measured joint angles, and PX4's quad-X mixer. The attitude loop runs on every call (``rate_hz``,
default 250 Hz: the Gazebo IMU rate the module ran at), the position loop on each new motion-capture
sample (100 Hz).

Presets (:data:`PRESETS`)
-------------------------
``"v1.13-port"`` (default; registry ``pregme-flight``): the PX4 v1.13 port's parameter dump — preset
    trajectory on (k = 1), no injection protection, no quaternion sign flip, no CoM terms, observers
    gated to heights above 1 m (p_z < -1 m), no slew limit on the vertical thrust (none recorded).
``"latest"`` (registry ``pregme-flight-latest``): the module's newest defaults (the parameter file
    compiled in at the repository's HEAD, ``*_params_gazebo.yaml``) — preset off (k = 0), protected
    injection, sign flip, CoM terms on, no height gate, vertical thrust slewed at most 10/s in flight
    (``thrust_z_slew``, normalised thrust per second).

Choices made here (not in the flight code), stated once:

* **Hover thrust.** The module follows PX4's hover-thrust estimate (``UHTE = 1``); here it is the
  vehicle's hover command (the motor command for ``W / 4`` per rotor, with its weight ``W``:
  ``VehicleInfo.weight_N``, else ``m g``), the value a converged estimator reports, unless
  ``hover_thrust`` is given (``"preset"`` takes the preset's ``THR_HOVER``).
* **Thrust model: the vehicle's ESC curve** (as ``px4``): the mixer's motor outputs ``o`` become
  rotor thrust by :func:`~pregme.controllers.base.motor_thrust_N` (``T_max · o`` on the paper's
  vehicle; ``T_max (0.15 + 0.85 o)²`` on q940, Gazebo's ESC range). A unit normalised roll torque
  is then ``4 · 0.707 · s_h · r_y`` N·m on a square X, with ``s_h`` the curve's slope at hover:
  ``tau_coe`` is meant to be that number (:func:`unit_torque_Nm`).
* **Inertia** is the preset's static ``I`` (``inertia="vehicle"``: the vehicle's base inertia).
* **CoM model**: the arm's kinematics from ``VehicleInfo.arm`` (the Ti5 chain of the simulated
  vehicle), not the flight code's gamma-arm table; ``p_C`` is 0 when the vehicle has no arm model.
* **ψ̇_d** is the backward difference of the reference yaw over position ticks.
* ``Reference.new_manoeuvre`` is not used: the preset trajectories restart by the flight code's own
  rule (a setpoint step of at least ``eps`` within one cycle); ``Reference.a_W`` only with
  ``accel_feedforward=True`` (an ablation; the code ignores it).
* Always airborne: no take-off ramp, landing detector or spool-up.
* **Sensor validity** (not in the flight code, which has no such input; in the core,
  ``flight/controller.hpp``). The motion capture is *stale* when ``SensorData.mocap_valid`` is
  False or its sample is older than ``max_position_age_s`` (default 0.1 s, the simulated sensors'
  ``mocap_max_age_s``; age = ``t − mocap_stamp``): no position cycle runs (it runs on new samples
  only anyway), the cascade ESO and the position preset are frozen, R_d and the thrust are held;
  at the first valid sample the ESO is re-based (ξ1 moved by the position change over the outage,
  so v̂ and Δ̂ do not jump) and the cycle takes the last normal step. ``SensorData.imu_valid``
  False: the previous command is held and nothing runs (both observers and presets frozen); the
  rate ESO is re-based at the next valid sample. Status bits: ``STATUS_POSITION_STALE`` (1 << 10),
  ``STATUS_IMU_INVALID`` (1 << 11), the positions of the PreGME core's ``position_stale`` and
  ``attitude_stale``.

Options (keyword arguments of the factories): ``preset``, ``rate_hz``, ``hover_thrust``,
``inertia``, ``max_position_age_s`` (s, in (0, 10]), and any name in :data:`OPTION_NAMES` to
override one preset value (e.g. ``com_feedforward=False``, ``k_p=0.0``, ``L2=[0.1, 0.1, 0.1]``);
``tau_coe="vehicle"`` takes the vehicle's own unit torque (:func:`unit_torque_Nm`) instead of the
preset's constant.

Parameter space (:data:`FLIGHT_SPACE`, for ``pregme tune --controller pregme-flight``): over the
v1.13 port's preset, the position loop's gains (Λ_p, K_p: horizontal and vertical), its cascade
ESO's gains L1, L2 and ε, the attitude loop's gains (Λ_q, K_q: roll and pitch tied, yaw), its rate
ESO's gain L_w and ε. Defaults: the preset's (``L2`` is 0.008 on x and 0.01 on y and z, so it
has two parameters). The preset trajectory, gain-function constants, thrust mapping, ``tau_coe``
and the flags stay the preset's.
"""

from __future__ import annotations

import math
from copy import deepcopy

import numpy as np

from pregme.controllers.base import (Command, Reference, SensorData, arm_joint_count, hover_command,
                                     motor_thrust_N, motor_thrust_slope_N, rotor_count)
from pregme.vehicle import VehicleInfo, rotor_wrench_matrix
from pregme.controllers.space import Parameter, ParameterSpace
from pregme.errors import ConfigError

_DEG = math.pi / 180.0

#: Preset values; vectors are (x, y, z) or (roll, pitch, yaw). Units: SI, angles in rad.
PRESETS: dict[str, dict] = {
    "v1.13-port": {
        "Lambda_p": [2.0, 2.0, 3.0], "K_p": [3.0, 3.0, 6.0],
        "L1": [0.01, 0.01, 0.01], "L2": [0.008, 0.01, 0.01], "eps_p": 1.0, "c1": 0.3, "c2": 0.5,
        "l_p": 1.0, "w_p": 0.1, "eps_preset_p": 0.05, "k_p": 1.0,
        "injection_protection": False,
        "thr_hover": 0.65, "thr_min": 0.12, "thr_max": 1.0, "tilt_max": 45.0 * _DEG,
        "I": [0.21, 0.21, 0.40], "Lambda_q": [23.0, 23.0, 20.0], "K_q": [18.0, 18.0, 14.0],
        "L_w": [0.2, 0.2, 0.5], "eps_w": 1.0,
        "l_q": 1.0, "w_q": 0.1, "eps_preset_q": 0.05, "k_q": 1.0,
        "tau_coe": 38.0, "rate_max": [220.0 * _DEG, 220.0 * _DEG, 200.0 * _DEG],
        "flip_quaternion": False, "com_feedforward": False, "eso_height_gate": True,
        "eso_compensation": True, "accel_feedforward": False, "thrust_z_slew": 0.0,
    },
    "latest": {
        "Lambda_p": [1.6, 2.2, 2.4], "K_p": [1.8, 2.4, 1.6],
        "L1": [0.01, 0.01, 0.01], "L2": [0.008, 0.01, 0.01], "eps_p": 1.0, "c1": 0.3, "c2": 0.5,
        "l_p": 1.0, "w_p": 0.1, "eps_preset_p": 0.05, "k_p": 0.0,
        "injection_protection": True,
        "thr_hover": 0.65, "thr_min": 0.4, "thr_max": 0.95, "tilt_max": 45.0 * _DEG,
        "I": [0.35, 0.61, 0.34], "Lambda_q": [14.0, 16.0, 22.0], "K_q": [16.0, 18.0, 20.0],
        "L_w": [0.1, 0.18, 0.05], "eps_w": 1.0,
        "l_q": 1.0, "w_q": 0.1, "eps_preset_q": 0.05, "k_q": 0.0,
        "tau_coe": 45.0, "rate_max": [220.0 * _DEG, 220.0 * _DEG, 40.0 * _DEG],
        "flip_quaternion": True, "com_feedforward": True, "eso_height_gate": False,
        "eso_compensation": True, "accel_feedforward": False, "thrust_z_slew": 10.0,
    },
}
OPTION_NAMES = tuple(PRESETS["v1.13-port"])
_BOOLS = {"injection_protection", "flip_quaternion", "com_feedforward", "eso_height_gate", "eso_compensation",
          "accel_feedforward"}
_NONNEG = {"L1", "L2", "L_w", "c2", "thr_min", "thrust_z_slew"}



def _flight_parameter(name: str, option: str, axes, unit: str, low: float, high: float, what: str) -> Parameter:
    value = PRESETS["v1.13-port"][option]
    default = float(value if axes is None else value[axes[0]])
    return Parameter(name, unit, low, high, "log", default, ((option, axes),), what)


#: What ``pregme tune --controller pregme-flight`` searches (module docstring).
FLIGHT_SPACE = ParameterSpace("pregme-flight", (
    _flight_parameter("Lambda_p_xy", "Lambda_p", (0, 1), "1/s", 0.3, 10.0, "horizontal sliding-surface gain"),
    _flight_parameter("Lambda_p_z", "Lambda_p", (2,), "1/s", 0.3, 10.0, "vertical sliding-surface gain"),
    _flight_parameter("K_p_xy", "K_p", (0, 1), "1/s", 0.3, 15.0, "horizontal position gain"),
    _flight_parameter("K_p_z", "K_p", (2,), "1/s", 0.5, 20.0, "vertical position gain"),
    _flight_parameter("L1", "L1", (0, 1, 2), "1", 0.001, 1.0, "cascade ESO, first-stage gain"),
    _flight_parameter("L2_x", "L2", (0,), "1", 0.001, 1.0, "cascade ESO, second-stage gain, x"),
    _flight_parameter("L2_yz", "L2", (1, 2), "1", 0.001, 1.0, "cascade ESO, second-stage gain, y and z"),
    _flight_parameter("eps_p", "eps_p", None, "1", 0.05, 2.0, "cascade ESO ε"),
    _flight_parameter("Lambda_q_xy", "Lambda_q", (0, 1), "1/s", 3.0, 60.0, "roll/pitch sliding-surface gain"),
    _flight_parameter("Lambda_q_z", "Lambda_q", (2,), "1/s", 3.0, 60.0, "yaw sliding-surface gain"),
    _flight_parameter("K_q_xy", "K_q", (0, 1), "1/s", 3.0, 60.0, "roll/pitch attitude gain"),
    _flight_parameter("K_q_z", "K_q", (2,), "1/s", 3.0, 60.0, "yaw attitude gain"),
    _flight_parameter("L_w_xy", "L_w", (0, 1), "1", 0.01, 5.0, "rate ESO gain, roll and pitch"),
    _flight_parameter("L_w_z", "L_w", (2,), "1", 0.01, 5.0, "rate ESO gain, yaw"),
    _flight_parameter("eps_w", "eps_w", None, "1", 0.05, 2.0, "rate ESO ε"),
), fixed={"preset": "v1.13-port"}, note="over the v1.13 port's preset; the rest stays the preset's")

# Status bits in Command.log["status"] (the core's flags).
STATUS_INVALID_INPUT = 1
STATUS_NOT_RESET = 2
STATUS_SMALL_Q0 = 4
STATUS_ESO_GATED = 8
STATUS_TORQUE_CLIPPED = 16
STATUS_MIXER_SATURATED = 32
STATUS_POSITION_STALE = 1 << 10  # motion capture stale or invalid: position cycle frozen, R_d and thrust held
STATUS_IMU_INVALID = 1 << 11     # IMU invalid: command held, nothing runs


def _checked(name: str, value) -> object:
    """One option, validated: a ConfigError names it, its value and the valid range."""
    if name in _BOOLS:
        if not isinstance(value, (bool, np.bool_)):
            raise ConfigError(f"{name}={value!r} must be true or false")
        return bool(value)
    low_ok = (lambda x: x >= 0.0) if name in _NONNEG or name in ("k_p", "k_q") else (lambda x: x > 0.0)
    rng = "[0, inf)" if name in _NONNEG or name in ("k_p", "k_q") else "(0, inf)"
    vector = isinstance(PRESETS["v1.13-port"][name], list)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{name}={value!r} must be {'3 numbers' if vector else 'a number'} in {rng}") from None
    if vector and arr.shape == ():
        arr = np.full(3, float(arr))
    if arr.shape != ((3,) if vector else ()):
        raise ConfigError(f"{name}={value!r} must be {'3 numbers' if vector else 'a number'} in {rng}")
    if not (np.all(np.isfinite(arr)) and np.all([low_ok(x) for x in np.atleast_1d(arr)])):
        raise ConfigError(f"{name}={value!r} must be in {rng}")
    if name in ("thr_hover", "thr_min", "thr_max") and not float(arr) <= 1.0:
        raise ConfigError(f"{name}={value!r} must be in [0, 1]")
    if name == "tilt_max" and not float(arr) < math.pi / 2:
        raise ConfigError(f"tilt_max={value!r} rad must be in (0, pi/2)")
    return arr.tolist() if vector else float(arr)


def unit_torque_Nm(vehicle: VehicleInfo) -> float:
    """Roll torque of a unit normalised roll command through PX4's mixer scales about hover,
    N·m (the ESC curve linearised at the hover command): what ``tau_coe`` should be for this vehicle
    (37.2 N·m on the paper's vehicle, 28.1 N·m on q940). The scales: PX4's quad-X table on a quad X,
    the control allocator's on other layouts (``_core.px4_mixer_scales``)."""
    from pregme import _core

    rotor_count(vehicle)
    r = np.asarray(vehicle.rotor_pos_B, dtype=float)
    roll_scale = np.asarray(_core.px4_mixer_scales(r, np.asarray(vehicle.rotor_spin, dtype=float)))[0]
    f = float(motor_thrust_slope_N(hover_command(vehicle), vehicle)) * roll_scale
    return float(abs(np.sum(-r[:, 1] * f)))


def arm_model(vehicle: VehicleInfo):
    """The core's ``ArmModel`` from ``vehicle.arm`` (``None`` if the vehicle has no arm model)."""
    from pregme import _core

    arm = vehicle.arm
    if arm is None:
        return None
    if len(arm.links) > 8:
        raise ConfigError(f"vehicle.arm has {len(arm.links)} links; pregme-flight's arm model holds at most 8")
    a = _core.ArmModel()
    a.n_joints = len(arm.links)
    a.mount_pos_B = np.asarray(arm.mount_pos_B, float)
    a.mount_R_B = np.asarray(arm.mount_R_B, float)
    a.base_mass = float(arm.base_mass_kg)
    a.base_com = np.asarray(arm.base_com, float)
    for j, link in enumerate(arm.links):
        a.set_link(j, np.asarray(link.origin_pos, float), np.asarray(link.origin_R, float),
                   np.asarray(link.axis, float), float(link.mass_kg), np.asarray(link.com, float))
    a.tool_mass = float(arm.tool_mass_kg)
    a.tool_com = np.asarray(arm.tool_com, float)
    a.total_mass = float(vehicle.mass_total_kg)
    return a


def flight_params(vehicle: VehicleInfo, *, preset: str = "v1.13-port", hover_thrust=None,
                  inertia: str = "preset", max_position_age_s: float = 0.1, **overrides):
    """The core's ``FlightParams`` for ``vehicle`` from a preset and overrides (see the module docstring)."""
    from pregme import _core

    if preset not in PRESETS:
        raise ConfigError(f"preset={preset!r} is not known; valid: {sorted(PRESETS)}")
    unknown = sorted(set(overrides) - set(OPTION_NAMES))
    if unknown:
        raise ConfigError(f"unknown pregme-flight option(s) {unknown}; valid: rate_hz, preset, hover_thrust, "
                          f"inertia, max_position_age_s, {', '.join(OPTION_NAMES)}")
    v = deepcopy(PRESETS[preset])
    tau_coe_vehicle = overrides.get("tau_coe") == "vehicle"
    if tau_coe_vehicle:
        overrides = {k: x for k, x in overrides.items() if k != "tau_coe"}
    v.update({k: _checked(k, x) for k, x in overrides.items()})
    if tau_coe_vehicle:
        v["tau_coe"] = unit_torque_Nm(vehicle)
    if not v["thr_max"] > v["thr_min"]:
        raise ConfigError(f"thr_max={v['thr_max']!r} must exceed thr_min={v['thr_min']!r}")
    tmax = float(vehicle.thrust_max_N)
    if hover_thrust is None:
        hover = hover_command(vehicle)
    elif hover_thrust == "preset":
        hover = v["thr_hover"]
    else:
        hover = _checked("thr_hover", hover_thrust)
    if not 0.0 < hover < 1.0:
        raise ConfigError(f"hover_thrust={hover!r} (normalised) must be in (0, 1): the vehicle cannot hover")
    if inertia not in ("preset", "vehicle"):
        raise ConfigError(f"inertia={inertia!r} must be 'preset' or 'vehicle'")

    rotor_count(vehicle)
    p = _core.FlightParams()
    p.rotor_pos = np.asarray(vehicle.rotor_pos_B, dtype=float)
    p.rotor_spin = np.asarray(vehicle.rotor_spin, dtype=float)
    p.Lambda_p, p.K_p, p.L1, p.L2 = (np.array(v[k]) for k in ("Lambda_p", "K_p", "L1", "L2"))
    shape_p = _core.FlightEsoShape()
    shape_p.c1, shape_p.c2, shape_p.eps = v["c1"], v["c2"], v["eps_p"]
    p.eso_p = shape_p
    shape_w = _core.FlightEsoShape()
    shape_w.c1, shape_w.c2, shape_w.eps = v["c1"], v["c2"], v["eps_w"]
    p.eso_w = shape_w
    for loop, div, all_axes in (("p", 2.0, False), ("q", 0.1, True)):
        wp = _core.WeightedPresetParams()
        wp.l = np.full(3, v[f"l_{loop}"])
        wp.w, wp.eps, wp.k = v[f"w_{loop}"], v[f"eps_preset_{loop}"], v[f"k_{loop}"]
        wp.c_div, wp.restart_all_axes = div, all_axes
        setattr(p, f"preset_{loop}", wp)
    p.injection_protection = v["injection_protection"]
    th = _core.ThrustParams()
    th.hover, th.thr_min, th.thr_max, th.tilt_max = hover, v["thr_min"], v["thr_max"], v["tilt_max"]
    p.thrust = th
    p.inertia = (np.diag(v["I"]) if inertia == "preset"
                 else np.asarray(vehicle.inertia_base_B, dtype=float))
    p.Lambda_q, p.K_q, p.L_w = (np.array(v[k]) for k in ("Lambda_q", "K_q", "L_w"))
    p.tau_coe = v["tau_coe"]
    p.rate_max = np.array(v["rate_max"])
    p.flip_quaternion = v["flip_quaternion"]
    arm = arm_model(vehicle)
    p.com_feedforward = v["com_feedforward"] and arm is not None
    if arm is not None:
        p.arm = arm
    p.eso_height_gate = v["eso_height_gate"]
    p.eso_compensation = v["eso_compensation"]
    p.accel_feedforward = v["accel_feedforward"]
    p.thrust_max_N = tmax
    p.thrust_z_slew = v["thrust_z_slew"]
    age = max_position_age_s
    if isinstance(age, bool) or not isinstance(age, (int, float)) or not (math.isfinite(age) and 0.0 < age <= 10.0):
        raise ConfigError(f"max_position_age_s={age!r} must be in (0, 10] s")
    p.max_position_age = float(age)
    if not p.valid():
        raise ConfigError(f"pregme-flight parameters rejected by the core: {v}")
    return p


class FlightAdapter:
    """pregme-flight as a :class:`~pregme.controllers.base.Controller`.

    Parameters
    ----------
    vehicle : VehicleInfo
    params : pregme._core.FlightParams
        From :func:`flight_params`.
    name : str
        Registry name, for results.
    rate_hz : float
        Attitude-loop rate, Hz, in (0, 2000].
    """

    def __init__(self, vehicle: VehicleInfo, params, *, name: str, rate_hz: float = 250.0):
        from pregme import _core

        if not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz) and 0.0 < rate_hz <= 2000.0):
            raise ConfigError(f"rate_hz={rate_hz!r} must be in (0, 2000] Hz")
        self.name = name
        self.rate_hz = float(rate_hz)
        self.params = params
        self._core = _core.FlightController()
        if not self._core.configure(params):
            if not self._core.layout_ok():
                raise ConfigError(f"vehicle rotors (N = {self._core.rotors}): the rotor layout cannot produce roll, "
                                  "pitch, yaw and thrust independently (PX4's mixer, rank A < 4)")
            raise ConfigError("pregme-flight parameters are invalid")
        self._vehicle = vehicle
        self._tmin = float(vehicle.thrust_min_N)
        self._tmax = float(vehicle.thrust_max_N)
        self._wrench = rotor_wrench_matrix(vehicle)  # rotor thrusts -> (torque FRD, collective)
        n = vehicle.n_rotors
        self._last = np.full(n, vehicle.mass_total_kg * vehicle.gravity_mps2 / n)
        self._yaw_prev = 0.0
        self._yaw_rate = 0.0
        self._t_pos = 0.0
        # k: the arm model's joints (what the core reads), else the vehicle's joint count
        k = len(vehicle.arm.links) if vehicle.arm is not None else arm_joint_count(vehicle)
        self._joints_last = np.zeros(k)

    def _joints(self, s: SensorData) -> np.ndarray:
        """Measured joint angles; a missing or non-finite sample keeps the last good one (p_C must
        not invalidate the whole command)."""
        q = np.asarray(s.joint_pos, dtype=float)
        if q.shape == self._joints_last.shape and np.all(np.isfinite(q)):
            self._joints_last = q
        return self._joints_last

    def reset(self, sensors: SensorData, ref: Reference) -> None:
        self._yaw_prev = float(ref.yaw) if math.isfinite(float(ref.yaw)) else 0.0
        self._yaw_rate = 0.0
        self._t_pos = 0.0
        self._joints_last = np.zeros(self._joints_last.shape)
        self._core.reset(np.asarray(sensors.p_W, float), np.asarray(sensors.v_W, float),
                         np.asarray(sensors.q_WB, float), np.asarray(sensors.omega_B, float),
                         self._joints(sensors), np.asarray(ref.p_W, float), np.asarray(ref.v_W, float),
                         np.asarray(ref.a_W, float), float(ref.yaw), 0.0)

    def update(self, sensors: SensorData, ref: Reference, dt: float) -> Command:
        tick = bool(sensors.mocap_new and sensors.mocap_valid)
        if isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0.0:
            self._t_pos += dt
        if tick:
            yaw = float(ref.yaw)
            step = yaw - self._yaw_prev  # finite yaws can still differ by more than a float holds
            if math.isfinite(step) and self._t_pos > 0.0:
                rate = math.remainder(step, 2.0 * math.pi) / self._t_pos
                self._yaw_rate = rate if math.isfinite(rate) else 0.0
                self._yaw_prev = yaw
            else:
                self._yaw_rate = 0.0
                if math.isfinite(yaw):
                    self._yaw_prev = yaw
            self._t_pos = 0.0
        _rotor_linear, motor, torque_n, thrust_n, flags = self._core.update(
            np.asarray(sensors.p_W, float), np.asarray(sensors.v_W, float), np.asarray(sensors.q_WB, float),
            np.asarray(sensors.omega_B, float), self._joints(sensors), np.asarray(ref.p_W, float),
            np.asarray(ref.v_W, float), np.asarray(ref.a_W, float), float(ref.yaw), self._yaw_rate,
            float(dt), tick, position_valid=bool(sensors.mocap_valid), position_age=sensors.mocap_age(),
            imu_valid=bool(sensors.imu_valid))
        f = np.clip(motor_thrust_N(motor, self._vehicle), self._tmin, self._tmax)
        if not np.all(np.isfinite(f)):  # cannot happen (the core holds its command); never pass a NaN on
            f = self._last
        self._last = f
        w = self._wrench @ f
        d = self._core.log_values()  # one array: cheaper than the diagnostics dict every tick
        log = {"delta_hat_v": d[0:3], "delta_hat_w": d[3:6], "delta_inj_v": d[6:9], "beta_p": d[9:12],
               "beta_q": d[12:15], "q_err_v": d[15:18], "com_offset_B": d[18:21], "status": int(flags)}
        return Command(rotor_thrust_N=f, thrust_N=float(w[3]), torque_B=w[:3].copy(), log=log)


def _make(vehicle: VehicleInfo, name: str, options: dict) -> FlightAdapter:
    options = dict(options)
    rate_hz = options.pop("rate_hz", 250.0)
    return FlightAdapter(vehicle, flight_params(vehicle, **options), name=name, rate_hz=rate_hz)


def make_flight(vehicle: VehicleInfo, **options) -> FlightAdapter:
    """pregme-flight with the v1.13 port's parameters (``preset="v1.13-port"``)."""
    options.setdefault("preset", "v1.13-port")
    return _make(vehicle, "pregme-flight", options)


def make_flight_latest(vehicle: VehicleInfo, **options) -> FlightAdapter:
    """pregme-flight with the module's newest defaults (``preset="latest"``: preset trajectory off)."""
    options.setdefault("preset", "latest")
    return _make(vehicle, "pregme-flight-latest", options)

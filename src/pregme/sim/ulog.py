"""A trial as a PX4 ULog file (``pregme run … --ulog F.ulg``), for Flight Review, PlotJuggler, pyulog.

The writer is our own, from the ULog format (file header, flag bits, formats, information,
parameters, subscriptions, data): pyulog's ``write_ulog`` only re-writes a log it has parsed (it
serialises its own private parse state) and has no API to build one; ``tests/test_ulog.py`` reads
what we write back with pyulog.

What a trial's log holds (all at the trial's recording rate, ``series["t"]``; timestamps are
``round(t · 1e6)`` µs since the start of the flight):

PX4 topics, PX4's field names and units (NED, FRD, quaternions w, x, y, z as PX4's, SI):

* ``vehicle_local_position`` — the onboard estimate: ``x, y, z`` the newest motion-capture position
  (``p_meas``), ``vx, vy, vz`` the velocity estimate (``v_est``), ``heading`` (yaw of the true
  attitude), the ``*_valid`` flags from the motion capture's health.
* ``vehicle_attitude`` and ``vehicle_angular_velocity`` (``xyz``) — the vehicle's attitude and body
  rate as simulated (the controller saw them through the IMU model's noise).
* ``vehicle_local_position_groundtruth``, ``vehicle_attitude_groundtruth`` — the truth, as PX4's SITL
  logs it.
* ``trajectory_setpoint`` (v1.14 layout) — ``position``, ``velocity``, ``acceleration`` of the
  reference; ``jerk``, ``yaw``, ``yawspeed`` NaN (not in the recorded series).
* ``vehicle_attitude_setpoint`` — ``q_d`` (PreGME-family controllers only: rebuilt from the measured
  attitude and the logged attitude error, ``q_d = q ⊗ q_err⁻¹``), ``thrust_body = (0, 0, −T/(N T_max))``.
* ``vehicle_thrust_setpoint``, ``vehicle_torque_setpoint`` — the commanded collective and torque,
  normalised as PX4's are: thrust by ``N T_max`` (the thrust of all N rotors at full command), torque
  per axis by the torque of a unit command (:func:`unit_torque_Nm`: through PX4's quad-X mixer
  scales at ``T_max`` on a quad-X; other layouts: the axis's torque with every rotor that pushes it
  at ``T_max`` and the rest at zero).
* ``actuator_motors`` — ``control[0..N-1]`` = commanded rotor thrust / ``T_max`` (PX4's linear thrust
  model, ``THR_MDL_FAC = 0``), the rest of PX4's 12 slots NaN (as PX4 writes unused motors).
* ``actuator_outputs`` — ``noutputs = N``, ``output[0..N-1]`` the same commands on PX4's default
  PWM range, ``1000 + 1000 · control`` µs (``PWM_MAIN_MIN/MAX``), the rest of its 16 slots 0.
* ``vehicle_status`` — armed, ``nav_state`` 14 (offboard: the scenario's reference), rotary wing.

Our own topic ``pregme_trial`` (SI units) for what PX4 has no topic for: position error, the
envelopes and preset trajectories (``rho_*``, ``beta_*``), the attitude error vector, the observer
estimates and their ground truth (``delta_hat_*``, ``delta_*``), thrust and torque applied and
commanded in N and N·m, rotor thrusts, arm joints, controller status flags, motion-capture validity,
active faults.

Information: ``sys_name`` ("pregme"), ``ver_hw`` ("SITL", as PX4's simulation logs say),
``ver_sw`` (package version), ``ver_sw_release``, ``sys_os_name``, ``sys_toolchain``,
``time_ref_utc`` (0: simulated time), ``sys_uuid``, and the trial's scenario, controller, seed and
vehicle. Parameters: ``MAV_TYPE`` = 2, 13 or 14 (quad-, hexa-, octorotor) and the controller's, one ULog parameter per number
(:func:`controller_parameters`).
"""

from __future__ import annotations

import dataclasses
import math
import struct
from pathlib import Path

import numpy as np

from pregme.errors import ConfigError

_HEADER_MAGIC = b"ULog\x01\x12\x35"
_TYPES = {"uint8_t": "B", "int8_t": "b", "uint16_t": "H", "int16_t": "h", "uint32_t": "I", "int32_t": "i",
          "uint64_t": "Q", "int64_t": "q", "float": "f", "double": "d", "bool": "?", "char": "c"}


class ULogWriter:
    """Writes a ULog file: definitions first (``info``, ``parameter``, ``add_format``), then data.

    Usage::

        w = ULogWriter(path)
        w.info("sys_name", "pregme"); w.parameter("MC_ROLL_P", 6.5)
        mid = w.add_topic("vehicle_attitude", [("uint64_t", "timestamp"), ("float[4]", "q")])
        w.write(mid, timestamp=1000, q=[1, 0, 0, 0]); w.close()

    Topics are subscribed when first written; every field of a topic must be given at each write.
    """

    def __init__(self, path, start_timestamp_us: int = 0):
        self._f = open(path, "wb")
        self._f.write(_HEADER_MAGIC + bytes([1]) + struct.pack("<Q", int(start_timestamp_us)))
        # Flag bits: no compatibility or incompatibility flags, no appended data.
        self._message("B", bytes(16) + struct.pack("<3Q", 0, 0, 0))
        self._topics: list[tuple[str, list[tuple[str, int, str]], struct.Struct]] = []
        self._in_data = False

    def _message(self, kind: str, payload: bytes) -> None:
        if len(payload) > 0xFFFF:
            raise ValueError(f"ULog message of {len(payload)} bytes is too long")
        self._f.write(struct.pack("<HB", len(payload), ord(kind)) + payload)

    def _definition(self) -> None:
        if self._in_data:
            raise RuntimeError("ULog definitions (info, parameters, formats) must come before data")

    @staticmethod
    def _key_value(type_name: str, name: str, value) -> bytes:
        key = f"{type_name} {name}".encode()
        if type_name.startswith("char["):
            raw = value.encode()
        else:
            raw = struct.pack("<" + _TYPES[type_name], value)
        return bytes([len(key)]) + key + raw

    def info(self, name: str, value) -> None:
        """An information field: str -> char[n], int -> int32_t (or uint32_t for ver_*_release)."""
        self._definition()
        if isinstance(value, str):
            self._message("I", self._key_value(f"char[{len(value.encode())}]", name, value))
        elif name.endswith("_release"):
            self._message("I", self._key_value("uint32_t", name, int(value)))
        else:
            self._message("I", self._key_value("int32_t", name, int(value)))

    def parameter(self, name: str, value) -> None:
        """A parameter: Python int/bool -> int32_t, float -> float (ULog's two parameter types)."""
        self._definition()
        if isinstance(value, (bool, np.bool_, int, np.integer)):
            self._message("P", self._key_value("int32_t", name, int(value)))
        else:
            self._message("P", self._key_value("float", name, float(value)))

    def add_topic(self, name: str, fields: list[tuple[str, str]]) -> int:
        """Define a topic (fields as ``(type, name)``, ``"float[3]"`` for arrays; the first must be
        ``uint64_t timestamp``). Returns its message id."""
        self._definition()
        if not fields or fields[0] != ("uint64_t", "timestamp"):
            raise ValueError(f"topic {name}: the first field must be ('uint64_t', 'timestamp')")
        parsed, fmt = [], "<"
        for type_str, fname in fields:
            base, n = type_str, 0
            if "[" in type_str:
                base, rest = type_str.split("[")
                n = int(rest.rstrip("]"))
            if base not in _TYPES:
                raise ValueError(f"topic {name}: field type {type_str!r} is not a ULog type")
            parsed.append((base, n, fname))
            fmt += (str(n) if n else "") + _TYPES[base]
        text = name + ":" + "".join(f"{t} {f};" for t, f in fields)
        self._message("F", text.encode())
        self._topics.append((name, parsed, struct.Struct(fmt)))
        return len(self._topics) - 1

    def subscribe_all(self) -> None:
        """Start the data section: subscribe every defined topic (multi-instance 0)."""
        for mid, (name, _, _) in enumerate(self._topics):
            self._message("A", struct.pack("<BH", 0, mid) + name.encode())
        self._in_data = True

    def write(self, msg_id: int, **values) -> None:
        """One sample of a topic; arrays as sequences of their length."""
        if not self._in_data:
            self.subscribe_all()
        name, fields, st = self._topics[msg_id]
        flat = []
        for base, n, fname in fields:
            v = values[fname]
            if n:
                seq = list(v)
                if len(seq) != n:
                    raise ValueError(f"{name}.{fname}: {len(seq)} values, {n} expected")
                flat.extend(seq)
            else:
                flat.append(v)
        self._message("D", struct.pack("<H", msg_id) + st.pack(*flat))

    def log(self, level: int, timestamp_us: int, text: str) -> None:
        """A logged string (level 0..7, syslog's: 6 info, 4 warning, 3 error)."""
        if not self._in_data:
            self.subscribe_all()
        self._message("L", bytes([ord("0") + int(level)]) + struct.pack("<Q", int(timestamp_us)) + text.encode())

    def close(self) -> None:
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# ---------------------------------------------------------------------------------------------
# A trial's log.

#: The mixer scales of PX4's quad-X (roll, pitch, yaw per motor, PX4 order), as controllers/px4.py.
_MIX = {"roll": np.array([-0.707107, 0.707107, 0.707107, -0.707107]),
        "pitch": np.array([0.707107, -0.707107, 0.707107, -0.707107]),
        "yaw": np.array([1.0, 1.0, -1.0, -1.0])}


def unit_torque_Nm(vehicle) -> np.ndarray:
    """Body torque (FRD, N·m) of a unit normalised roll, pitch, yaw command: the mixer's scales times
    ``T_max`` per rotor through the rotor geometry (``r × (0, 0, −f) + spin κ f e3``). A vehicle that is
    not an upright quad: per axis, the torque of every rotor that pushes the axis positive at ``T_max``
    (the rest at zero), from :func:`pregme.vehicle.rotor_wrench_matrix`."""
    if vehicle.n_rotors != 4 or vehicle.rotor_axis_B is not None:
        from pregme.vehicle import rotor_wrench_matrix

        W = rotor_wrench_matrix(vehicle)[:3]
        return np.maximum(W, 0.0).sum(axis=1) * float(vehicle.thrust_max_N)
    r = np.asarray(vehicle.rotor_pos_B, dtype=float)
    spin = np.asarray(vehicle.rotor_spin, dtype=float)
    out = np.empty(3)
    for k, axis in enumerate(("roll", "pitch", "yaw")):
        f = float(vehicle.thrust_max_N) * _MIX[axis]
        tau = np.cross(r, np.column_stack([np.zeros(4), np.zeros(4), -f])).sum(axis=0)
        tau[2] += float(np.sum(spin * vehicle.yaw_moment_coeff_m * f))
        out[k] = tau[k]
    return out


def _flatten(prefix: str, value, out: dict) -> None:
    if dataclasses.is_dataclass(value):
        for f in dataclasses.fields(value):
            _flatten(f"{prefix}{f.name}.", getattr(value, f.name), out)
        return
    key = prefix.rstrip(".")
    if isinstance(value, (bool, np.bool_)):
        out[key] = int(value)
    elif isinstance(value, (int, float, np.integer, np.floating)):
        out[key] = float(value) if isinstance(value, (float, np.floating)) else int(value)
    elif isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}{k}.", v, out)
    elif value is None or isinstance(value, str):
        return  # ULog parameters are numbers; names and choices are not parameters
    else:
        a = np.asarray(value, dtype=float).reshape(-1)
        for i, x in enumerate(a):
            out[f"{key}[{i}]"] = float(x)


def controller_parameters(controller, vehicle) -> dict[str, float | int]:
    """The parameters a controller flies with, as ULog parameters (numbers only).

    PreGME-family controllers: every field of their :class:`~pregme.control.PreGMEConfig`
    (``position.K[0]``, ``w``, ``eso_compensation`` as 0/1, ...). px4: PX4's own names, in PX4's units
    (its v1.13 defaults unless the controller was built with others), ``MPC_THR_HOVER`` as set, and
    the rate-gain rescale factors ``PGM_RATE_SCALE_{R,P,Y}`` (controllers/px4.py). indi: the core's
    parameters by name. Others: none.
    """
    out: dict[str, float | int] = {}
    config = getattr(controller, "config", None)
    if dataclasses.is_dataclass(config):
        _flatten("", config, out)
        out["rate_hz"] = float(controller.rate_hz)
        return out
    name = getattr(controller, "name", "")
    if name == "px4":
        from pregme.controllers.px4 import B_REF, PX4_PARAMS, control_effectiveness

        p = controller.params
        for key, (default, _, unit) in PX4_PARAMS.items():
            out[key] = float(default)
        out["MPC_THR_HOVER"] = float(p.position.hover_thrust)
        out["MPC_XY_P"], out["MPC_Z_P"] = float(p.position.pos_p[0]), float(p.position.pos_p[2])
        scale = B_REF / control_effectiveness(vehicle)
        for axis, s in zip("RPY", scale):
            out[f"PGM_RATE_SCALE_{axis}"] = float(s)
        out["PGM_RATE_LOOP_HZ"] = float(p.rate_loop_hz)
        out["PGM_ATT_RATE_HZ"] = float(p.att_rate_hz)
        return out
    params = getattr(controller, "params", None)
    if name == "indi" and params is not None:
        for key in ("mass", "inertia", "rotor_pos", "rotor_spin", "yaw_moment_coeff", "thrust_min", "thrust_max",
                    "motor_time_constant", "gravity", "filter_cutoff_hz", "k_att", "k_rate", "k_pos", "k_vel",
                    "rate_max", "vel_max_xy", "vel_max_z", "acc_incr_max_xy", "acc_incr_max_z", "tilt_max",
                    "max_position_age"):
            _flatten(key + ".", getattr(params, key), out)
        out["rate_hz"] = float(controller.rate_hz)
    return out


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a.T
    w2, x2, y2, z2 = b.T
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], axis=-1)


def _yaw(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q.T
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


_V3 = ("float[3]",)
PREGME_TOPIC = "pregme_trial"
#: Our own topic: series key -> (ULog field name, length: of the shipped vehicles; the rotor and joint
#: series have N and k on others, taken from the series). SI units, NED/FRD.
PREGME_FIELDS = [("err", "err", 3), ("rho_p", "rho_p", 3), ("beta_p", "beta_p", 3), ("rho_q", "rho_q", 3),
                 ("beta_q", "beta_q", 3), ("q_err_v", "q_err_v", 3), ("delta_hat_v", "delta_hat_v", 3),
                 ("delta_hat_w", "delta_hat_w", 3), ("delta_v", "delta_v", 3), ("delta_w", "delta_w", 3),
                 ("T", "thrust_N", 1), ("tau", "torque_Nm", 3), ("rotor_thrust", "rotor_thrust_N", 4),
                 ("T_cmd", "thrust_cmd_N", 1), ("tau_cmd", "torque_cmd_Nm", 3), ("rotor_cmd", "rotor_cmd_N", 4),
                 ("joint_pos", "joint_pos", 6), ("joint_ref", "joint_ref", 6), ("mocap_stamp", "mocap_stamp", 1)]


def write_trial_ulog(result, path, *, vehicle, parameters: dict | None = None) -> Path:
    """Write ``result`` (a :class:`~pregme.sim.runner.TrialResult`) as a ULog file at ``path``.

    ``vehicle``: the plant's :class:`~pregme.controllers.base.VehicleInfo` (for the normalisation of
    thrust and torque); ``parameters``: ULog parameters (:func:`controller_parameters`).
    """
    from pregme import __version__

    s = result.series
    n = len(s["t"])
    if n == 0:
        raise ConfigError(f"trial {result.scenario}/{result.controller}: no recorded samples to write")
    ts = np.round(np.asarray(s["t"], dtype=float) * 1e6).astype(np.int64)
    if np.any(ts < 0) or np.any(np.diff(ts) <= 0):
        raise ConfigError("series['t'] must be non-negative and increasing to be written as ULog timestamps")
    tmax = float(vehicle.thrust_max_N)
    n_rot = vehicle.n_rotors
    unit_tau = unit_torque_Nm(vehicle)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    nan = float("nan")
    f = lambda a: np.asarray(a, dtype=float)  # noqa: E731
    q = f(s["q"])
    yaw = _yaw(q)
    qd = None
    if "q_err_v" in s and np.all(np.isfinite(s["q_err_v"])) and np.any(s["q_err_v"] != 0):
        v = f(s["q_err_v"])
        q_err = np.column_stack([np.sqrt(np.clip(1.0 - np.sum(v * v, axis=1), 0.0, 1.0)), v])
        qd = _quat_mul(q, q_err * np.array([1.0, -1.0, -1.0, -1.0]))
    mocap_valid = f(s["mocap_valid"]) > 0.5 if "mocap_valid" in s else np.ones(n, bool)
    pos_fields = [("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"), ("bool", "xy_valid"),
                  ("bool", "z_valid"), ("bool", "v_xy_valid"), ("bool", "v_z_valid"), ("float", "x"), ("float", "y"),
                  ("float", "z"), ("float", "vx"), ("float", "vy"), ("float", "vz"), ("float", "heading")]
    att_fields = [("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"), ("float[4]", "q")]
    with ULogWriter(path) as w:
        for key, value in (("sys_name", "pregme"), ("ver_hw", "SITL"), ("ver_sw", str(__version__)),
                           ("sys_os_name", "Linux"), ("sys_toolchain", "MuJoCo simulator"),
                           ("sys_uuid", f"pregme-{result.scenario}-{result.controller}-{result.seed}"),
                           ("pregme_scenario", str(result.scenario)), ("pregme_controller", str(result.controller)),
                           ("pregme_vehicle", str(result.info.get("vehicle", ""))),
                           ("pregme_status", result.status.name)):
            w.info(key, value)
        w.info("ver_sw_release", _release(str(__version__)))
        w.info("time_ref_utc", 0)
        w.info("pregme_seed", int(result.seed))
        # MAV_TYPE 2 (quadrotor): how PX4's tools (pyulog.px4, Flight Review) tell the vehicle type.
        mav_type = {4: 2, 6: 13, 8: 14}.get(n_rot, 2)  # MAVLink: quad-, hexa-, octorotor
        for key, value in sorted({"MAV_TYPE": mav_type, **(parameters or {})}.items()):
            w.parameter(key, value)
        lpos = w.add_topic("vehicle_local_position", pos_fields)
        lpos_gt = w.add_topic("vehicle_local_position_groundtruth", pos_fields)
        att = w.add_topic("vehicle_attitude", att_fields)
        att_gt = w.add_topic("vehicle_attitude_groundtruth", att_fields)
        rate = w.add_topic("vehicle_angular_velocity", [("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"),
                                                        ("float[3]", "xyz")])
        traj = w.add_topic("trajectory_setpoint", [("uint64_t", "timestamp"), ("float[3]", "position"),
                                                   ("float[3]", "velocity"), ("float[3]", "acceleration"),
                                                   ("float[3]", "jerk"), ("float", "yaw"), ("float", "yawspeed")])
        att_sp = w.add_topic("vehicle_attitude_setpoint", [("uint64_t", "timestamp"), ("float[4]", "q_d"),
                                                           ("float[3]", "thrust_body")])
        thr_sp = w.add_topic("vehicle_thrust_setpoint", [("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"),
                                                         ("float[3]", "xyz")])
        tau_sp = w.add_topic("vehicle_torque_setpoint", [("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"),
                                                         ("float[3]", "xyz")])
        motors = w.add_topic("actuator_motors", [("uint64_t", "timestamp"), ("uint64_t", "timestamp_sample"),
                                                 ("uint16_t", "reversible_flags"), ("float[12]", "control")])
        outputs = w.add_topic("actuator_outputs", [("uint64_t", "timestamp"), ("uint32_t", "noutputs"),
                                                   ("float[16]", "output")])
        status = w.add_topic("vehicle_status", [("uint64_t", "timestamp"), ("uint8_t", "arming_state"),
                                                ("uint8_t", "nav_state"), ("uint8_t", "vehicle_type"),
                                                ("bool", "is_vtol")])
        ours = [(key, fname, int(np.prod(np.shape(s[key])[1:], dtype=int)) if np.ndim(s[key]) > 1 else 1)
                for key, fname, _ in PREGME_FIELDS if key in s]
        ours = [(key, fname, m) for key, fname, m in ours if m > 0]  # (no arm: no joint fields)
        own = w.add_topic(PREGME_TOPIC, [("uint64_t", "timestamp")]
                          + [("float" if m == 1 else f"float[{m}]", fname) for _, fname, m in ours]
                          + [("uint32_t", "status_flags"), ("bool", "mocap_valid"), ("uint8_t", "faults_active")])
        w.subscribe_all()
        p_meas = f(s["p_meas"]) if "p_meas" in s else f(s["p"])
        v_est = f(s["v_est"]) if "v_est" in s else f(s["v"])
        p, v, om = f(s["p"]), f(s["v"]), f(s["omega"])
        T_cmd, tau_cmd, rotor_cmd = f(s["T_cmd"]), f(s["tau_cmd"]), f(s["rotor_cmd"])
        # (a controller that reports no status flags has NaN rows: no flag set)
        status_flags = np.nan_to_num(f(s["ctrl_status"]), nan=0.0) if "ctrl_status" in s else np.zeros(n)
        faults = f(s["fault_active"]) if "fault_active" in s else np.zeros(n)
        for k in range(n):
            t = int(ts[k])
            ok = bool(mocap_valid[k])
            w.write(lpos, timestamp=t, timestamp_sample=t, xy_valid=ok, z_valid=ok, v_xy_valid=ok, v_z_valid=ok,
                    x=p_meas[k, 0], y=p_meas[k, 1], z=p_meas[k, 2], vx=v_est[k, 0], vy=v_est[k, 1], vz=v_est[k, 2],
                    heading=yaw[k])
            w.write(lpos_gt, timestamp=t, timestamp_sample=t, xy_valid=True, z_valid=True, v_xy_valid=True,
                    v_z_valid=True, x=p[k, 0], y=p[k, 1], z=p[k, 2], vx=v[k, 0], vy=v[k, 1], vz=v[k, 2],
                    heading=yaw[k])
            w.write(att, timestamp=t, timestamp_sample=t, q=q[k])
            w.write(att_gt, timestamp=t, timestamp_sample=t, q=q[k])
            w.write(rate, timestamp=t, timestamp_sample=t, xyz=om[k])
            w.write(traj, timestamp=t, position=s["p_d"][k], velocity=s["v_d"][k], acceleration=s["a_d"][k],
                    jerk=(nan, nan, nan), yaw=nan, yawspeed=nan)
            thrust_body = (0.0, 0.0, -T_cmd[k] / (n_rot * tmax))
            w.write(att_sp, timestamp=t, q_d=qd[k] if qd is not None else (nan, nan, nan, nan), thrust_body=thrust_body)
            w.write(thr_sp, timestamp=t, timestamp_sample=t, xyz=thrust_body)
            w.write(tau_sp, timestamp=t, timestamp_sample=t, xyz=tau_cmd[k] / unit_tau)
            control = list(rotor_cmd[k] / tmax)
            w.write(motors, timestamp=t, timestamp_sample=t, reversible_flags=0, control=control + [nan] * (12 - n_rot))
            w.write(outputs, timestamp=t, noutputs=n_rot,
                    output=[1000.0 + 1000.0 * c for c in control] + [0.0] * (16 - n_rot))
            w.write(status, timestamp=t, arming_state=2, nav_state=14, vehicle_type=1, is_vtol=False)
            vals = {fname: (float(s[key][k]) if m == 1 else np.asarray(s[key][k], dtype=float)) for key, fname, m in ours}
            w.write(own, timestamp=t, **vals, status_flags=int(status_flags[k]) & 0xFFFFFFFF, mocap_valid=ok,
                    faults_active=int(min(max(faults[k], 0), 255)))
        if result.message:
            w.log(6 if result.status.name == "OK" else 3, int(ts[-1]), f"{result.status.name}: {result.message}")
    return path


def _release(version: str) -> int:
    """PX4's ver_sw_release encoding: major << 24 | minor << 16 | patch << 8 | 0xFF (a release)."""
    parts = [int(x) if x.isdigit() else 0 for x in (version.split(".") + ["0", "0", "0"])[:3]]
    return (min(parts[0], 255) << 24) | (min(parts[1], 255) << 16) | (min(parts[2], 255) << 8) | 0xFF


def trial_ulog(result, path, controller_name: str | None = None, *, controller_options: dict | None = None) -> Path:
    """Write a finished trial's ULog with its controller's parameters (rebuilt from its name)."""
    from pregme.sim.plant import Plant
    from pregme.sim.runner import make_any_controller

    vehicle = Plant(vehicle=result.info.get("vehicle", "paper")).vehicle_info
    name = controller_name or result.controller
    try:
        ctrl = make_any_controller(name, vehicle, controller_options)
        params = controller_parameters(ctrl, vehicle)
    except (ConfigError, ValueError, ImportError):
        params = {}
    params = {k: v for k, v in params.items() if isinstance(v, int) or math.isfinite(v)}
    return write_trial_ulog(result, path, vehicle=vehicle, parameters=params)


def write_stored_ulogs(root) -> int:
    """Write ``trial.ulg`` beside every stored trial under ``root`` (a folder with ``summary.json`` and
    ``series.npz``, as :meth:`TrialResult.save` leaves it; a sweep's trials). Returns how many.
    Existing ``trial.ulg`` files are rewritten; trials without a series are skipped."""
    from pregme.sim.runner import TrialResult

    n = 0
    for summary in sorted(Path(root).rglob("summary.json")):
        folder = summary.parent
        if not (folder / "series.npz").is_file():
            continue
        result = TrialResult.load(folder)
        if len(result.series.get("t", ())) == 0:
            continue
        trial_ulog(result, folder / "trial.ulg")
        n += 1
    return n

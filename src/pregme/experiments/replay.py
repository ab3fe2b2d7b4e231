"""``pregme replay LOG.ulg --controller px4``: our PX4 port open-loop against what a real PX4 commanded.

A PX4 flight log (ULog, read with pyulog) holds the firmware's inputs and outputs of its inner
loops at the logger's rates. The replay feeds our C++ port (``pregme._core.Px4RateControl``,
``Px4AttitudeControl``: ``cpp/include/pregme/px4/``) with the logged inputs and the log's own
parameters, and compares its outputs with the logged ones:

* **Rate loop** (always): at each logged torque output (``actuator_controls_0.control[0..2]``
  before v1.14, ``vehicle_torque_setpoint.xyz`` from v1.14), the body rate that output was
  computed from (the gyro sample with the output's ``timestamp_sample``: ``vehicle_angular_velocity``
  from v1.10, ``sensor_combined.gyro_rad`` before), the newest ``vehicle_rates_setpoint``, the
  angular acceleration (``vehicle_angular_velocity.xyz_derivative`` where logged, else the
  difference of the logged rates through IMU_DGYRO_CUTOFF's low-pass), ``dt`` between outputs.
  Gains ``MC_*RATE_{K,P,I,D,FF}``, ``MC_*_INT_LIM`` from the log (``K`` = 1 and ``INT_LIM`` = 0.3,
  PX4's defaults, where a log predates them). The integrator runs when the firmware's did: not
  landed (``vehicle_land_detected.landed`` and ``maybe_landed``), or, in logs without a land detector, collective
  thrust above 0.2 (the older firmware's rule). ``maybe_landed`` counts as landed, as in PX4.
  Two comparisons: ``open_loop`` (our integrator from 0 at the log's start) and ``logged_integral``
  (our P, D and feed-forward plus the firmware's own integrator, ``rate_ctrl_status`` held between
  its 5 Hz samples): the second isolates the law from the integrator's unknown history.
* **Attitude loop** (where ``vehicle_attitude`` and ``vehicle_attitude_setpoint`` are logged and
  the log has MC_YAW_WEIGHT, i.e. the v1.9+ law our port follows): at each ``vehicle_rates_setpoint``,
  our rate setpoint from the newest attitude and attitude setpoint (yaw feed-forward
  ``yaw_sp_move_rate``), gains ``MC_{ROLL,PITCH,YAW}_P``, ``MC_YAW_WEIGHT``, ``MC_*RATE_MAX``;
  only while the attitude loop was in charge (``vehicle_control_mode.flag_control_attitude_enabled``),
  and not within two logging periods of an estimator attitude reset (``quat_reset_counter``).

A VTOL's log is compared over its multicopter phases only (``vehicle_status.vehicle_type``). The
JSON lists the log's parameters that our port does not model where they are active (e.g.
``MC_AIRMODE``, which changes the mixer's saturation and so the integrator's anti-windup).

Per axis: Pearson correlation, RMS of the difference relative to the RMS of the firmware's signal,
and the lag (ms) that maximises the cross-correlation (positive: ours is late), each with its
``verdict``: ``"compared"``, or why a segment cannot say anything and gets no correlation and no lag:
``"landed, at the noise floor"`` (at least 90 % of its samples on the ground or disarmed, where the
firmware holds or resets its integrators and nothing is flown, and an output below the loop's
``ground_floor``: for the rate loop 1 % of the normalised torque's full scale, so a bench log whose
rates were moved by hand is still compared; the attitude loop is never compared on the ground, where
PX4 keeps resetting its setpoints), ``"too few samples"`` (fewer than :data:`MIN_SAMPLES`) or ``"at
the noise floor"`` (the firmware's output does not vary). A small output in flight is not the noise
floor: the replay is fed the same logged gyro samples as the firmware, so it reproduces even a 1e-3
torque (v1.15's yaw, correlation 0.97). Unusable logs
(unreadable or truncated files, a fixed-wing vehicle, missing topics) raise :class:`ConfigError`
with one line (the CLI exits 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pregme.errors import ConfigError

AXES = ("roll", "pitch", "yaw")
#: Fewest samples a segment needs for a verdict on its agreement.
MIN_SAMPLES = 50
#: A segment with at least this share of its samples landed (or disarmed) is not compared.
LANDED_SHARE = 0.9
#: The rate loop's output (normalised torque, full scale 1) below which a landed segment is noise.
RATE_GROUND_FLOOR = 0.01
_FIXED_WING_MAV_TYPES = {1, 16}  # MAV_TYPE_FIXED_WING, MAV_TYPE_FLAPPING_WING
_ROTARY_MAV_TYPES = {2, 3, 4, 13, 14, 15}  # quad, coaxial, heli, hexa, octo, tri
_VTOL_MAV_TYPES = set(range(19, 26))


@dataclass
class LoopComparison:
    """One loop's replay: times (s since log start), firmware's and our outputs, (n, 3) each."""

    name: str
    t: np.ndarray
    firmware: np.ndarray
    ours: np.ndarray
    note: str = ""
    landed: np.ndarray | None = None  # per sample: on the ground or disarmed (integrators held or reset)
    ground_floor: float = math.inf  # output RMS below which a landed segment is noise (module docstring)

    def metrics(self, dt_s: float) -> dict:
        share = float(np.mean(self.landed)) if self.landed is not None and len(self.landed) else 0.0
        out = {}
        for k, axis in enumerate(AXES):
            out[axis] = axis_agreement(self.firmware[:, k], self.ours[:, k], dt_s)
            out[axis]["landed_share"] = share
            if share >= LANDED_SHARE and out[axis]["rms_firmware"] < self.ground_floor:
                out[axis] |= {"verdict": "landed, at the noise floor", "correlation": float("nan"),
                              "lag_ms": float("nan")}
        return out


def axis_agreement(fw: np.ndarray, ours: np.ndarray, dt_s: float, max_lag_s: float = 0.1) -> dict:
    """Correlation, RMS difference / RMS(fw), and the lag of ours behind fw (ms) by cross-correlation."""
    fw = np.asarray(fw, float)
    ours = np.asarray(ours, float)
    ok = np.isfinite(fw) & np.isfinite(ours)
    fw, ours = fw[ok], ours[ok]
    n = len(fw)
    rms_fw = float(np.sqrt(np.mean(fw ** 2))) if n else float("nan")
    rel = float(np.sqrt(np.mean((ours - fw) ** 2)) / rms_fw) if n and rms_fw > 0 else float("nan")
    verdict = ("too few samples" if n < MIN_SAMPLES else "at the noise floor" if np.std(fw) == 0 else
               "compared")
    if verdict != "compared" or np.std(ours) == 0:
        return {"samples": int(n), "correlation": float("nan"), "rms_rel": rel, "lag_ms": float("nan"),
                "rms_firmware": rms_fw, "verdict": verdict}
    corr = float(np.corrcoef(fw, ours)[0, 1])
    a, b = fw - fw.mean(), ours - ours.mean()
    max_lag = max(1, min(n // 4, int(round(max_lag_s / dt_s))))
    lags = np.arange(-max_lag, max_lag + 1)
    cc = [np.dot(a[max(0, -L):n - max(0, L)], b[max(0, L):n - max(0, -L)]) for L in lags]
    lag = int(lags[int(np.argmax(cc))])
    return {"samples": int(n), "correlation": corr, "rms_rel": rel, "lag_ms": float(lag * dt_s * 1e3),
            "rms_firmware": rms_fw, "verdict": verdict}


# ---------------------------------------------------------------------------------------------
# Reading the log.

def _read(path: Path):
    from pyulog import ULog

    if not path.is_file():
        raise ConfigError(f"LOG={str(path)!r}: no such file")
    try:
        with open(path, "rb") as f:  # ours to close: pyulog leaves a file it failed on open
            ulog = ULog(f)
    except Exception as err:  # pyulog raises bare exceptions (struct.error, IndexError, ...) on bad files
        raise ConfigError(f"LOG={str(path)!r}: not a readable ULog file ({type(err).__name__}: {err})") from None
    if ulog.file_corruption or not _ends_on_a_message(path):
        raise ConfigError(f"LOG={str(path)!r}: truncated or corrupt ULog file (its last message is cut short "
                          "or damaged)")
    return ulog


def _ends_on_a_message(path: Path) -> bool:
    """Whether the file's messages (16-byte header, then size-prefixed messages) end at its end:
    a log cut off mid-message does not (pyulog reads such a file without complaint)."""
    data = path.read_bytes()
    if len(data) > 16 + 3 + 17 and data[16 + 2] == ord("B") and data[16 + 3 + 8] & 1:
        return True  # appended data (incompat flag 0): offsets point past the message stream; trust pyulog
    pos, n = 16, len(data)
    while pos + 3 <= n:
        pos += 3 + int.from_bytes(data[pos:pos + 2], "little")
    return pos == n


def _topic(ulog, name: str):
    try:
        return ulog.get_dataset(name).data
    except (KeyError, IndexError, ValueError):
        return None


def _vec(d: dict, prefix: str, n: int = 3) -> np.ndarray:
    return np.column_stack([np.asarray(d[f"{prefix}[{i}]"], float) for i in range(n)])


def _hold(t_src: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Zero-order hold: the newest source sample at or before each t (the first one before it)."""
    idx = np.clip(np.searchsorted(t_src, t, side="right") - 1, 0, len(t_src) - 1)
    return values[idx]


def _interp(t_src: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Linear interpolation per column between logged samples (held before the first, after the last).

    The logger keeps only some of a topic's publications; between two logged samples the value the
    firmware used is unknown, and the straight line is a better estimate than the older sample
    (holding it delays the signal by half the logging period on average)."""
    v = np.asarray(values, float)
    x = np.asarray(t_src, float)
    return np.column_stack([np.interp(np.asarray(t, float), x, v[:, j]) for j in range(v.shape[1])])


def _interp_quat(t_src: np.ndarray, q: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Normalised linear interpolation of quaternions (signs aligned with the previous sample)."""
    q = np.asarray(q, float).copy()
    for k in range(1, len(q)):
        if np.dot(q[k], q[k - 1]) < 0:
            q[k] = -q[k]
    out = _interp(t_src, q, t)
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def check_vehicle(ulog, path: Path) -> str:
    """'multicopter' or 'vtol'; a fixed-wing log raises ConfigError."""
    mav = ulog.initial_parameters.get("MAV_TYPE")
    status = _topic(ulog, "vehicle_status")
    if mav in _FIXED_WING_MAV_TYPES:
        raise ConfigError(f"LOG={str(path)!r}: a fixed-wing vehicle (MAV_TYPE={mav}); "
                          "the replay is for multicopter rate and attitude loops")
    if status is not None:
        rotary = None
        if "vehicle_type" in status:
            rotary = np.asarray(status["vehicle_type"]) == 1  # VEHICLE_TYPE_ROTARY_WING
        elif "is_rotary_wing" in status:
            rotary = np.asarray(status["is_rotary_wing"]) != 0
        if rotary is not None and not rotary.any():
            raise ConfigError(f"LOG={str(path)!r}: the vehicle never flew as a multicopter "
                              "(vehicle_status says fixed wing throughout)")
    if mav in _VTOL_MAV_TYPES:
        return "vtol"
    return "multicopter"


def _multicopter(ulog, t: np.ndarray) -> np.ndarray:
    """Per time: the vehicle flew as a multicopter (a VTOL's fixed-wing phases are left out)."""
    status = _topic(ulog, "vehicle_status")
    if status is None or "vehicle_type" not in status:
        return np.ones(len(t), bool)
    return _hold(np.asarray(status["timestamp"], np.int64), np.asarray(status["vehicle_type"]) == 1, t)


def _px4_version(ulog) -> str:
    rel = ulog.msg_info_dict.get("ver_sw_release")
    if not rel:
        return "unknown (older than v1.9: no ver_sw_release)"
    return f"v{(rel >> 24) & 0xFF}.{(rel >> 16) & 0xFF}.{(rel >> 8) & 0xFF}"


def _param(ulog, name: str, default: float) -> float:
    return float(ulog.initial_parameters.get(name, default))


def rate_params(ulog):
    """Our Px4RateParams from the log's MC_*RATE_* (ideal form K·P, K·I, K·D)."""
    from pregme import _core

    p = _core.Px4RateParams()
    axes = ("ROLL", "PITCH", "YAW")
    k = np.array([_param(ulog, f"MC_{a}RATE_K", 1.0) for a in axes])
    p.p = k * np.array([_param(ulog, f"MC_{a}RATE_P", d) for a, d in zip(axes, (0.15, 0.15, 0.2))])
    p.i = k * np.array([_param(ulog, f"MC_{a}RATE_I", d) for a, d in zip(axes, (0.2, 0.2, 0.1))])
    p.d = k * np.array([_param(ulog, f"MC_{a}RATE_D", d) for a, d in zip(axes, (0.003, 0.003, 0.0))])
    p.ff = np.array([_param(ulog, f"MC_{a}RATE_FF", 0.0) for a in axes])
    p.int_lim = np.array([_param(ulog, n, 0.3) for n in ("MC_RR_INT_LIM", "MC_PR_INT_LIM", "MC_YR_INT_LIM")])
    return p


def attitude_params(ulog):
    from pregme import _core

    p = _core.Px4AttitudeParams()
    p.gain = np.array([_param(ulog, "MC_ROLL_P", 6.5), _param(ulog, "MC_PITCH_P", 6.5), _param(ulog, "MC_YAW_P", 2.8)])
    p.yaw_weight = _param(ulog, "MC_YAW_WEIGHT", 0.4)
    p.rate_max = np.radians([_param(ulog, "MC_ROLLRATE_MAX", 220.0), _param(ulog, "MC_PITCHRATE_MAX", 220.0),
                             _param(ulog, "MC_YAWRATE_MAX", 200.0)])
    return p


# Parameters of the firmware's rate path that our port does not model, with the value at which they
# change nothing: reported when a log sets them otherwise (they may explain a residual).
_NOT_MODELLED = {"MC_AIRMODE": 0.0, "MC_TPA_BREAK_P": 1.0, "MC_TPA_BREAK_I": 1.0, "MC_TPA_BREAK_D": 1.0,
                 "MC_TPA_BREAK": 1.0, "MC_BAT_SCALE_EN": 0.0, "MC_YAW_TQ_CUTOFF": 0.0}
# Gyro filters upstream of the logged rate: they shape what the firmware logged, so the replay,
# which reads the logged (filtered) rate, needs none of them; listed for the record.
_UPSTREAM = ("IMU_GYRO_CUTOFF", "IMU_GYRO_NF0_FRQ", "IMU_GYRO_DNF_EN", "IMU_GYRO_FFT_EN", "IMU_GYRO_RATEMAX")


def _parameters_of_note(ulog) -> dict:
    p = ulog.initial_parameters
    return {"not_modelled_and_active": {k: p[k] for k, off in _NOT_MODELLED.items() if k in p and float(p[k]) != off},
            "upstream_of_the_logged_rate": {k: p[k] for k in _UPSTREAM if k in p}}


def replay_rate_loop(ulog, path: Path) -> tuple[LoopComparison, LoopComparison, dict]:
    """The rate loop over the log (see the module docstring): (open_loop, logged_integral, info)."""
    from pregme import _core

    t0 = ulog.start_timestamp
    torque = _topic(ulog, "vehicle_torque_setpoint")
    if torque is not None:
        out_src, fw = "vehicle_torque_setpoint.xyz", _vec(torque, "xyz")
        t_out, ts_out = np.asarray(torque["timestamp"], np.int64), np.asarray(torque["timestamp_sample"], np.int64)
    else:
        ac = _topic(ulog, "actuator_controls_0")
        if ac is None:
            raise ConfigError(f"LOG={str(path)!r}: no torque output logged (needs vehicle_torque_setpoint, v1.14+, "
                              "or actuator_controls_0, before)")
        out_src, fw = "actuator_controls_0.control[0..2]", _vec(ac, "control")
        t_out = np.asarray(ac["timestamp"], np.int64)
        ts_out = np.asarray(ac["timestamp_sample"], np.int64) if "timestamp_sample" in ac else t_out
    rsp = _topic(ulog, "vehicle_rates_setpoint")
    if rsp is None:
        raise ConfigError(f"LOG={str(path)!r}: no vehicle_rates_setpoint logged: the rate loop's setpoint is missing")
    av = _topic(ulog, "vehicle_angular_velocity")
    deriv = None
    if av is not None:
        rate_src = "vehicle_angular_velocity.xyz"
        t_rate = np.asarray(av.get("timestamp_sample", av["timestamp"]), np.int64)
        rates = _vec(av, "xyz")
        if "xyz_derivative[0]" in av:
            deriv = _vec(av, "xyz_derivative")
    else:
        sc = _topic(ulog, "sensor_combined")
        if sc is None:
            raise ConfigError(f"LOG={str(path)!r}: no body rate logged (needs vehicle_angular_velocity or "
                              "sensor_combined)")
        rate_src = "sensor_combined.gyro_rad"
        t_rate, rates = np.asarray(sc["timestamp"], np.int64), _vec(sc, "gyro_rad")
    # The gyro sample of each output (timestamp_sample), and the newest rate setpoint.
    rate_at = _hold(t_rate, rates, ts_out)
    t_rsp = np.asarray(rsp["timestamp"], np.int64)
    rate_sp = _interp(t_rsp, np.column_stack([rsp["roll"], rsp["pitch"], rsp["yaw"]]).astype(float), t_out)
    fs_log = 1e6 * (len(t_rate) - 1) / max(1, t_rate[-1] - t_rate[0])
    dgyro_hz = _param(ulog, "IMU_DGYRO_CUTOFF", 30.0)
    if deriv is not None:
        accel_src = "vehicle_angular_velocity.xyz_derivative"
        accel = _hold(t_rate, deriv, ts_out)
    else:
        # Difference of the logged rates, through the D filter at the logged rate.
        lp = _core.Px4LowPass2p()
        lp.design(fs_log, dgyro_hz)
        lp.reset(np.zeros(3))
        d = np.vstack([np.zeros(3), np.diff(rates, axis=0) / (np.diff(t_rate)[:, None] * 1e-6)])
        filt = np.array([lp.apply(x) for x in d])
        accel_src = f"difference of {rate_src}, low-passed at IMU_DGYRO_CUTOFF={dgyro_hz:g} Hz at the logged {fs_log:.0f} Hz"
        accel = _hold(t_rate, filt, ts_out)
    # When the firmware integrated.
    land = _topic(ulog, "vehicle_land_detected")
    if land is not None:
        # PX4's rate controller holds its integrator on maybe_landed as well as landed.
        flag = np.asarray(land["landed"]) != 0
        if "maybe_landed" in land:
            flag |= np.asarray(land["maybe_landed"]) != 0
        landed = _hold(np.asarray(land["timestamp"], np.int64), flag, t_out)
        integrate_rule = "vehicle_land_detected.landed and .maybe_landed are both false"
    else:
        thrust = np.asarray(rsp["thrust_body[2]"] if "thrust_body[2]" in rsp else rsp.get("thrust", np.zeros(len(t_rsp))),
                            float)
        landed = _hold(t_rsp, np.abs(thrust) <= 0.2, t_out)
        integrate_rule = "|collective thrust| > 0.2 (no land detector in this log)"
    # When the firmware cleared its integrators: disarmed, not a multicopter (a VTOL in fixed-wing
    # mode), or a setpoint that asks for it (reset_integral, v1.14+).
    reset = np.zeros(len(t_out), bool)
    mode = _topic(ulog, "vehicle_control_mode")
    if mode is not None and "flag_armed" in mode:
        reset |= ~_hold(np.asarray(mode["timestamp"], np.int64), np.asarray(mode["flag_armed"]) != 0, t_out)
    status = _topic(ulog, "vehicle_status")
    if status is not None and "vehicle_type" in status:
        reset |= _hold(np.asarray(status["timestamp"], np.int64), np.asarray(status["vehicle_type"]) != 1, t_out)
    if "reset_integral" in rsp:
        for ts in t_rsp[np.asarray(rsp["reset_integral"]) != 0]:
            k = int(np.searchsorted(t_out, ts))
            if k < len(t_out):
                reset[k] = True
    integ = _topic(ulog, "rate_ctrl_status")
    logged_int = None
    if integ is not None:
        logged_int = _interp(np.asarray(integ["timestamp"], np.int64),
                           np.column_stack([integ["rollspeed_integ"], integ["pitchspeed_integ"],
                                            integ["yawspeed_integ"]]).astype(float), t_out)
    rc = _core.Px4RateControl(rate_params(ulog))
    ours = np.empty_like(fw)
    ours_pdff = np.empty_like(fw)
    dts = np.diff(t_out) * 1e-6
    dt_nominal = float(np.median(dts)) if len(dts) else 0.004
    for k in range(len(t_out)):
        dt = float(np.clip(dts[k - 1] if k > 0 else dt_nominal, 1.25e-4, 0.02))  # PX4's rate-loop dt clamp
        if reset[k]:
            rc.reset()
        before = np.asarray(rc.integral)
        u = np.asarray(rc.update(rate_at[k], rate_sp[k], accel[k], dt, bool(landed[k])))
        ours[k] = u
        ours_pdff[k] = u - before
    mc = _multicopter(ulog, t_out)
    t = (t_out - t0) * 1e-6
    grounded = (np.asarray(landed, bool) | reset)[mc]
    open_loop = LoopComparison("rate loop, open loop (our integrator from 0)", t[mc], fw[mc], ours[mc],
                               landed=grounded, ground_floor=RATE_GROUND_FLOOR)
    with_int = None
    if logged_int is not None:
        with_int = LoopComparison("rate loop with the logged integrator (rate_ctrl_status, 5 Hz, interpolated)",
                                  t[mc], fw[mc], (ours_pdff + logged_int)[mc], landed=grounded,
                                  ground_floor=RATE_GROUND_FLOOR)
    info = {"output": out_src, "rate": rate_src, "angular_acceleration": accel_src,
            "rate_setpoint": "vehicle_rates_setpoint (interpolated between logged samples)",
            "integrator_runs_when": integrate_rule,
            "integrator_reset_when": "vehicle_control_mode.flag_armed is false, vehicle_status.vehicle_type is not "
                                     "rotary wing, or vehicle_rates_setpoint.reset_integral",
            "integrator_resets": int(reset.sum()), "samples_compared": int(mc.sum()),
            "compared": "multicopter phases only (vehicle_status.vehicle_type)",
            "output_rate_hz": float(1.0 / dt_nominal), "rate_log_hz": float(fs_log),
            "gains": {k: np.asarray(getattr(rate_params(ulog), k)).tolist() for k in ("p", "i", "d", "ff", "int_lim")},
            "mixer_saturation": "not replayed (no per-axis saturation flags at the rate loop's rate in the log)",
            "parameters": _parameters_of_note(ulog)}
    return open_loop, with_int, info


def replay_attitude_loop(ulog, path: Path) -> tuple[LoopComparison | None, dict]:
    from pregme import _core

    att, att_sp, rsp = (_topic(ulog, n) for n in ("vehicle_attitude", "vehicle_attitude_setpoint",
                                                   "vehicle_rates_setpoint"))
    if att is None or att_sp is None or rsp is None:
        return None, {"skipped": "vehicle_attitude, vehicle_attitude_setpoint or vehicle_rates_setpoint not logged"}
    if "MC_YAW_WEIGHT" not in ulog.initial_parameters:
        return None, {"skipped": "no MC_YAW_WEIGHT: the log predates the reduced-attitude law (v1.9) our port follows"}
    t0 = ulog.start_timestamp
    t = np.asarray(rsp["timestamp"], np.int64)
    q = _interp_quat(np.asarray(att["timestamp"], np.int64), _vec(att, "q", 4), t)
    t_sp = np.asarray(att_sp["timestamp"], np.int64)
    q_sp = _interp_quat(t_sp, _vec(att_sp, "q_d", 4), t)
    ff_src = np.asarray(att_sp.get("yaw_sp_move_rate", np.zeros(len(t_sp))), float)
    ff = _interp(t_sp, np.nan_to_num(ff_src)[:, None], t)[:, 0]
    fw = np.column_stack([rsp["roll"], rsp["pitch"], rsp["yaw"]]).astype(float)
    mode = _topic(ulog, "vehicle_control_mode")
    use = np.ones(len(t), bool)
    if mode is not None and "flag_control_attitude_enabled" in mode:
        use = _hold(np.asarray(mode["timestamp"], np.int64), np.asarray(mode["flag_control_attitude_enabled"]) != 0, t)
    use &= t >= t_sp[0]  # no attitude setpoint yet
    use &= _multicopter(ulog, t)
    # Around an estimator's attitude reset (quat_reset_counter) q and q_d jump together, but at
    # instants logged apart: there the interpolated pair shows an error the firmware never had.
    t_att = np.asarray(att["timestamp"], np.int64)
    near_reset = np.zeros(len(t), bool)
    if "quat_reset_counter" in att and len(t_att) > 1:
        period = max(float(np.median(np.diff(t_att))), float(np.median(np.diff(t_sp))) if len(t_sp) > 1 else 0.0)
        for tr in t_att[1:][np.diff(np.asarray(att["quat_reset_counter"], np.int64)) != 0]:
            near_reset |= np.abs(t - tr) <= 2 * period
    use &= ~near_reset
    if use.sum() < 10:
        return None, {"skipped": "the attitude loop was not in charge (vehicle_control_mode) long enough"}
    ac = _core.Px4AttitudeControl(attitude_params(ulog))
    ours = np.array([np.asarray(ac.update(q[k], q_sp[k], float(ff[k]))) for k in range(len(t))])
    t_s = (t - t0) * 1e-6
    fs = 1e6 * (len(t) - 1) / max(1, t[-1] - t[0])
    info = {"inputs": "vehicle_attitude.q, vehicle_attitude_setpoint.q_d and yaw_sp_move_rate "
                      "(each interpolated between its logged samples)",
            "output": "vehicle_rates_setpoint (roll, pitch, yaw)", "samples_used": int(use.sum()),
            "samples_left_out_near_attitude_resets": int(near_reset.sum()),
            "rate_setpoint_log_hz": float(fs)}
    return LoopComparison("attitude loop", t_s[use], fw[use], ours[use], landed=_grounded(ulog, t)[use]), info


def _grounded(ulog, t: np.ndarray) -> np.ndarray:
    """Per time ``t`` (µs): landed or maybe landed (``vehicle_land_detected``), or disarmed; all False
    where the log has neither topic."""
    out = np.zeros(len(t), bool)
    land = _topic(ulog, "vehicle_land_detected")
    if land is not None:
        flag = np.asarray(land["landed"]) != 0
        if "maybe_landed" in land:
            flag |= np.asarray(land["maybe_landed"]) != 0
        out |= _hold(np.asarray(land["timestamp"], np.int64), flag, t)
    mode = _topic(ulog, "vehicle_control_mode")
    if mode is not None and "flag_armed" in mode:
        out |= ~_hold(np.asarray(mode["timestamp"], np.int64), np.asarray(mode["flag_armed"]) != 0, t)
    return out


def replay(path, controller: str = "px4") -> tuple[dict, list[LoopComparison]]:
    """Replay ``path`` and return (summary, comparisons). Raises ConfigError for unusable logs."""
    if controller != "px4":
        raise ConfigError(f"--controller={controller!r}: only px4 can be replayed against PX4 logs")
    path = Path(path)
    ulog = _read(path)
    kind = check_vehicle(ulog, path)
    open_loop, with_int, rate_info = replay_rate_loop(ulog, path)
    att, att_info = replay_attitude_loop(ulog, path)
    loops = [c for c in (open_loop, with_int, att) if c is not None]
    summary = {"log": path.name, "px4": _px4_version(ulog), "hardware": ulog.msg_info_dict.get("ver_hw", ""),
               "vehicle": kind, "duration_s": float(open_loop.t[-1] - open_loop.t[0]) if len(open_loop.t) else 0.0,
               "rate_loop": {"info": rate_info}, "attitude_loop": {"info": att_info}}
    for c in loops:
        dt = float(np.median(np.diff(c.t))) if len(c.t) > 1 else 0.01
        key = ("attitude_loop" if c is att else "rate_loop")
        sub = "agreement" if c is att else ("open_loop" if c is open_loop else "logged_integral")
        summary[key][sub] = c.metrics(dt)
    return summary, loops


def replay_figure(loops: list[LoopComparison], path, title: str) -> Path:
    """One row per axis, one column per loop: the firmware's output and ours over time."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.5 * len(loops), 7), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(3, len(loops), sharex="col", squeeze=False)
    for j, c in enumerate(loops):
        for k, axis in enumerate(AXES):
            ax = axes[k, j]
            ax.plot(c.t, c.firmware[:, k], lw=0.8, label="PX4 firmware (log)")
            ax.plot(c.t, c.ours[:, k], lw=0.8, alpha=0.8, label="our port (replayed)")
            if k == 0:
                ax.set_title(c.name, fontsize=9)
            ax.set_ylabel(axis)
            if k == 2:
                ax.set_xlabel("time since log start [s]")
        axes[0, j].legend(fontsize=7, loc="upper right")
    fig.suptitle(title, fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def jsonable(x):
    """x with non-finite floats as None and tuples as lists (what json.dumps writes as valid JSON)."""
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def format_summary(summary: dict) -> str:
    lines = [f"{summary['log']}: PX4 {summary['px4']} on {summary['hardware']} ({summary['vehicle']}), "
             f"{summary['duration_s']:.1f} s"]
    for key, subs in (("rate_loop", ("open_loop", "logged_integral")), ("attitude_loop", ("agreement",))):
        for sub in subs:
            m = summary[key].get(sub)
            if m is None:
                continue
            cells = "  ".join(f"{a}: r={m[a]['correlation']:.3f} rms={m[a]['rms_rel']:.2f} lag={m[a]['lag_ms']:+.0f} ms"
                              if m[a].get("verdict", "compared") == "compared" else
                              f"{a}: {m[a]['verdict']}, no correlation ({m[a]['samples']} samples, "
                              f"{100 * m[a].get('landed_share', 0):.0f} % landed)" for a in AXES)
            lines.append(f"  {key.replace('_', ' ')} ({sub.replace('_', ' ')}): {cells}")
        if "skipped" in summary[key]["info"]:
            lines.append(f"  {key.replace('_', ' ')}: skipped ({summary[key]['info']['skipped']})")
    return "\n".join(lines)

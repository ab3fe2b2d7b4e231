"""The compiled trial loop (``pregme._sim``, ``cpp/sim/``): the runner's loop in C++ against MuJoCo's C API.

:func:`pregme.sim.runner.run_trial` sets a trial up in Python (plant, sensors' first samples,
estimator, the controller's reset) and then flies it either with its own Python loop or, for the
registered C++ controllers, with this one: one call that releases the GIL and returns at the end,
at a stop, or at a scripted event's step (grasps and releases are done here in Python, on the same
plant, and the loop goes on).

Same trial, either runner. The loop is the Python one written out term for term; it steps the
plant's own ``MjModel``/``MjData`` (their ``_address``). Why those pointers and not the XML loaded
again in C++: the model is compiled from an XML string and in-memory assets and then changed from
Python before and during the flight (payload placement, grasp welds written into ``eq_data``, a
payload's mass); with one model and one data both sides always see the same thing. The price is
that ``pregme._sim`` must run with the MuJoCo it was compiled against (the structs' layout changes
between releases): :func:`unsupported` checks the versions and refuses on a mismatch. Nothing random is drawn in C++: every number comes from the trial's
SeedSequence streams, drawn here in numpy exactly as the Python sensors would draw them, and is
handed in (the motion-capture schedule, which does not depend on the flight, by running
:meth:`Mocap.capture <pregme.sim.sensors.Mocap.capture>` itself ahead of time; the IMU's and the
encoders' normal rows). The flight itself (state, sensors, commands, stop) is bit-identical to the
Python runner's; a few recorded-only series (``tau``, ``delta_w``, ``ee_vel_rel``,
``ee_acc_rel``, ``T_cmd``, ``tau_cmd``) come from small matrix products that numpy hands to
OpenBLAS, whose run-time-selected kernels sum in their own order, so they agree to rounding
(``tests/test_sim_compiled.py`` states the tolerance).

Covered: every scenario (trajectories, arm profiles and their cross-fades, payloads, the cart,
scripted grasp and release, sensor outages from the sensor settings), the faults in flight
``mocap_dropout``, ``latency_spike``, ``imu_noise``, ``imu_dropout``, ``motor_loss`` and
``joint_stuck`` (tabulated ahead of time on the loop's clocks; the stuck angle is read in flight),
``payload_grab`` and ``payload_release`` (the loop pauses inside the controller tick they act in,
they act here in Python on the same plant, the tick goes on),
every C++ controller
(``pregme``, ``pregme-checked``, ``baseline-2``, ``baseline-3``, ``gme-linear``, ``px4``, ``indi``,
``pregme-flight``, ``pregme-flight-latest``, with any options), any vehicle of N <= 8 rotors
(tilted or not) and k <= 8 arm joints (none included), any rates and recording rate. Not covered (:func:`unsupported` says which, and the Python runner flies the trial):
controllers written in Python (or any object other than
the registered adapters, e.g. a wrapper), a plant other than :class:`~pregme.sim.plant.Plant` itself
(an instrumented subclass), and a ``pregme._sim`` built against another MuJoCo than the one loaded.
"""

from __future__ import annotations

import numpy as np

from pregme.errors import ConfigError
from pregme.sim.mujoco_compat import version_text
from pregme.sim.plant import Plant  # bound at import: a test's substitute for pregme.sim.plant.Plant is no Plant

# Stop codes of cpp/sim/trial.hpp (StopCode).
_RUNNING, _FINISHED, _EVENT_DUE, _BAD_COMMAND, _NON_FINITE, _MUJOCO_WARN = 0, 1, 2, 3, 4, 5
_FLOOR_CONTACT, _TOO_LOW, _TILT, _RATE, _FLYAWAY, _BAD_ARM_REF, _STREAM_END, _FAULT_DUE = 6, 7, 8, 9, 10, 11, 12, 13
_BAD_SHAPE = 14
_PAYLOAD_FAULTS = ("payload_grab", "payload_release")


def _module():
    """``pregme._sim`` if it is built and matches the loaded MuJoCo, else the reason it cannot fly."""
    import mujoco  # loads libmujoco first: _sim finds it by its soname

    try:
        from pregme import _sim
    except ImportError as err:
        return None, f"pregme._sim is not built or does not load ({err})"
    built, loaded = _sim.mujoco_version(), _sim.mujoco_loaded_version()
    if built != loaded or mujoco.mj_version() != loaded:
        return None, (f"pregme._sim was built against MuJoCo {version_text(built)} but "
                      f"{version_text(mujoco.mj_version())} is loaded; reinstall pregme to rebuild it")
    return _sim, ""


def _controller_core(ctrl):
    """(kind, core object) of a registered C++ controller's adapter, or (None, reason)."""
    from pregme.controllers.flight import FlightAdapter
    from pregme.controllers.indi import IndiController
    from pregme.controllers.pregme import PreGMEAdapter
    from pregme.controllers.px4 import Px4Controller

    kinds = {PreGMEAdapter: "pregme", Px4Controller: "px4", IndiController: "indi", FlightAdapter: "flight"}
    kind = kinds.get(type(ctrl))
    if kind is None:
        return None, (f"controller {getattr(ctrl, 'name', type(ctrl).__name__)!r} is not one of the C++ "
                      "controllers (pregme family, px4, indi, pregme-flight)")
    core = ctrl._ctrl._core if kind == "pregme" else ctrl._core
    return kind, core


def unsupported(plant, ctrl, traj) -> str:
    """Why the compiled runner cannot fly this trial (one line), or "" when it can."""
    sim, why = _module()
    if why:
        return why
    if type(plant) is not Plant:  # a subclass may change what a step does; the compiled loop would not see it
        return f"the plant is a {type(plant).__name__}, not a Plant: instrumented plants fly in the Python runner"
    kind, why = _controller_core(ctrl)
    if kind is None:
        return why
    if plant.n_rotors > sim.max_rotors or plant.n_joints > sim.max_arm_joints:  # (kMaxRotors, kMaxArmJoints)
        return (f"the compiled runner flies up to {sim.max_rotors} rotors and {sim.max_arm_joints} arm joints; "
                f"this vehicle has {plant.n_rotors} and {plant.n_joints}")
    try:
        _trajectory_rows(traj)
    except TypeError as err:
        return str(err)
    return ""


def _trajectory_rows(traj) -> np.ndarray:
    """The trajectory's segments as rows of 14 numbers (cpp/sim/references.hpp Segment)."""
    from pregme.scenarios import trajectories as tr

    rows = []
    for seg in traj.segments:
        row = np.zeros(14)
        row[1:4] = seg.start
        if type(seg) in (tr.Hold, tr.Step):
            row[0] = 0
        elif type(seg) is tr.MinJerkMove:
            row[0], row[4:7], row[7] = 1, seg.delta, seg.duration_s
        elif type(seg) in (tr.Cruise, tr.Circle, tr.FigureEight):
            w = seg.warp
            row[10:14] = (w.duration_s, w.ramp_in_s, w.ramp_out_s, w.s_end)
            if type(seg) is tr.Cruise:
                row[0], row[4:7] = 2, seg.velocity
            elif type(seg) is tr.Circle:
                row[0], row[4:7], row[7], row[8] = 3, seg.centre, seg.radius_m, seg.omega
            else:
                row[0], row[7], row[8], row[9] = 4, seg.amp[0], seg.amp[1], seg.omega
        else:
            raise TypeError(f"trajectory segment {type(seg).__name__} is not known to the compiled runner")
        rows.append(row)
    return np.concatenate(rows)


def _arm_rows(arm_schedule) -> np.ndarray:
    """The arm schedule's profiles, flattened (cpp/sim/module.cpp)."""
    out = []
    for prof in arm_schedule.profiles:
        out += [*map(float, prof.q_offset), float(prof.ramp_s), float(len(prof.terms))]
        for s in prof.terms:
            out += [float(s.joint), float(s.amplitude), float(s.omega), float(s.phase)]
    return np.array(out, dtype=float)


def _take_rows(normals, n: int) -> np.ndarray:
    """The next ``n`` draws of a :class:`~pregme.sim.sensors._Normals`, exactly as ``n`` calls would
    give them (same blocks from the same Generator), flattened row by row."""
    parts = []
    need = n
    while need > 0:
        if normals._i >= normals._block:
            normals._buf = normals._rng.standard_normal((normals._block, *normals._shape))
            normals._i = 0
        take = min(need, normals._block - normals._i)
        parts.append(normals._buf[normals._i:normals._i + take])
        normals._i += take
        need -= take
    if not parts:
        return np.zeros(0)
    return np.ascontiguousarray(np.concatenate(parts), dtype=float).reshape(-1)


def _mocap_schedule(mocap, n_steps: int, dt: float, first_step_at):
    """Every capture of the trial ahead of time: the step it is taken at, lost or not, its arrival
    time and its scaled noise. Runs :meth:`Mocap.capture` itself (from a zero position) in the
    runner's order, so it draws exactly what the Python loop would draw; the frames are then cleared."""
    steps, dropped, arrival, noise = [], [], [], []
    zero = np.zeros(3)
    k = first_step_at(mocap.next_capture_s, 0, dt)
    pending = mocap._pending
    while k <= n_steps:
        n_before = len(pending)
        mocap.capture(k * dt, zero)
        steps.append(k)
        if len(pending) > n_before:
            f = pending[-1]
            dropped.append(0.0)
            arrival.append(f.arrival)
            noise.append(f.p_W)  # 0 + sd * n: the noise term itself
        else:
            dropped.append(1.0)
            arrival.append(0.0)
            noise.append(zero)
        k = first_step_at(mocap.next_capture_s, k, dt)
    pending.clear()
    return (np.array(steps, dtype=float), np.array(dropped), np.array(arrival, dtype=float),
            np.ascontiguousarray(np.array(noise, dtype=float).reshape(-1)))


def _fault_tables(faults, n_steps: int, dt: float, ctrl_div: int, imu_div: int, rec_div: int) -> dict:
    """The faults' effects tabulated on the loop's clocks (cpp/sim/trial.hpp): per controller tick
    what FaultInjector.tick and imu_valid give, per IMU sample the burst (its SD and the normals the
    injector's own stream gives, drawn in the same order), per record row FaultInjector.active."""
    from pregme.scenarios.faults import IMU_ACCEL_PER_GYRO_SD

    assert IMU_ACCEL_PER_GYRO_SD == 10.0  # the compiled loop's kAccelPerGyroSd
    fs = faults.faults
    ticks = []
    n_rot, n_jnt = faults.n_rotors, faults.n_joints
    held, fresh = [False] * n_jnt, [False] * n_jnt  # joint held after the tick / its angle taken in this tick
    for j in range(1, n_steps // ctrl_div + 1):
        t = j * ctrl_div * dt
        eff = np.ones(n_rot)
        for f in fs:
            if f.kind == "motor_loss" and f.active(t):
                eff[f.target - 1] *= 1.0 - f.magnitude
        stuck = np.zeros(n_jnt)  # FaultInjector.tick's joint_stuck bookkeeping, in its order
        for f in fs:
            if f.kind == "joint_stuck":
                if f.active(t):
                    if not held[f.target]:
                        held[f.target] = True
                        fresh[f.target] = True
                else:
                    held[f.target] = fresh[f.target] = False
        for j in range(n_jnt):
            stuck[j] = 0.0 if not held[j] else (2.0 if fresh[j] else 1.0)
            fresh[j] = False
        ticks.append(np.concatenate([[float(faults.imu_valid(t))], eff, stuck]))
    bursts = [f for f in fs if f.kind == "imu_noise"]
    burst = []
    if bursts:
        for j in range(1, n_steps // imu_div + 1):
            t = j * imu_div * dt
            sd = sum(f.magnitude for f in bursts if f.active(t))
            n = faults._rng.standard_normal((2, 3)) if sd > 0.0 else np.zeros((2, 3))
            burst.append(np.concatenate([[float(sd)], n.reshape(-1)]))
    record = [faults.active(i * rec_div * dt) for i in range(n_steps // rec_div + 1)]
    return {"fault_tick": np.ascontiguousarray(np.array(ticks, dtype=float).reshape(-1)),
            "imu_burst": np.ascontiguousarray(np.array(burst, dtype=float).reshape(-1)),
            "fault_record": np.array(record, dtype=float), "imu_valid0": bool(faults.imu_valid(0.0))}


def _effects(plant) -> dict:
    """A plant profile's command path and servo state (cpp/sim/trial.hpp PlantEffects)."""
    from pregme.scenarios.plant_effects import ROTOR_THRUST_COEFF
    from pregme.sim import plant as plant_module

    m = plant.model
    rotor_ids = np.arange(m.nu)[plant._rotor_act]
    return {
        "fx_cmd": bool(plant._cmd_effects), "fx_gain0": np.asarray(plant._gain0, float),
        "fx_gain": np.asarray(plant._gain, float), "fx_battery0": float(plant._battery0),
        "fx_sag_per_s": float(plant._sag_per_s), "fx_curve": float(plant._curve),
        "fx_thrust_hover": float(plant._thrust_hover_nominal), "fx_k_thrust": float(ROTOR_THRUST_COEFF),
        "fx_gain_actuator": rotor_ids.astype(float),
        "fx_aero": plant._aero is not None, **_aero_inputs(plant, plant_module),
        "fx_servo": bool(plant._servo), "fx_servo_a": float(plant._servo_a),
        "fx_servo_half": float(plant._servo_half), "fx_servo_q": np.asarray(plant._servo_q, float),
        "fx_servo_qd": np.asarray(plant._servo_qd, float), "fx_servo_out": np.asarray(plant._servo_out, float),
    }


def _aero_inputs(plant, plant_module) -> dict:
    ax = plant._aero
    if ax is None:
        return {}
    rd = ax["rotor_drag"]
    return {"fx_aero_t": float(plant._aero_t), "fx_aero_period": plant_module.AERO_PERIOD_S,
            "fx_rotor_drag": rd is not None, "fx_rotor_drag_k": np.array(rd if rd else (0.0, 0.0, 0.0), dtype=float),
            "fx_rotors_com": np.array(ax["rotors_com"], dtype=float).reshape(-1),
            "fx_frame": np.array(ax["frame"], dtype=float).reshape(-1),
            "fx_dw_points": np.array(ax["dw_points"], dtype=float).reshape(-1),
            "fx_bodies": np.array(ax["bodies"], dtype=float),
            "fx_dw_rotor": np.array(ax["rotors"], dtype=float).reshape(-1), "fx_dw_qcoef": float(ax["dw_qcoef"]),
            "fx_wake_r": plant_module._WAKE_R, "fx_wake_edge": plant_module._WAKE_EDGE,
            "fx_rotor_r2": plant_module._ROTOR_R2, "fx_vh_factor": plant_module._VH_FACTOR}


def wrong_shape_message(ctrl, shape: tuple, n_rotors: int, t: float) -> str:
    """The one line for a controller whose rotor thrusts are not one per rotor (both runners)."""
    name = getattr(ctrl, "name", type(ctrl).__name__)
    return (f"controller {name!r} returned rotor_thrust_N of shape {shape} at t={t:.3f} s; expected "
            f"({n_rotors},): one thrust per rotor of this vehicle, in its rotor order")


def _finite_stream(name: str, arr: np.ndarray) -> None:
    if not np.all(np.isfinite(arr)):
        i = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ConfigError(f"{name}[{i}]={float(arr[i])!r}: a pre-drawn random stream must be finite")


def fly(*, plant, ctrl, sc, cfg, faults, traj, arm_schedule, mocap, imu, enc, est, sd, events, manoeuvres, rec,
        object_names, n_steps, dt, divisors, first_step_at, limits) -> tuple[str, str, int, int, dict]:
    """Fly the trial set up by the runner; fills ``rec``. Returns
    ``(status name, message, recorded rows, steps done, info)``; the status names those of
    :class:`~pregme.sim.runner.ExitStatus`."""
    import math

    sim, why = _module()
    if sim is None:
        raise ConfigError(why)
    kind, core = _controller_core(ctrl)
    if kind is None:
        raise ConfigError(core)
    arm_div, imu_div, ctrl_div, rec_div = divisors
    m = plant.model
    vinfo = plant.vehicle_info
    k_steps, dropped, arrival, noise = _mocap_schedule(mocap, n_steps, dt, first_step_at)
    imu_rows = _take_rows(imu._noise, n_steps // imu_div)
    enc_rows = _take_rows(enc._noise, n_steps // ctrl_div)
    for name, arr in (("imu_rows", imu_rows), ("enc_rows", enc_rows), ("mocap_noise", noise),
                      ("mocap_arrival", arrival)):
        _finite_stream(name, arr)
    floor = np.array([m.geom(i).name == "floor" for i in range(m.ngeom)], dtype=float)
    base_root = int(m.body_rootid[m.body("base").id])
    vehicle_geoms = np.array([int(m.body_rootid[m.geom_bodyid[i]]) == base_root for i in range(m.ngeom)], dtype=float)

    def idx(a):
        a = np.arange(a.start, a.stop) if isinstance(a, slice) else np.asarray(a)
        return np.asarray(a, dtype=float)

    act_adr = m.actuator_actadr
    rotor_act = act_adr[idx(plant._rotor_act).astype(int)]
    esc = vinfo.esc_omega_min_ratio
    axes = plant._rotor_axis_B
    c = {
        "n_rotors": plant.n_rotors, "n_joints": plant.n_joints,
        "tilted": axes is not None, "axis_down": np.zeros(0) if axes is None else -np.ascontiguousarray(axes[:, 2]),
        "base_body": plant._base, "ee_site": -1 if plant._ee_site is None else plant._ee_site,
        "ee_body": -1 if plant._ee_body is None else plant._ee_body,
        "qadr": idx(plant._qadr), "dadr": idx(plant._dadr), "rotor_ctrl": idx(plant._rotor_act),
        "rotor_act": rotor_act.astype(float), "rotor_actuator": idx(plant._rotor_act),
        "joint_ctrl": idx(plant._joint_act), "ff_ctrl": idx(plant._ff_act),
        "kd": np.asarray(plant._kd, dtype=float), "jrange_lo": plant._jrange_lo.astype(float),
        "jrange_hi": plant._jrange_hi.astype(float), "thrust_lo": np.asarray(plant._thrust_lo, float),
        "thrust_hi": np.asarray(plant._thrust_hi, float), "lag_asymmetric": bool(plant._lag_asymmetric),
        "mass_total": float(vinfo.mass_total_kg), "inertia": np.ascontiguousarray(plant._I, dtype=float).reshape(-1),
        "inertia_inv": np.ascontiguousarray(plant._I_inv, dtype=float).reshape(-1),
        "torque_map": np.ascontiguousarray(plant._torque_map, dtype=float).reshape(-1),
        "floor_geom": floor, "vehicle_geom": vehicle_geoms,
        "object_root_body": np.array([int(m.body_rootid[plant._objects[n][1]]) for n in object_names], dtype=float),
        "crash_height_m": float(limits.crash_height_m),
        "cos_tilt_min": math.cos(math.radians(limits.max_tilt_deg)),
        "max_rate_rad_s": float(limits.max_rate_rad_s), "flyaway_err_m": float(limits.flyaway_err_m),
        "dt": dt, "n_steps": int(n_steps), "arm_div": arm_div, "imu_div": imu_div, "ctrl_div": ctrl_div,
        "rec_div": rec_div, "yaw": float(sc.yaw_rad), "manoeuvres": np.array(manoeuvres, dtype=float),
        "k_event": first_step_at(events[0].t_s, -1, dt) if events else n_steps + 1,
        "segments": _trajectory_rows(traj), "segment_starts": np.array(traj._starts, dtype=float),
        "final_p": np.asarray(traj._final, dtype=float),
        "arm_starts": np.array(arm_schedule.starts, dtype=float), "arm_shift": float(arm_schedule.shift),
        "arm_profiles": _arm_rows(arm_schedule),
        "mocap_step": k_steps, "mocap_dropped": dropped, "mocap_arrival": arrival, "mocap_noise": noise,
        "mocap_max_age_s": float(cfg.mocap_max_age_s), "mocap_latest_stamp": float(mocap.latest.stamp),
        "mocap_latest_arrival": float(mocap.latest.arrival), "mocap_latest_p": np.asarray(mocap.latest.p_W, float),
        "imu_rows": imu_rows, "gyro_sd": float(cfg.gyro_noise_sd_rad_s), "accel_sd": float(cfg.accel_noise_sd_mps2),
        "att_phi": float(imu._att_phi), "att_drive": float(imu._att_drive),
        "gyro_bias": np.asarray(imu.gyro_bias, float), "att_err": np.asarray(imu.att_err, float),
        "imu_gyro": np.asarray(imu.gyro, float), "imu_accel": np.asarray(imu.accel, float),
        "imu_q": np.asarray(imu.q_WB, float), "imu_stamp": float(imu.stamp),
        "enc_rows": enc_rows, "joint_pos_sd": float(cfg.joint_pos_noise_sd_rad),
        "joint_vel_sd": float(cfg.joint_vel_noise_sd_rad_s),
        "est_q_acc": est.q_acc, "est_r_pos": est.r_pos, "est_delay_s": est.delay_s,
        "est_g_n": np.asarray(est.g_n, float), "est_t_fused": est._t_fused, "est_t_state": est._t_state,
        "est_t_imu": est._t_imu, "est_p": np.asarray(est._p, float), "est_v": np.asarray(est._v, float),
        "est_P": np.array(est._P, dtype=float), "est_p_W": np.asarray(est.p_W, float),
        "est_v_W": np.asarray(est.v_W, float), "est_buffered": len(est._buf),
        "joint_pos0": np.asarray(sd.joint_pos, float), "joint_vel0": np.asarray(sd.joint_vel, float),
        "joint_ref0": np.asarray(plant._q_ref, float),
        "controller_kind": kind, "esc_thrust_min": float(vinfo.thrust_min_N), "esc_thrust_max": float(vinfo.thrust_max_N),
        "esc_has_ratio": esc is not None, "esc_ratio": 0.0 if esc is None else float(esc),
    }
    c["tau_up_i"] = np.asarray(plant._tau_up, dtype=float)
    c["tau_down_i"] = np.asarray(plant._tau_down, dtype=float)
    if not plant.effects.is_ideal:
        c |= _effects(plant)
    if imu.vibration is not None:
        c["imu_vib"] = np.ascontiguousarray(imu.vibration[imu.n_samples:], dtype=float).reshape(-1)
        _finite_stream("imu_vib", c["imu_vib"])
    if kind in ("px4", "flight"):
        c["wrench"] = np.ascontiguousarray(ctrl._wrench, dtype=float).reshape(-1)
        c["last_thrust"] = np.asarray(ctrl._last, dtype=float)
    if kind == "flight":
        c |= {"flight_yaw_prev": float(ctrl._yaw_prev), "flight_yaw_rate": float(ctrl._yaw_rate),
              "flight_t_pos": float(ctrl._t_pos), "flight_joints_last": np.asarray(ctrl._joints_last, float)}
    if faults is not None:
        c |= _fault_tables(faults, n_steps, dt, ctrl_div, imu_div, rec_div)
        _finite_stream("imu_burst", c["imu_burst"])
    object_series = [rec[f"obj_{n}_{key}"] for n in object_names for key in ("p", "q", "held")]
    trial = sim.Trial()
    trial.setup(m, plant.data, c, rec, object_series, core)

    def held_index():
        return object_names.index(plant.attached) if plant.attached in object_names else -1

    # Payload faults (FaultInjector.tick's grab and release): at the first controller tick at or
    # after their start the loop pauses inside the tick, they act here on the same plant, it goes on.
    payload_faults = [] if faults is None else [(i, f) for i, f in enumerate(faults.faults) if f.kind in _PAYLOAD_FAULTS]

    def next_fault_tick() -> int:
        ks = []
        for i, f in payload_faults:
            if i in faults._done:
                continue
            j = max(1, math.ceil(f.t_s / (ctrl_div * dt)) - 1)
            while j * ctrl_div * dt < f.t_s:  # the first tick with t >= t_s, as FaultInjector.tick tests
                j += 1
            ks.append(j * ctrl_div)
        return min(ks) if ks else n_steps + 1

    trial.set_event(c["k_event"], held_index())
    trial.set_fault_event(next_fault_tick(), held_index())
    status, message = "OK", ""
    code = trial.start()
    while code in (_RUNNING, _EVENT_DUE, _FAULT_DUE):
        if code == _FAULT_DUE:
            t = trial.k * dt
            for i, f in payload_faults:  # in the injector's order, as its tick() does them
                if i not in faults._done and t >= f.t_s:
                    faults._done.add(i)
                    plant.release() if f.kind == "payload_release" else faults._grab(f)
            trial.set_fault_event(next_fault_tick(), held_index())
        elif code == _EVENT_DUE:
            t_prev = trial.k * dt
            while events and events[0].t_s <= t_prev + 1e-9:
                ev = events.pop(0)
                try:
                    plant.attach(ev.object) if ev.action == "attach" else plant.release()
                except ConfigError as err:
                    status, message = "DIVERGED", f"{ev.action} at t={ev.t_s:g} s failed: {err}"
                    break
            if status != "OK":
                break
            trial.set_event(first_step_at(events[0].t_s, trial.k, dt) if events else n_steps + 1, held_index())
        code = trial.run()
    t = trial.t_stop
    if code == _BAD_SHAPE:
        raise ConfigError(wrong_shape_message(ctrl, (int(trial.index),), plant.n_rotors, t))
    if code == _BAD_COMMAND:
        f = np.array(trial.bad_thrust)
        status, message = "NAN", f"controller returned rotor_thrust_N={f!r} at t={t:.3f} s"
    elif code == _NON_FINITE:
        status, message = "NAN", f"non-finite state at t={t:.3f} s"
    elif code == _MUJOCO_WARN:
        status, message = "NAN", f"MuJoCo found a non-finite or huge state by t={t:.3f} s"
    elif code == _FLOOR_CONTACT:
        status, message = "CRASHED", f"vehicle part {m.geom(int(trial.index)).name!r} touched the floor at t={t:.3f} s"
    elif code == _TOO_LOW:
        status, message = "CRASHED", f"base {trial.value:.3f} m above the ground at t={t:.3f} s"
    elif code == _TILT:
        status, message = "DIVERGED", f"tilt beyond {limits.max_tilt_deg:g} deg at t={t:.3f} s"
    elif code == _RATE:
        status, message = "DIVERGED", f"body rate {trial.value:.1f} rad/s at t={t:.3f} s"
    elif code == _FLYAWAY:
        status, message = "FLYAWAY", f"{trial.value:.2f} m from the reference at t={t:.3f} s"
    elif code == _BAD_ARM_REF:
        plant.set_arm_reference(*arm_schedule.reference(t))  # raises the Python runner's ConfigError
        raise ConfigError(f"arm reference at t={t:.3f} s rejected")
    elif code == _STREAM_END:
        raise RuntimeError(f"compiled runner: a pre-drawn random stream ran out at t={t:.3f} s (a bug)")
    # The plant as the Python loop would leave it (truth and joint reference of the last step).
    plant._q_ref = np.array(trial.joint_ref)
    plant._stepped = plant._stepped or trial.k > 0
    plant._truth = None
    n_cap = int(trial.mocap_captures)
    info = {"mocap_frames": n_cap, "mocap_dropped": int(dropped[:n_cap].sum())}
    return status, message, int(trial.i_rec), int(trial.k), info

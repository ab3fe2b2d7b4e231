"""px4, indi and pregme-flight respect the sensors' validity flags (``SensorData.mocap_valid``, the
motion-capture age, ``imu_valid``): a stale position freezes the position loop and holds its
output, an invalid IMU holds the command, the status word says so (bits 1 << 10 and 1 << 11, as the
PreGME core's), and fault-free runs are unchanged."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pregme.controllers.base import Reference, SensorData
from pregme.controllers.registry import make_controller
from pregme.errors import ConfigError
from pregme.experiments.faults import STALE_BITS
from reference_pregme import paper_like_vehicle

VEHICLE = paper_like_vehicle()
HOVER_P = np.array([0.0, 0.0, -1.5])
POSITION_STALE, IMU_INVALID = 1 << 10, 1 << 11
BASELINES = ("px4", "indi", "pregme-flight")


def hover_sensors(t, *, p=HOVER_P, v=(0.0, 0.0, 0.0), stamp=None, mocap_new=True, mocap_valid=True,
                  imu_valid=True, q=(1.0, 0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0), accel=(0.0, 0.0, -9.81)):
    """Level hover at rest (what the sensors of a hovering vehicle report, noise-free)."""
    return SensorData(t=t, p_W=np.asarray(p, float), v_W=np.asarray(v, float), q_WB=np.asarray(q, float),
                      omega_B=np.asarray(omega, float), accel_B=np.asarray(accel, float), joint_pos=np.zeros(6),
                      joint_vel=np.zeros(6), mocap_stamp=t if stamp is None else stamp, mocap_new=mocap_new,
                      mocap_valid=mocap_valid, imu_valid=imu_valid)


def hovering(name, **options):
    """A controller after 0.5 s of steady hover at its setpoint; returns (ctrl, ref, t, dt, command)."""
    ctrl = make_controller(name, VEHICLE, **options)
    dt = 1.0 / ctrl.rate_hz
    ref = Reference(p_W=HOVER_P.copy())
    ctrl.reset(hover_sensors(0.0), ref)
    n = int(round(0.5 / dt))
    for k in range(1, n + 1):
        cmd = ctrl.update(hover_sensors(k * dt, mocap_new=k % max(1, int(round(0.01 / dt))) == 0), ref, dt)
    return ctrl, ref, n * dt, dt, cmd


def fly_dropout(name, *, report_flags: bool):
    """0.3 s of motion-capture dropout in hover, then 0.1 s of normal samples again.

    During the dropout the position is the last frame's and the velocity estimate drifts (dead
    reckoning, to 0.5 m/s north and down): what an onboard estimator without position aiding
    reports. ``report_flags=False`` is the counterfactual: the same data, flagged valid and fresh.

    Returns (command before, commands during, commands after, status words during, after).
    """
    ctrl, ref, t0, dt, before = hovering(name)
    during, after, st_during, st_after = [], [], [], []
    n = int(round(0.3 / dt))
    for k in range(1, n + 1):
        t = t0 + k * dt
        drift = 0.5 * k / n
        s = hover_sensors(t, v=(drift, 0.0, drift), stamp=t0 if report_flags else t, mocap_new=False,
                          mocap_valid=not report_flags)
        cmd = ctrl.update(s, ref, dt)
        during.append(cmd.rotor_thrust_N)
        st_during.append(cmd.log["status"])
    for k in range(1, int(round(0.1 / dt)) + 1):
        cmd = ctrl.update(hover_sensors(t0 + 0.3 + k * dt), ref, dt)
        after.append(cmd.rotor_thrust_N)
        st_after.append(cmd.log["status"])
    return before.rotor_thrust_N, np.array(during), np.array(after), st_during, st_after


@pytest.mark.parametrize("name", BASELINES)
def test_mocap_dropout_in_hover_holds_the_command_and_flags_it(name):
    before, during, after, st_during, st_after = fly_dropout(name, report_flags=True)
    assert all(s & POSITION_STALE for s in st_during)
    assert not any(s & POSITION_STALE for s in st_after)
    assert np.all(np.isfinite(during)) and np.all(np.isfinite(after))
    # No wind-up: the command during and after the dropout stays at the hover command (N per rotor).
    assert np.max(np.abs(during - before)) < 1e-6
    assert np.max(np.abs(after - before)) < 1e-6


@pytest.mark.parametrize("name", ["px4", "indi"])
def test_without_the_flags_the_same_dropout_moves_the_command(name):
    # The counterfactual of the test above (the pre-validity behaviour): the position loop runs on
    # the frozen position and the drifting velocity, and the command leaves hover. (pregme-flight
    # ran its position cycle on new samples only, so it held through a dropout before too; what
    # changed there is the resume, next test.)
    before, during, after, st_during, _ = fly_dropout(name, report_flags=False)
    assert not any(s & POSITION_STALE for s in st_during)
    assert np.max(np.abs(np.vstack([during, after]) - before)) > 0.05


def test_flight_resumes_after_a_dropout_without_an_observer_jump():
    # The vehicle drifted 5 cm during a 0.3 s dropout. Flagged, the cascade ESO is re-based and v̂,
    # Δ̂_v carry on; seen only as missing samples (before validity handling), they jump. Observer
    # gains 200x the v1.13 port's (whose CESO is so slow that the jump is ~1e-5 m/s² there).
    def resume(report_flags):
        ctrl, ref, t0, dt, _ = hovering("pregme-flight", L1=[2.0] * 3, L2=[2.0] * 3)
        ctrl.update(hover_sensors(t0 + dt), ref, dt)
        held = np.array(ctrl._core.position_eso_state()[2:4])  # v̂ (m/s), Δ̂_v (m/s²)
        n = int(round(0.3 / dt))
        for k in range(2, n + 2):
            t = t0 + k * dt
            cmd = ctrl.update(hover_sensors(t, stamp=t0 if report_flags else t, mocap_new=False,
                                            mocap_valid=not report_flags), ref, dt)
            assert bool(cmd.log["status"] & POSITION_STALE) == report_flags
        ctrl.update(hover_sensors(t0 + (n + 2) * dt, p=HOVER_P + [0.05, 0.0, 0.0]), ref, dt)
        return held, np.array(ctrl._core.position_eso_state()[2:4])

    held, flagged = resume(True)
    _, unflagged = resume(False)
    assert np.max(np.abs(flagged - held)) < 1e-3   # as if the vehicle had not moved: it hovered
    assert np.max(np.abs(unflagged - held)) > 0.1  # the jump the re-basing removes


@pytest.mark.parametrize("name", BASELINES)
def test_a_sample_older_than_the_age_limit_is_stale_even_if_flagged_valid(name):
    ctrl, ref, t0, dt, before = hovering(name)
    ok = ctrl.update(hover_sensors(t0 + dt, stamp=t0 + dt - 0.099, mocap_new=False), ref, dt)
    assert not ok.log["status"] & POSITION_STALE
    old = ctrl.update(hover_sensors(t0 + 2 * dt, p=HOVER_P + 1.0, stamp=t0 + 2 * dt - 0.101), ref, dt)
    assert old.log["status"] & POSITION_STALE
    np.testing.assert_allclose(old.rotor_thrust_N, before.rotor_thrust_N, atol=1e-6)


@pytest.mark.parametrize("name", BASELINES)
def test_imu_invalid_window_holds_the_command_and_never_gives_a_nan(name):
    ctrl, ref, t0, dt, last = hovering(name)
    n = int(round(0.1 / dt))
    for k in range(1, n + 1):
        s = hover_sensors(t0 + k * dt, q=(math.nan, 0, 0, 0), omega=(math.inf, math.nan, 0.0),
                          accel=(math.nan, 0, 0), imu_valid=False, mocap_new=k % 3 == 0)
        cmd = ctrl.update(s, ref, dt)
        assert np.all(np.isfinite(cmd.rotor_thrust_N))
        assert cmd.log["status"] & IMU_INVALID
        np.testing.assert_array_equal(cmd.rotor_thrust_N, last.rotor_thrust_N)
    # Back in the same hover: the command resumes where it was (the derivative restart after a
    # gap with a changed rate is in the C++ tests).
    back = ctrl.update(hover_sensors(t0 + (n + 1) * dt), ref, dt)
    assert not back.log["status"] & IMU_INVALID
    np.testing.assert_allclose(back.rotor_thrust_N, last.rotor_thrust_N, atol=1e-6)


@pytest.mark.parametrize("name", BASELINES)
def test_max_position_age_option_is_checked(name):
    with pytest.raises(ConfigError, match="max_position_age_s"):
        make_controller(name, VEHICLE, max_position_age_s=0.0)
    ctrl = make_controller(name, VEHICLE, max_position_age_s=0.5)
    assert ctrl.params.max_position_age == 0.5


@pytest.mark.parametrize("name", BASELINES)
def test_a_mocap_dropout_in_closed_loop_is_flagged_and_flown_through(name):
    from pregme.scenarios.faults import make_fault
    from pregme.scenarios import load_scenario
    from pregme.sim.runner import run_trial
    import dataclasses

    sc = load_scenario("setpoint")
    sc = dataclasses.replace(sc, faults=(make_fault("test", "mocap_dropout", 3.0, 0.3),))
    r = run_trial(sc, name, seed=0, duration_s=4.0)
    assert r.status.name == "OK"
    t, st = r.series["t"], np.nan_to_num(r.series["ctrl_status"]).astype(np.int64)
    # Stale from the frame age passing 0.1 s (the last frame is taken just before 3.0 s) to the
    # first frame after the outage (taken at 3.3 s, arriving ~20 ms later).
    assert np.all(st[(t > 3.12) & (t < 3.3)] & POSITION_STALE)
    assert not np.any(st[(t < 3.0) | (t > 3.4)] & POSITION_STALE)
    assert np.all(st & STALE_BITS == st & (POSITION_STALE | IMU_INVALID))  # the faults table reads these
    assert np.all(np.isfinite(r.series["rotor_cmd"][1:]))


# ---------------------------------------------------------------- fault-free runs are unchanged

DROPPED = {7, 8, 20, 33, 34, 35, 51}  # frames never delivered (at most 3 in a row: age <= 0.06 s)


def open_loop_commands(name, seconds=0.8, seed=3):
    """Commands for a fixed noisy sensor sequence with dropped frames (``mocap_new`` False,
    ``mocap_valid`` True, as the simulated sensors report a lost frame) and a setpoint step."""
    rng = np.random.default_rng(seed)
    ctrl = make_controller(name, VEHICLE)
    dt = 1.0 / ctrl.rate_hz
    n = int(round(seconds / dt))

    def pos(t):
        return HOVER_P + np.array([0.02 * math.sin(3.0 * t), -0.015 * math.sin(2.0 * t), 0.01 * math.cos(4.0 * t)])

    def vel(t):
        return np.array([0.06 * math.cos(3.0 * t), -0.03 * math.cos(2.0 * t), -0.04 * math.sin(4.0 * t)])

    def sensors(t, stamp, new):
        a = 0.01 * math.sin(5.0 * t)
        q = np.array([math.cos(a / 2), math.sin(a / 2), 0.0, 0.0])
        return SensorData(t=t, p_W=pos(stamp) + 4e-4 * rng.standard_normal(3),
                          v_W=vel(t) + 3e-3 * rng.standard_normal(3), q_WB=q,
                          omega_B=np.array([0.05 * math.cos(5.0 * t), 0.0, 0.0]) + 2e-3 * rng.standard_normal(3),
                          accel_B=np.array([0.0, 0.0, -9.81]) + 0.03 * rng.standard_normal(3),
                          joint_pos=np.zeros(6), joint_vel=np.zeros(6), mocap_stamp=stamp, mocap_new=new)

    ref = Reference(p_W=HOVER_P.copy(), new_manoeuvre=True)
    ctrl.reset(sensors(0.0, 0.0, True), ref)
    out = np.empty((n, 4))
    stamp, delivered = 0.0, 0
    for k in range(1, n + 1):
        t = k * dt
        new = False
        while (delivered + 1) * 0.01 + 0.02 <= t + 1e-9:  # frames every 10 ms, 20 ms latency
            delivered += 1
            if delivered not in DROPPED:
                stamp, new = delivered * 0.01, True
        p_sp = HOVER_P + (np.array([0.1, 0.0, -0.05]) if t >= 0.3 else 0.0)
        out[k - 1] = ctrl.update(sensors(t, stamp, new), Reference(p_W=p_sp, new_manoeuvre=abs(t - 0.3) < 0.5 * dt),
                                 dt).rotor_thrust_N
    return out


# Recorded with the controllers before validity handling existed (commit a1d0333), N per rotor:
# {tick index: rotor thrusts}, and the sum over every tick.
BEFORE = {
    "px4": ({100: [19.801811579672997, 18.97255941021793, 19.524563574727164, 19.347296620914086],
             400: [19.379046903239104, 19.650872769139436, 19.311705308593165, 19.75513189503917],
             799: [18.947095885770008, 20.66036267128659, 19.624704977871655, 20.138407976452484]},
            62405.58109120446),
    "indi": ({50: [20.321120234011612, 18.154801289557895, 21.427013787580993, 18.637980118206663],
              200: [19.781771349994294, 20.105153161251764, 21.95180228427717, 18.248629894611554],
              399: [13.844275801756812, 32.112721132054276, 20.818700825855586, 25.88500254370095]},
             32632.043831134466),
    "pregme-flight": ({25: [20.85098217584084, 18.14136773096958, 21.818879740185583, 17.282494140701022],
                       100: [17.658155350810816, 23.33527471858457, 19.00681561845456, 21.88844452918819],
                       199: [13.864140419156755, 28.11887770817433, 16.937935800491427, 24.835992142212895]},
                      16068.887130322903),
    "pregme-flight-latest": ({25: [21.483164276022425, 17.294356517520896, 22.078604304575776, 16.76917615435054],
                              100: [17.6412428488812, 21.42265027180962, 18.601155085843494, 20.43199625307448],
                              199: [13.997739168866406, 25.65058218337099, 16.055009995479008, 23.485972111307486]},
                             15594.470198558925),
}


@pytest.mark.parametrize("name", sorted(BEFORE))
def test_fault_free_commands_are_those_recorded_before_validity_handling(name):
    # Bit-identical on the recording machine; the 1e-12 relative tolerance only allows for another
    # compiler's floating-point contraction, far below any change of logic.
    samples, total = BEFORE[name]
    c = open_loop_commands(name)
    for k, f in samples.items():
        np.testing.assert_allclose(c[k], f, rtol=1e-12, atol=0.0)
    assert c.sum() == pytest.approx(total, rel=1e-12)

"""The plant profile's effects (pregme.scenarios.plant_effects), each against its analytic case."""

from __future__ import annotations

import math
import mujoco
import numpy as np
import pytest
from scipy import signal, stats

from pregme.cli import main
from pregme.errors import ConfigError
from pregme.scenarios.plant_effects import (AIR_DENSITY, MAGNITUDES, ROTOR_RADIUS_M, ROTOR_THRUST_COEFF,
                                            induced_velocity, lab_prior, load_plant, make_effects)
from pregme.scenarios.sensors import SensorConfig
from pregme.sim import sensors as sensors_mod
from pregme.sim.plant import Plant
from pregme.sim.runner import run_trial


def test_every_magnitude_has_a_prior_inside_its_range_and_a_source():
    for key, m in MAGNITUDES.items():
        assert m.lo <= m.prior <= m.hi, key
        assert m.source and m.unit, key


def test_ideal_is_every_effect_off():
    ideal = load_plant("ideal")
    assert ideal.is_ideal and all(v == 0.0 for v in ideal.as_dict().values())
    assert load_plant(None) == ideal


def test_induced_velocity_is_momentum_theory():
    T = 20.0
    v_h = math.sqrt(T / (2.0 * AIR_DENSITY * math.pi * ROTOR_RADIUS_M**2))
    assert induced_velocity(T, 1e-9) == pytest.approx(v_h, rel=1e-6)          # at the disc
    assert induced_velocity(T, 100.0) == pytest.approx(2.0 * v_h, rel=1e-4)   # far wake: twice
    assert induced_velocity(T, ROTOR_RADIUS_M) == pytest.approx(v_h * (1 + 1 / math.sqrt(2)))
    assert induced_velocity(T, -0.1) == 0.0                                   # above the disc


def _plant(**effects) -> Plant:
    return Plant(payload=None, effects=make_effects(effects, name="test"))


def test_downwash_force_on_a_point_under_a_rotor():
    plant = _plant(downwash_cd=1.2)
    m, d = plant.model, plant.data
    ax = plant._aero
    pts, rotors, qcoef = ax["dw_points"], ax["rotors"], ax["dw_qcoef"]
    assert qcoef == pytest.approx(0.5 * AIR_DENSITY * 1.2)
    mujoco.mj_forward(m, d)
    b, g = pts[0][0], pts[0][1]
    z = 0.3  # m below rotor 1's disc, on its axis
    R = d.xmat[plant._base].reshape(3, 3)
    target = d.xpos[plant._base] + R @ (np.array(rotors[0]) - [0.0, 0.0, z])
    off = d.geom_xmat[g].reshape(3, 3).T @ (target - d.geom_xpos[g])
    area = 0.01
    plant._aero = ax | {"dw_points": [(b, g, *off, area)], "bodies": [b]}
    plant._apply_aero()
    thrust = float(plant._thrust[0])
    v = induced_velocity(thrust, z)
    f = d.xfrc_applied[b]
    assert f[2] == pytest.approx(-qcoef * area * v * v, rel=1e-9)  # down (MuJoCo z up, level base)
    assert abs(f[0]) < 1e-12 and abs(f[1]) < 1e-12
    # outside every wake: nothing
    plant._aero = ax | {"dw_points": [(b, g, *(off + d.geom_xmat[g].reshape(3, 3).T @ (R @ [0.0, 0.0, 1.0])), area)],
                        "bodies": [b]}
    plant._apply_aero()
    assert not d.xfrc_applied[b].any()


def _aero_wrench(plant, v_mj, w_body=(0.0, 0.0, 0.0)):
    """xfrc_applied after a command with the base moving at v_mj (MuJoCo world) and w_body."""
    d = plant.data
    d.qvel[:] = 0.0
    d.qvel[0:3] = v_mj
    d.qvel[3:6] = w_body
    mujoco.mj_forward(plant.model, d)
    plant._aero_t = -math.inf  # recompute now (at most every AERO_PERIOD_S otherwise)
    plant.set_rotor_commands(plant._thrust.copy())
    return d.xfrc_applied.copy()


def test_rotor_drag_opposes_airspeed_and_grows_with_it():
    k_d, k_z, lever = 1.4e-3, 2.7e-3, 0.065
    plant = _plant(rotor_drag_kd=k_d, rotor_drag_kz=k_z, flapping_lever_m=lever)
    base = plant._base
    omega = np.sqrt(plant._thrust / ROTOR_THRUST_COEFF)  # each rotor's speed at the thrust applied
    f = [_aero_wrench(plant, [v, 0.0, 0.0])[base] for v in (0.5, 1.0)]
    # level base, forward airspeed v (MuJoCo x = FLU forward): H = -k_d omega v per rotor
    assert f[0][0] == pytest.approx(-k_d * omega.sum() * 0.5, rel=1e-12)
    np.testing.assert_allclose(f[1], 2.0 * f[0], rtol=1e-12, atol=1e-15)  # linear in the airspeed
    # the flapping lever: the nose pitches up (FLU: torque about -y) flying forward, by
    # sum_i (z_i + lever) H_i about the centre of mass
    rz = np.array([r[2] for r in plant._aero["rotors_com"]])
    assert f[1][4] == pytest.approx(np.sum((rz + lever) * (-k_d * omega * 1.0)), rel=1e-12)
    assert f[1][4] < 0.0
    up = _aero_wrench(plant, [0.0, 0.0, 1.0])[base]  # climbing: the rotors lose thrust, -k_z omega v_z
    assert up[2] == pytest.approx(-k_z * omega.sum(), rel=1e-12)


def test_frame_drag_is_quadratic_in_airspeed():
    plant = _plant(frame_drag_cd=1.0)
    frame = dict(plant._aero["frame"])
    assert set(frame) >= {plant._base} and len(frame) >= 8  # the base and every arm body
    f = [_aero_wrench(plant, [v, 0.0, 0.0]) for v in (0.5, 1.0)]
    total = [sum(fw[b][0] for b in frame) for fw in f]
    assert total[0] == pytest.approx(-sum(frame.values()) * 0.25, rel=1e-9)  # every body moves at v
    assert total[1] == pytest.approx(4.0 * total[0], rel=1e-9)
    # MuJoCo's inertia-box drag of the base, the same box, as a cross-check of the area
    ref = _plant()
    ref.model.opt.density = AIR_DENSITY
    d = ref.data
    d.qvel[:] = 0.0
    d.qvel[0] = 1.0
    mujoco.mj_forward(ref.model, d)
    assert abs(total[1]) == pytest.approx(abs(d.qfrc_fluid[0]), rel=0.5)


def test_vibration_spectrum_peaks_at_blade_pass_of_the_rotor_speed_flown():
    plant = Plant(payload="staff", effects=lab_prior())
    f_rot = plant.rotor_hz()
    hover = plant._thrust.sum() / 4.0
    assert f_rot.mean() == pytest.approx(math.sqrt(hover / ROTOR_THRUST_COEFF) / (2 * math.pi), rel=0.05)
    eff = make_effects({"vibration_accel_mps2": 2.0, "vibration_gyro_rad_s": 0.1, "imu_cutoff_hz": 30.0})
    fr = f_rot.mean() * np.array([0.985, 0.995, 1.005, 1.015])  # four rotors a little apart, as flown
    rng = np.random.default_rng(0)
    _, raw = sensors_mod.raw_vibration(eff, rng, 8.0, fr)
    fs = sensors_mod.VIBRATION_RATE_HZ
    freq, psd = signal.welch(raw[:, 3], fs=fs, nperseg=4096)
    peak = freq[np.argmax(psd)]
    assert min(abs(peak - 2.0 * fr)) < 2 * fs / 4096  # a blade-pass line (two blades), not the rotor's
    assert np.sqrt(np.mean(raw[:, 3] ** 2)) == pytest.approx(2.0, rel=0.1)
    # the onboard filter: the blade-pass line attenuated as a 2nd-order Butterworth says
    b, a = sensors_mod.imu_filter(30.0)
    filt = signal.lfilter(b, a, raw, axis=0)
    _, psd_f = signal.welch(filt[:, 3], fs=fs, nperseg=4096)
    k = np.argmax(psd)
    gain = math.sqrt(psd_f[k] / psd[k])
    assert gain == pytest.approx(1.0 / math.sqrt(1.0 + (peak / 30.0) ** 4), rel=0.15)


def test_imu_vibration_is_the_raw_signal_through_the_filter():
    eff = make_effects({"vibration_accel_mps2": 2.0, "vibration_gyro_rad_s": 0.1, "imu_cutoff_hz": 30.0})
    fr = np.array([60.0, 60.7, 61.3, 62.0])
    n, period = 400, 0.004
    fast = sensors_mod.imu_vibration(eff, np.random.default_rng(4), n, period, fr)
    fs = sensors_mod.VIBRATION_RATE_HZ
    _, raw = sensors_mod.raw_vibration(eff, np.random.default_rng(4), (n - 1) * period + 1.0, fr)
    b, a = sensors_mod.imu_filter(30.0)
    slow = signal.lfilter(b, a, raw, axis=0)[int(fs) + np.arange(n) * int(period * fs)]
    np.testing.assert_allclose(fast, slow, atol=1e-9 * 2.0)


def test_link_latency_histogram_matches_its_lognormal():
    link = make_effects({"link_latency_median_s": 0.004, "link_latency_log_sd": 0.8})
    cfg = SensorConfig(mocap_rate_hz=1.0, mocap_drop_prob=0.0)  # frames far apart: the FIFO never binds
    mocap = sensors_mod.Mocap(cfg, np.random.default_rng(1), link=link)
    for k in range(4000):
        mocap.capture(float(k), np.zeros(3))
    lat = np.array([f.arrival - f.stamp for f in mocap._pending])
    x = lat - (cfg.mocap_latency_s - 0.004)  # the Wi-Fi part, lognormal(median 4 ms, log-SD 0.8)
    assert np.median(lat) == pytest.approx(cfg.mocap_latency_s, abs=3e-4)
    res = stats.kstest(x, stats.lognorm(s=0.8, scale=0.004).cdf)
    assert res.pvalue > 0.01
    assert not stats.kstest(x, stats.lognorm(s=0.4, scale=0.004).cdf).pvalue > 0.01  # the test can fail


def test_link_bursts_and_bunching_at_100_hz():
    link = make_effects({"link_latency_median_s": 0.004, "link_latency_log_sd": 1.2,
                         "link_burst_prob": 0.01, "link_burst_frames": 5.0})
    cfg = SensorConfig(mocap_drop_prob=0.0)
    mocap = sensors_mod.Mocap(cfg, np.random.default_rng(2), link=link)
    lost = []
    for k in range(60000):
        n = len(mocap._pending)
        mocap.capture(k * 0.01, np.zeros(3))
        lost.append(len(mocap._pending) == n)
    lost = np.array(lost)
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, lost.astype(int), 0]) != 0))[::2]
    assert runs.mean() == pytest.approx(5.0, rel=0.15)           # geometric bursts, mean 5 frames
    assert lost.mean() == pytest.approx(0.01 * 5 / (1 + 0.01 * 5), rel=0.15)  # stationary loss
    arrivals = np.array([f.arrival for f in mocap._pending])
    assert np.all(np.diff(arrivals) >= 0.0)                      # in order (FIFO)
    assert np.mean(np.diff(arrivals) < 0.002) > 0.01             # bunched behind a late one


def test_servo_lag_and_backlash():
    plant = _plant(servo_lag_s=0.02, servo_backlash_rad=0.01)
    a = 1.0 - math.exp(-0.004 / 0.02)
    q0 = plant._servo_q.copy()
    step = q0 + 0.1
    for n in range(1, 6):
        qo, _ = plant._servo_reference(step, np.zeros(6))
        np.testing.assert_allclose(plant._servo_q, step - 0.1 * (1 - a) ** n, rtol=1e-12)
    np.testing.assert_allclose(qo, plant._servo_q - 0.005, rtol=1e-12)  # dragged at half the band
    for _ in range(300):
        qo, _ = plant._servo_reference(step, np.zeros(6))
    np.testing.assert_allclose(qo, step - 0.005, atol=1e-9)
    for _ in range(300):  # reverse by less than the band: the drive does not move
        qo, _ = plant._servo_reference(step - 0.008, np.zeros(6))
    np.testing.assert_allclose(qo, step - 0.005, atol=1e-9)
    for _ in range(300):  # further: it follows on the band's other side
        qo, _ = plant._servo_reference(step - 0.02, np.zeros(6))
    np.testing.assert_allclose(qo, step - 0.015, atol=1e-9)


def test_rotor_spread_and_battery_drawn_per_trial_and_applied():
    eff = make_effects({"rotor_thrust_spread": 0.05, "rotor_torque_spread": 0.1, "motor_tau_spread": 0.2,
                        "battery_start_deficit": 0.1, "battery_sag_per_min": 0.02})
    a, b = Plant(effects=eff), Plant(effects=eff)
    a.draw_trial(np.random.default_rng(5))
    b.draw_trial(np.random.default_rng(5))
    np.testing.assert_array_equal(a._gain0, b._gain0)
    assert np.std(a._gain0) > 0.0 and 0.0 <= a._battery0 <= 0.1
    np.testing.assert_allclose(a.model.actuator_gainprm[a._gain_adr, 0], a._gain0 * (1 - a._battery0))
    a.set_rotor_commands(np.full(4, 15.0))
    a.step(1)
    np.testing.assert_allclose(a.truth().rotor_thrust_N, a._thrust * a._gain)  # applied, not commanded


def test_bad_magnitude_and_unknown_profile_are_one_line_errors(tmp_path, capsys):
    with pytest.raises(ConfigError, match=r"rotor_drag_kd=0\.5 is outside its plausible range \[0\.0004, 0\.004\]"):
        make_effects({"rotor_drag_kd": 0.5})
    with pytest.raises(ConfigError, match="plant='moon' is not known; valid: ideal, lab"):
        load_plant("moon")
    with pytest.raises(ConfigError, match="not a plant effect"):
        make_effects({"wind": 1.0})
    bad = tmp_path / "bad.toml"
    bad.write_text("[effects]\nservo_lag_s = 1.0\n")
    for plant, name in (("moon", "plant='moon'"), (str(bad), "servo_lag_s=1.0")):
        code = main(["run", "setpoint", "--controller", "px4", "--duration", "0.1", "--plant", plant,
                     "--out", str(tmp_path / "o")])
        err = capsys.readouterr().err
        assert code == 2, err
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert len(lines) == 1 and name in lines[0], err


def test_lab_flies_the_same_in_both_runners():
    kw = dict(seed=3, duration_s=1.5, plant_profile=lab_prior())
    a = run_trial("staff", "pregme", runner="compiled", **kw)
    b = run_trial("staff", "pregme", runner="python", **kw)
    assert a.info["runner"] == "compiled" and b.info["runner"] == "python"
    for key in ("p", "q", "omega", "rotor_thrust", "joint_pos", "p_meas", "v_est"):
        np.testing.assert_array_equal(a.series[key], b.series[key], err_msg=key)
    ideal = run_trial("staff", "pregme", seed=3, duration_s=1.5)
    assert not np.array_equal(ideal.series["p"], a.series["p"])  # the effects act


def test_table_and_reproduce_fly_the_plant_asked_for(tmp_path):
    import argparse

    from pregme.cli.experiments import _trial_fn

    args = argparse.Namespace(synthetic=False, vehicle="paper", out=tmp_path / "a", plant="lab")
    fn = _trial_fn(args)
    assert fn.keywords == {"plant": "lab"} and (tmp_path / "a" / "plant.txt").read_text() == "lab\n"
    with pytest.raises(ConfigError, match="holds trials flown on plant 'lab'"):
        _trial_fn(argparse.Namespace(synthetic=False, vehicle="paper", out=tmp_path / "a", plant="ideal"))
    with pytest.raises(ConfigError, match="plant='moon' is not known"):
        _trial_fn(argparse.Namespace(synthetic=False, vehicle="paper", out=tmp_path / "b", plant="moon"))
    assert _trial_fn(argparse.Namespace(synthetic=False, vehicle="paper", out=tmp_path / "c", plant=None)) is None


def test_a_scenario_names_its_plant_and_the_flag_overrides_it(tmp_path):
    import tomllib

    from pregme.scenarios import load_scenario

    from importlib import resources

    text = resources.files("pregme.scenarios").joinpath("setpoint.toml").read_text()
    path = tmp_path / "setpoint_lab.toml"
    path.write_text('plant = "lab"\n' + text)
    assert tomllib.loads(path.read_text())["plant"] == "lab"
    r = run_trial(str(path), "px4", seed=0, duration_s=0.05)
    assert r.info.get("plant") == "lab"
    r = run_trial(str(path), "px4", seed=0, duration_s=0.05, plant_profile="ideal")
    assert "plant" not in r.info
    path.write_text('plant = "moon"\n' + text)
    with pytest.raises(ConfigError, match="plant='moon' is not known"):
        load_scenario(str(path))

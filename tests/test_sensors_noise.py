"""Sensor models: noise statistics, latency, jitter, dropped frames and outages are what the config says."""

import math

import numpy as np
import pytest

from pregme.errors import ConfigError
from pregme.sim.sensors import Imu, JointEncoders, Mocap, quat_mul
from pregme.scenarios.sensors import SensorConfig

Q_LEVEL = np.array([1.0, 0.0, 0.0, 0.0])


def rotvec_of(q):
    """Small-angle rotation vector of a unit quaternion (2 * vector part, sign of w)."""
    return 2.0 * np.sign(q[0]) * q[1:]


def test_imu_noise_has_the_configured_sd_and_mean():
    cfg = SensorConfig(gyro_noise_sd_rad_s=2e-3, accel_noise_sd_mps2=0.05, attitude_noise_sd_deg=0.2,
                       attitude_noise_tau_s=0.0)
    imu = Imu(cfg, np.random.default_rng(3), rate_hz=500.0)
    omega, f = np.array([0.1, -0.2, 0.3]), np.array([0.0, 0.0, -9.81])
    n = 20000
    g = np.empty((n, 3))
    a = np.empty((n, 3))
    att = np.empty((n, 3))
    for i in range(n):
        imu.sample(i * imu.period_s, Q_LEVEL, omega, f)
        g[i], a[i], att[i] = imu.gyro, imu.accel, rotvec_of(imu.q_WB)
    tol = 4.0 / math.sqrt(2 * n)  # relative SE of an SD estimate, 4 sigma
    np.testing.assert_allclose(g.std(axis=0), 2e-3, rtol=tol)
    np.testing.assert_allclose(a.std(axis=0), 0.05, rtol=tol)
    np.testing.assert_allclose(att.std(axis=0), math.radians(0.2), rtol=tol)
    np.testing.assert_allclose(g.mean(axis=0), omega, atol=4 * 2e-3 / math.sqrt(n))
    np.testing.assert_allclose(a.mean(axis=0), f, atol=4 * 0.05 / math.sqrt(n))


def test_attitude_error_is_gauss_markov_with_the_configured_correlation_time():
    cfg = SensorConfig(attitude_noise_sd_deg=0.15, attitude_noise_tau_s=0.05, imu_rate_hz=500.0)
    imu = Imu(cfg, np.random.default_rng(4))
    n = 40000
    x = np.empty((n, 3))
    for i in range(n):
        imu.sample(i * imu.period_s, Q_LEVEL, np.zeros(3), np.zeros(3))
        x[i] = rotvec_of(imu.q_WB)
    lag1 = np.mean([np.corrcoef(x[:-1, j], x[1:, j])[0, 1] for j in range(3)])
    assert lag1 == pytest.approx(math.exp(-0.002 / 0.05), abs=0.01)
    # stationary SD holds despite the correlation (effective sample count is lower: wider tolerance)
    np.testing.assert_allclose(x.std(axis=0), math.radians(0.15), rtol=0.1)


def test_attitude_error_is_applied_as_a_body_rotation():
    cfg = SensorConfig(attitude_noise_sd_deg=1.0, attitude_noise_tau_s=0.0, gyro_noise_sd_rad_s=0.0)
    imu = Imu(cfg, np.random.default_rng(5), rate_hz=500.0)
    q_true = np.array([math.cos(0.4), 0.0, 0.0, math.sin(0.4)])  # yawed 0.8 rad
    imu.sample(0.0, q_true, np.zeros(3), np.zeros(3))
    q_conj = q_true * np.array([1, -1, -1, -1])
    err = rotvec_of(quat_mul(q_conj, imu.q_WB))
    assert np.linalg.norm(err) < math.radians(5.0) and np.linalg.norm(err) > 0.0
    np.testing.assert_allclose(err, imu.att_err, atol=1e-6)  # 2 q_v ≈ θ to O(θ³)


def run_mocap(cfg, seconds, seed=0, dt=0.001):
    mocap = Mocap(cfg, np.random.default_rng(seed))
    frames = []
    for k in range(int(seconds / dt)):
        t = k * dt
        if mocap.next_capture_s <= t + 1e-9:
            mocap.capture(t, np.array([1.0, 2.0, -1.5]))
        frames += mocap.poll(t)
    return mocap, frames


def test_mocap_latency_jitter_and_noise_match_the_config():
    cfg = SensorConfig(mocap_latency_s=0.025, mocap_jitter_sd_s=0.003, mocap_drop_prob=0.0,
                       mocap_pos_noise_sd_m=5e-4)
    _, frames = run_mocap(cfg, 100.0)
    lat = np.array([f.arrival - f.stamp for f in frames])
    # jitter is clipped at 3 SD (which barely changes its SD) and arrivals never reorder
    assert lat.mean() == pytest.approx(0.025, abs=1e-4)
    assert lat.std() == pytest.approx(0.003, rel=0.1)
    assert np.all(np.diff([f.arrival for f in frames]) >= 0.0)
    p = np.array([f.p_W for f in frames])
    np.testing.assert_allclose(p.std(axis=0), 5e-4, rtol=0.05)
    np.testing.assert_allclose(p.mean(axis=0), [1.0, 2.0, -1.5], atol=5e-5)
    stamps = np.array([f.stamp for f in frames])
    np.testing.assert_allclose(np.diff(stamps), 0.01, atol=1.5e-3)  # 100 Hz on the 1 kHz clock


def test_mocap_drops_the_configured_fraction_of_frames():
    cfg = SensorConfig(mocap_drop_prob=0.01)
    mocap, frames = run_mocap(cfg, 200.0, seed=2)
    n = mocap.frames_taken
    assert n == pytest.approx(20000, abs=2)
    frac = mocap.frames_dropped / n
    assert frac == pytest.approx(0.01, abs=4 * math.sqrt(0.01 * 0.99 / n))
    in_flight = n - mocap.frames_dropped - len(frames)  # taken, not yet arrived at the end
    assert 0 <= in_flight <= 3


def test_mocap_outage_delivers_nothing_and_turns_invalid_after_max_age():
    cfg = SensorConfig(mocap_drop_prob=0.0, mocap_jitter_sd_s=0.0, mocap_latency_s=0.02,
                       mocap_max_age_s=0.05, mocap_outages=((1.0, 1.5),))
    mocap = Mocap(cfg, np.random.default_rng(0))
    valid = {}
    for k in range(2000):
        t = k * 0.001
        if mocap.next_capture_s <= t + 1e-9:
            mocap.capture(t, np.zeros(3))
        for f in mocap.poll(t):
            assert not 1.0 <= f.stamp < 1.5
        valid[k] = mocap.valid(t)
    assert valid[1020] and valid[1035]       # newest frame (t=0.99) is 0.03-0.045 s old
    assert not valid[1100] and not valid[1500]
    assert valid[1530]                       # the frame taken at 1.50 s arrived at 1.52 s


def test_joint_encoder_noise_sd():
    cfg = SensorConfig(joint_pos_noise_sd_rad=1e-3, joint_vel_noise_sd_rad_s=2e-2)
    enc = JointEncoders(cfg, np.random.default_rng(1))
    q = np.linspace(-1, 1, 6)
    reads = [enc.read(q, np.zeros(6)) for _ in range(10000)]
    pos = np.array([r[0] for r in reads])
    vel = np.array([r[1] for r in reads])
    np.testing.assert_allclose(pos.std(axis=0), 1e-3, rtol=0.06)
    np.testing.assert_allclose(vel.std(axis=0), 2e-2, rtol=0.06)
    np.testing.assert_allclose(pos.mean(axis=0), q, atol=1e-4)


def test_same_generator_seed_gives_identical_samples_and_another_differs():
    def draw(seed):
        imu = Imu(SensorConfig(), np.random.default_rng(seed), rate_hz=250.0)
        imu.sample(0.0, Q_LEVEL, np.zeros(3), np.zeros(3))
        return imu.gyro.copy()
    np.testing.assert_array_equal(draw(7), draw(7))
    assert not np.array_equal(draw(7), draw(8))


@pytest.mark.parametrize("field,value,fragment", [
    ("mocap_drop_prob", 1.5, "mocap_drop_prob=1.5"),
    ("mocap_latency_s", -0.01, "mocap_latency_s=-0.01"),
    ("imu_rate_hz", 0.0, "imu_rate_hz=0.0"),
    ("gyro_noise_sd_rad_s", math.nan, "gyro_noise_sd_rad_s=nan"),
    ("mocap_outages", ((2.0, 1.0),), "mocap_outages"),
])
def test_bad_sensor_settings_name_the_field_value_and_range(field, value, fragment):
    with pytest.raises(ConfigError, match=fragment.replace(".", r"\.")):
        SensorConfig(**{field: value})


def test_unknown_sensor_setting_is_rejected():
    with pytest.raises(ConfigError, match="sensors.gps_rate_hz"):
        SensorConfig().replace(gps_rate_hz=5.0)

"""The onboard velocity estimator: exact on an exactly modelled flight, delay compensation, conventions."""

import math

import mujoco
import numpy as np
import pytest

from pregme.sim.estimator import VelocityEstimator, quat_to_rot

G = 9.81
N = np.array([0.0, 0.0, 1.0])


def test_quat_to_rot_matches_mujoco():
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, q)
        np.testing.assert_allclose(quat_to_rot(q), R.reshape(3, 3), atol=1e-14)


def fly(est_delay_s, true_delay_s=0.02, seconds=5.0, v_init=None):
    """Constant world acceleration with a tilted, yawed body; perfect IMU at 500 Hz, mocap at 100 Hz."""
    a_W = np.array([0.5, -0.3, 0.2])
    v0 = np.array([1.0, 0.0, -0.5])
    p0 = np.array([0.0, 1.0, -1.5])
    q = np.array([math.cos(0.3), 0.2, -0.1, math.sin(0.3)])
    q /= np.linalg.norm(q)
    f_B = quat_to_rot(q).T @ (a_W - G * N)   # what the accelerometer reads
    est = VelocityEstimator(0.35, 3e-3, est_delay_s, G)
    est.reset(0.0, p0, v_init)
    dt = 0.002
    pending = []
    for k in range(1, int(round(seconds / dt)) + 1):
        t = k * dt
        est.predict(t, f_B, q)
        if k % 5 == 0:  # a frame taken now arrives true_delay_s later
            pending.append((t + true_delay_s, p0 + v0 * t + 0.5 * a_W * t * t))
        while pending and pending[0][0] <= t + 1e-12:
            arrival, p = pending.pop(0)
            est.correct(arrival, p)
    t = seconds
    return est, p0 + v0 * t + 0.5 * a_W * t * t, v0 + a_W * t


def test_estimate_converges_to_the_true_velocity_with_delayed_mocap():
    est, p_true, v_true = fly(0.02, v_init=np.zeros(3))  # starts 1.1 m/s wrong
    np.testing.assert_allclose(est.v_W, v_true, atol=1e-4)
    np.testing.assert_allclose(est.p_W, p_true, atol=1e-5)


def test_ignoring_the_latency_costs_velocity_accuracy():
    est, _, v_true = fly(0.0)
    err = np.linalg.norm(est.v_W - v_true)
    # measurements lag by 20 ms: a filter that ignores it is biased (about |a| * delay and more)
    assert err > 3e-3


def test_stale_frame_is_rejected():
    est = VelocityEstimator(0.35, 3e-3, 0.02)
    est.reset(0.0, np.zeros(3))
    for k in range(1, 51):
        est.predict(k * 0.002, np.array([0.0, 0.0, -G]), np.array([1.0, 0, 0, 0]))
    assert est.correct(0.08, np.zeros(3))
    assert not est.correct(0.07, np.ones(3))  # stamped before the last fused one


def test_hover_with_noise_keeps_velocity_error_small():
    rng = np.random.default_rng(1)
    est = VelocityEstimator(0.35, 3e-3, 0.02)
    est.reset(0.0, np.zeros(3))
    errs = []
    q = np.array([1.0, 0, 0, 0])
    for k in range(1, 5001):
        t = k * 0.002
        est.predict(t, np.array([0.0, 0.0, -G]) + 0.03 * rng.standard_normal(3), q)
        if k % 5 == 0 and t > 0.02:
            est.correct(t, 4e-4 * rng.standard_normal(3))
        errs.append(est.v_W.copy())
    rms = np.sqrt(np.mean(np.array(errs[1000:]) ** 2))
    assert rms < 0.02  # m/s, mocap 0.4 mm noise at 100 Hz, accel 0.03 m/s²


@pytest.mark.parametrize("kw", [dict(accel_noise_sd=0.0), dict(pos_noise_sd=-1.0), dict(delay_s=-0.1)])
def test_bad_parameters_are_rejected(kw):
    args = dict(accel_noise_sd=0.35, pos_noise_sd=3e-3, delay_s=0.02) | kw
    with pytest.raises(ValueError, match=next(iter(kw))):
        VelocityEstimator(**args)


def test_output_state_equals_the_fused_state_propagated_through_newer_samples():
    """The carried-forward correction is the same as re-propagating (the docstring's claim)."""
    rng = np.random.default_rng(2)
    est = VelocityEstimator(0.35, 3e-3, 0.02)
    est.reset(0.0, np.zeros(3))
    q = np.array([math.cos(0.2), 0.1, 0.0, math.sin(0.2)])
    q /= np.linalg.norm(q)
    for k in range(1, 1001):
        t = k * 0.004
        est.predict(t, rng.normal(size=3) + np.array([0.0, 0.0, -G]), q)
        if k % 3 == 0 and t > 0.03:
            assert est.correct(t, rng.normal(scale=0.1, size=3))
            p, v = est._p.copy(), est._v.copy()
            for _, dt, a_W in est._buf:
                p += v * dt + 0.5 * dt * dt * a_W
                v += a_W * dt
            np.testing.assert_allclose(est.p_W, p, atol=1e-9)
            np.testing.assert_allclose(est.v_W, v, atol=1e-9)

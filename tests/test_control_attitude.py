"""Attitude helpers through the bindings: R_d, the error quaternion and its kinematics."""

from __future__ import annotations

import numpy as np

from pregme import _core
from reference_pregme import quat_from_rot, rot_from_quat


def _rot(rv):
    a = np.linalg.norm(rv)
    if a == 0:
        return np.eye(3)
    k = np.array([[0, -rv[2], rv[1]], [rv[2], 0, -rv[0]], [-rv[1], rv[0], 0]]) / a
    return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * k @ k


def test_hover_at_zero_yaw_gives_identity():
    R_d, T, zero, singular = _core.desired_attitude(np.array([0, 0, 77.8]), 0.0, np.eye(3), 1e-3)
    np.testing.assert_allclose(R_d, np.eye(3), atol=1e-15)
    assert T == 77.8 and not zero and not singular


def test_zero_thrust_vector_is_flagged():
    R_d, T, zero, _ = _core.desired_attitude(np.zeros(3), 0.0, _rot([0.1, 0.2, 0.3]), 1e-3)
    assert zero and np.all(np.isfinite(R_d))


def test_error_kinematics_match_finite_differences():
    rng = np.random.default_rng(8)
    a, b = rng.normal(size=(2, 3)), rng.normal(size=(2, 3))
    R_of = lambda t: _rot(a[0] + b[0] * t + 0.3 * np.sin(2 * t))  # noqa: E731
    Rd_of = lambda t: _rot(a[1] + b[1] * t)  # noqa: E731
    rate = lambda f, t, h=1e-6: (lambda M: 0.5 * np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]]))(  # noqa: E731
        f(t).T @ (f(t + h) - f(t - h)) / (2 * h))
    for t in (0.3, 1.1, 2.0):
        q = lambda s: quat_from_rot(Rd_of(s).T @ R_of(s))  # noqa: E731
        if q(t)[0] < 0.05:
            continue
        q_err, omega_err, Q, qv_dot, q0_dot = _core.attitude_error(R_of(t), Rd_of(t), rate(R_of, t), rate(Rd_of, t))
        np.testing.assert_allclose(q_err, q(t), atol=1e-12)
        fd = (q(t + 1e-6) - q(t - 1e-6)) / 2e-6
        np.testing.assert_allclose(qv_dot, fd[1:], atol=1e-6)
        np.testing.assert_allclose(q0_dot, fd[0], atol=1e-6)


def test_quaternion_round_trip_near_a_half_turn():
    for axis in np.eye(3):
        R = _rot((np.pi - 1e-9) * axis)
        q = _core.quat_from_rotation(R)
        np.testing.assert_allclose(rot_from_quat(q), R, atol=1e-12)
        assert q[0] >= 0

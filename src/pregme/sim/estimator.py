"""Onboard velocity estimate from delayed motion capture and the accelerometer (NED, SI).

What a PX4-style EKF does for ``SensorData.v_W``, reduced to its essentials: a Kalman filter per
axis on ``x = [p, v]`` driven by the accelerometer, ``a_W = R(q̂) f_B + g n`` (``f_B`` the specific
force, ``q̂`` the attitude estimate), corrected by motion-capture positions that arrive late.

Delay handling ("delayed horizon", as EKF2 does): the fused state lives at the time stamp of the
last fused mocap sample. Accelerometer samples are buffered; when a mocap sample stamped ``t_s``
arrives, the fused state is propagated through the buffered samples up to ``t_s`` (to the nearest
IMU sample), corrected; the output state at the newest IMU sample receives the same correction carried forward
by the free motion (``δp + δv τ``, ``δv``), which equals re-propagating through the newer samples
because the model is linear and the inputs are the same.
The stamp is the arrival time minus the *nominal* latency ``delay_s`` (an EKF2_EV_DELAY setting),
not the true per-sample latency, which the vehicle cannot know.

Model per axis: ``p' = v``, ``v' = a_meas - w``, ``w`` white with SD ``accel_noise_sd`` per sample
(input noise, like EKF2_ACC_NOISE); measurement ``z = p + n``, SD ``pos_noise_sd``. All three axes
share one 2x2 covariance (same noise, same timing), so it is kept as three floats.

Accuracy in closed loop (``benchmarks/sim_estimator_accuracy.py``, pregme controller, seed 0, default
sensors): RMS velocity error 3-7 mm/s per axis, against 8-13 mm/s for the same filter without
the delay compensation and 56 mm/s for finite differences of the mocap frames.
"""

from __future__ import annotations

from collections import deque

import mujoco
import numpy as np

_E3 = np.array([0.0, 0.0, 1.0])


def quat_to_rot(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion ``(w, x, y, z)`` (Hamilton; body to world), shape (3, 3)."""
    w, x, y, z = np.asarray(q, dtype=float).tolist()
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ])


class VelocityEstimator:
    """Delay-compensated position/velocity filter (see the module docstring).

    Parameters
    ----------
    accel_noise_sd : float
        Accelerometer input noise, m/s² (> 0).
    pos_noise_sd : float
        Motion-capture position noise assumed by the filter, m (> 0).
    delay_s : float
        Nominal motion-capture latency, s (>= 0).
    gravity_mps2 : float
        Gravitational acceleration, m/s².
    """

    def __init__(self, accel_noise_sd: float, pos_noise_sd: float, delay_s: float,
                 gravity_mps2: float = 9.81):
        for name, val, lo in (("accel_noise_sd", accel_noise_sd, 0.0), ("pos_noise_sd", pos_noise_sd, 0.0)):
            if not val > lo:
                raise ValueError(f"{name}={val!r} must be > {lo}")
        if not delay_s >= 0.0:
            raise ValueError(f"delay_s={delay_s!r} must be >= 0")
        self.q_acc = float(accel_noise_sd) ** 2
        self.r_pos = float(pos_noise_sd) ** 2
        self.delay_s = float(delay_s)
        self.g_n = gravity_mps2 * _E3
        self._buf: deque = deque()  # (t, dt, a_W) not yet fused, oldest first
        self.reset(0.0, np.zeros(3))

    def reset(self, t: float, p_W: np.ndarray, v_W: np.ndarray | None = None,
              vel_sd: float = 0.1) -> None:
        """Start at time ``t`` (s) from position ``p_W`` (m) and velocity ``v_W`` (m/s, default 0)."""
        self._t_fused = float(t)          # stamp of the last fused mocap sample
        self._t_state = float(t)          # time the fused state is at (an IMU sample time)
        self._p = np.array(p_W, dtype=float)
        self._v = np.zeros(3) if v_W is None else np.array(v_W, dtype=float)
        self._P = [self.r_pos, 0.0, vel_sd * vel_sd]  # P00, P01, P11
        self._t_imu = float(t)
        self.p_W = self._p.copy()         # output state at the newest IMU sample
        self.v_W = self._v.copy()
        self._buf.clear()

    def predict(self, t: float, accel_B: np.ndarray, q_WB: np.ndarray) -> None:
        """Feed one IMU sample taken at ``t`` (s): specific force ``accel_B`` (FRD) and unit attitude quaternion ``q_WB``."""
        dt = t - self._t_imu
        if dt <= 0.0:
            return
        self._t_imu = t
        a_W = np.empty(3)  # a new array each sample: the buffer keeps it
        mujoco.mju_rotVecQuat(a_W, np.asarray(accel_B, dtype=float), np.asarray(q_WB, dtype=float))
        a_W += self.g_n
        self._buf.append((t, dt, a_W))
        self.p_W += self.v_W * dt + (0.5 * dt * dt) * a_W
        self.v_W += a_W * dt

    def correct(self, arrival_t: float, p_meas_W: np.ndarray) -> bool:
        """Fuse a motion-capture position that arrived at ``arrival_t`` (s). Returns False if it is stale."""
        stamp = arrival_t - self.delay_s
        if stamp < self._t_fused:
            return False
        p, v, P = self._p, self._v, self._P
        buf = self._buf
        # Propagate the fused state through the IMU samples up to the stamp (nearest sample).
        while buf and buf[0][0] <= stamp + 0.5 * buf[0][1]:
            self._t_state, dt, a_W = buf.popleft()
            p += v * dt + (0.5 * dt * dt) * a_W
            v += a_W * dt
            p00, p01, p11 = P
            q = self.q_acc
            P[0] = p00 + 2.0 * dt * p01 + dt * dt * p11 + 0.25 * dt**4 * q
            P[1] = p01 + dt * p11 + 0.5 * dt**3 * q
            P[2] = p11 + dt * dt * q
        self._t_fused = stamp
        p00, p01, p11 = P
        s = p00 + self.r_pos
        k0, k1 = p00 / s, p01 / s
        innov = np.asarray(p_meas_W, dtype=float) - p
        dp, dv = k0 * innov, k1 * innov
        p += dp
        v += dv
        P[0], P[1], P[2] = (1.0 - k0) * p00, (1.0 - k0) * p01, p11 - k1 * p01
        # The output state is the fused state propagated through the newer samples; the model is
        # linear with the same inputs, so the correction reaches it through the free motion alone.
        tau = self._t_imu - self._t_state
        self.p_W += dp + dv * tau
        self.v_W += dv
        return True

    @property
    def covariance(self) -> np.ndarray:
        """The shared per-axis covariance of ``[p, v]`` at the fused time, shape (2, 2)."""
        p00, p01, p11 = self._P
        return np.array([[p00, p01], [p01, p11]])

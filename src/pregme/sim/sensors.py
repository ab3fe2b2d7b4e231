"""Simulated sensors: motion capture (delayed, noisy, dropping frames), IMU and joint encoders.

Everything here reads the plant's true state (NED/FRD, see :mod:`pregme.sim.plant`) and produces
what a real vehicle would see; the controller gets only :class:`pregme.controllers.base.SensorData`.
Each trial passes its own ``numpy.random.Generator``; nothing here touches a global seed.

Noise models (defaults from ``/shared/reference/vehicle-parameters.md`` §3, Vicon + Pixhawk 4):

* Motion capture at ``mocap_rate_hz``: position + white Gaussian noise (SD ``mocap_pos_noise_sd_m``).
  Each frame arrives ``mocap_latency_s`` + ``N(0, mocap_jitter_sd_s²)`` after it was taken (clipped at
  ±3 SD, never before the previous frame); a frame is lost with probability ``mocap_drop_prob`` or
  inside a scheduled outage window. ``mocap_valid`` turns False when the newest frame is older than
  ``mocap_max_age_s``.
* IMU at ``imu_rate_hz`` (default: the controller's rate): gyro = ω + b_g + white noise, b_g a per-trial constant drawn with SD
  ``gyro_bias_sd_rad_s``; accelerometer = specific force + white noise. The attitude estimate is the
  true attitude times a small body-frame rotation ``exp(δθ)``, ``δθ`` per axis a first-order
  Gauss-Markov process (stationary SD ``attitude_noise_sd_deg``, correlation time
  ``attitude_noise_tau_s``; 0 gives white noise), standing for an EKF's attitude error.
* Joint encoders: angle and rate + white noise.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from pregme.scenarios.plant_effects import ROTOR_BLADES, PlantEffects
from pregme.scenarios.sensors import SensorConfig

# Rotor vibration at the IMU (raw, before the onboard filter): its variance split between the rotor
# frequency (imbalance), the blade-pass frequency (ROTOR_BLADES x, the blades' pressure pulses)
# and broadband. Inference (PX4's vibration docs show the blade-pass peak dominating raw spectra).
VIBRATION_SPLIT = {"rotor": 0.25, "blade_pass": 0.50, "broadband": 0.25}
VIBRATION_RATE_HZ = 2000.0  # rate of the raw vibration and its filter (an IMU's internal rate)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` of scalar-first quaternions."""
    aw, ax, ay, az = a.tolist()  # Python floats: much cheaper than numpy scalars here
    bw, bx, by, bz = b.tolist()
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


def quat_exp(rotvec: np.ndarray) -> np.ndarray:
    """Unit quaternion of the rotation vector ``rotvec`` (rad)."""
    x, y, z = rotvec.tolist()
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        return np.array([1.0, 0.5 * x, 0.5 * y, 0.5 * z])
    s = math.sin(0.5 * angle) / angle
    return np.array([math.cos(0.5 * angle), s * x, s * y, s * z])


class _Normals:
    """Standard normal draws of a fixed shape, generated in blocks (one Generator call per block)."""

    def __init__(self, rng: np.random.Generator, shape: tuple[int, ...], block: int = 512):
        self._rng, self._shape, self._block = rng, shape, block
        self._i = block
        self._buf = np.empty((0, *shape))

    def __call__(self) -> np.ndarray:
        if self._i >= self._block:
            self._buf = self._rng.standard_normal((self._block, *self._shape))
            self._i = 0
        row = self._buf[self._i]
        self._i += 1
        return row


@dataclass
class MocapFrame:
    """One motion-capture frame: taken at ``stamp`` (s), available at ``arrival`` (s), position NED (m)."""

    stamp: float
    arrival: float
    p_W: np.ndarray


class Mocap:
    """Motion capture: frames taken on a fixed clock, delivered late, some lost.

    Parameters
    ----------
    config : SensorConfig
    rng : numpy.random.Generator
        This trial's stream for mocap noise, latency and drops.
    phase_s : float
        Time of the first frame, s (a per-trial timing perturbation), in [0, 1/mocap_rate_hz).
    """

    def __init__(self, config: SensorConfig, rng: np.random.Generator, phase_s: float = 0.0,
                 link: PlantEffects | None = None):
        self.cfg = config
        # The lab's Wi-Fi link (a plant profile's "link" effect; None or off: the Gaussian jitter above).
        self._link = link if link is not None and link.on("link") else None
        if self._link is not None:
            self._link_median = link.get("link_latency_median_s")
            self._link_log_sd = link.get("link_latency_log_sd")
            self._burst_p = link.get("link_burst_prob")
            self._burst_end_p = 1.0 / link.get("link_burst_frames") if self._burst_p > 0.0 else 0.0
        self._in_burst = False
        self.period_s = 1.0 / config.mocap_rate_hz
        self.next_capture_s = float(phase_s)
        self._rng = rng
        self._noise = _Normals(rng, (3,))
        self._lat = _Normals(rng, ())
        self._pending: deque[MocapFrame] = deque()
        self._last_arrival = -math.inf
        self.latest: MocapFrame | None = None
        self.frames_taken = 0
        self.frames_dropped = 0

    def in_outage(self, t: float) -> bool:
        return any(t0 <= t < t1 for t0, t1 in self.cfg.mocap_outages)

    def capture(self, t: float, p_true_W: np.ndarray) -> None:
        """Take the frame due at ``t`` (s) from the true position (m); call when ``t >= next_capture_s``."""
        cfg = self.cfg
        self.next_capture_s += self.period_s
        self.frames_taken += 1
        dropped = self._rng.random() < cfg.mocap_drop_prob
        if self._link is not None and self._burst_p > 0.0:  # Gilbert-Elliott: bursts of lost frames
            u = self._rng.random()
            self._in_burst = u >= self._burst_end_p if self._in_burst else u < self._burst_p
            dropped = dropped or self._in_burst
        if dropped or self.in_outage(t):
            self.frames_dropped += 1
            return
        if self._link is not None:
            # Wi-Fi latency X ~ lognormal(median m, log-SD s); the frame is late by X - m on top of
            # the pipeline's mocap_latency_s (median unchanged, a long tail); FIFO below bunches frames.
            z = max(-4.0, min(4.0, float(self._lat())))
            jitter = self._link_median * (math.exp(self._link_log_sd * z) - 1.0)
        else:
            jitter = cfg.mocap_jitter_sd_s * max(-3.0, min(3.0, float(self._lat())))
        arrival = max(t + max(cfg.mocap_latency_s + jitter, 0.0), self._last_arrival)
        self._last_arrival = arrival
        p = p_true_W + cfg.mocap_pos_noise_sd_m * self._noise()
        self._pending.append(MocapFrame(t, arrival, p))

    def poll(self, t: float) -> list[MocapFrame]:
        """Frames that have arrived by ``t`` (s) since the last poll, oldest first."""
        out = []
        while self._pending and self._pending[0].arrival <= t + 1e-12:
            out.append(self._pending.popleft())
        if out:
            self.latest = out[-1]
        return out

    def valid(self, t: float) -> bool:
        return self.latest is not None and t - self.latest.stamp <= self.cfg.mocap_max_age_s


class Imu:
    """Gyro, accelerometer and attitude estimate at ``imu_rate_hz`` (see the module docstring)."""

    def __init__(self, config: SensorConfig, rng: np.random.Generator, rate_hz: float | None = None,
                 vibration: np.ndarray | None = None):
        self.cfg = config
        # Rotor vibration after the onboard IMU filter, one row (gyro 3, accel 3) per sample from
        # t = 0 (imu_vibration); None: none.
        self.vibration = vibration
        self.n_samples = 0
        rate_hz = config.imu_rate_hz if rate_hz is None else rate_hz
        if rate_hz is None:
            raise ValueError("Imu needs a rate: SensorConfig.imu_rate_hz or rate_hz")
        self.period_s = 1.0 / rate_hz
        self._noise = _Normals(rng, (3, 3))  # rows: gyro, accel, attitude driving noise
        self.gyro_bias = config.gyro_bias_sd_rad_s * rng.standard_normal(3)
        sd = math.radians(config.attitude_noise_sd_deg)
        tau = config.attitude_noise_tau_s
        self._att_phi = math.exp(-self.period_s / tau) if tau > 0.0 else 0.0
        self._att_drive = sd * math.sqrt(1.0 - self._att_phi**2)
        self.att_err = sd * rng.standard_normal(3)  # start in the stationary distribution
        self.gyro = np.zeros(3)
        self.accel = np.zeros(3)
        self.q_WB = np.array([1.0, 0.0, 0.0, 0.0])
        self.stamp = -math.inf

    def sample(self, t: float, q_true_WB: np.ndarray, omega_true_B: np.ndarray,
               specific_force_true_B: np.ndarray) -> None:
        """Take one IMU sample at ``t`` (s) from the true attitude, rate (rad/s) and specific force (m/s²)."""
        cfg = self.cfg
        n = self._noise()
        if self.stamp > -math.inf:  # the first sample keeps the stationary draw
            self.att_err = self._att_phi * self.att_err + self._att_drive * n[2]
        if self.vibration is None:
            self.gyro = omega_true_B + self.gyro_bias + cfg.gyro_noise_sd_rad_s * n[0]
            self.accel = specific_force_true_B + cfg.accel_noise_sd_mps2 * n[1]
        else:  # (cpp/sim/sensors.hpp Imu::sample: the same sums in the same order)
            vib = self.vibration[self.n_samples]
            self.gyro = omega_true_B + self.gyro_bias + cfg.gyro_noise_sd_rad_s * n[0] + vib[0:3]
            self.accel = specific_force_true_B + cfg.accel_noise_sd_mps2 * n[1] + vib[3:6]
        self.n_samples += 1
        # q_true ⊗ exp(att_err), normalised: quat_exp and quat_mul written out on Python floats
        # (a sample happens at every controller tick; numpy's per-call cost dominates on 4-vectors).
        x, y, z = self.att_err.tolist()
        angle = math.sqrt(x * x + y * y + z * z)
        if angle < 1e-12:
            bw, sc = 1.0, 0.5
        else:
            bw, sc = math.cos(0.5 * angle), math.sin(0.5 * angle) / angle
        bx, by, bz = sc * x, sc * y, sc * z
        aw, ax, ay, az = q_true_WB.tolist()
        w = aw * bw - ax * bx - ay * by - az * bz
        x = aw * bx + ax * bw + ay * bz - az * by
        y = aw * by - ax * bz + ay * bw + az * bx
        z = aw * bz + ax * by - ay * bx + az * bw
        r = math.sqrt(w * w + x * x + y * y + z * z)
        self.q_WB = np.array([w / r, x / r, y / r, z / r])
        self.stamp = t


class JointEncoders:
    """Arm joint angles (rad) and rates (rad/s) with white noise."""

    def __init__(self, config: SensorConfig, rng: np.random.Generator, n_joints: int = 6):
        self.cfg = config
        self._noise = _Normals(rng, (2, n_joints))

    def read(self, joint_pos: np.ndarray, joint_vel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self._noise()
        return (joint_pos + self.cfg.joint_pos_noise_sd_rad * n[0],
                joint_vel + self.cfg.joint_vel_noise_sd_rad_s * n[1])


def raw_vibration(effects: PlantEffects, rng: np.random.Generator, duration_s: float,
                  rotor_hz: np.ndarray, rate_hz: float = VIBRATION_RATE_HZ) -> tuple[np.ndarray, np.ndarray]:
    """Raw rotor vibration at the IMU, before any filter: ``(t (N,), rows (N, 6))``, gyro (rad/s)
    then accelerometer (m/s²), FRD.

    Per axis, the RMS of ``vibration_gyro_rad_s`` / ``vibration_accel_mps2`` split as
    :data:`VIBRATION_SPLIT`: a sine per rotor at its frequency and one at ``ROTOR_BLADES`` times it
    (amplitudes equal across rotors, phases uniform per rotor, axis and harmonic), plus white noise.
    """
    n = int(math.ceil(duration_s * rate_hz)) + 1
    t = np.arange(n) / rate_hz
    f = np.asarray(rotor_hz, dtype=float)
    rms = np.array([effects.get("vibration_gyro_rad_s")] * 3 + [effects.get("vibration_accel_mps2")] * 3)
    # a sine of amplitude a has RMS a/sqrt(2); n_rot rotors (independent phases) add their variances
    n_rot = f.size
    a_rot = rms * math.sqrt(2.0 * VIBRATION_SPLIT["rotor"] / n_rot)
    a_bp = rms * math.sqrt(2.0 * VIBRATION_SPLIT["blade_pass"] / n_rot)
    phase = rng.uniform(0.0, 2.0 * math.pi, size=(2, n_rot, 6))
    rows = np.zeros((n, 6))
    for i in range(n_rot):
        w = 2.0 * math.pi * f[i] * t
        rows += a_rot * np.sin(w[:, None] + phase[0, i])
        rows += a_bp * np.sin(ROTOR_BLADES * w[:, None] + phase[1, i])
    rows += rms * math.sqrt(VIBRATION_SPLIT["broadband"]) * rng.standard_normal((n, 6))
    return t, rows


def imu_filter(cutoff_hz: float, rate_hz: float = VIBRATION_RATE_HZ):
    """The onboard IMU low-pass: 2nd-order Butterworth at ``cutoff_hz`` (PX4's gyro and accel
    filters), ``(b, a)`` of ``scipy.signal.lfilter`` at ``rate_hz``."""
    from scipy import signal

    return signal.butter(2, cutoff_hz, btype="low", fs=rate_hz)


def imu_vibration(effects: PlantEffects, rng: np.random.Generator, n_samples: int, period_s: float,
                  rotor_hz: np.ndarray) -> np.ndarray:
    """What the controller's IMU samples see of the vibration: :func:`raw_vibration` (one second
    longer, begun before t = 0: the filter has settled when the trial starts, it was hovering)
    through the onboard filter (:func:`imu_filter`), read at ``t_j = j period_s``,
    ``j = 0 .. n_samples - 1``; (n, 6). The same numbers as ``lfilter`` on the raw signal
    (``tests/test_plant_effects.py``), computed cheaply: each sine through the filter is the sine
    times the filter's response at its frequency, evaluated at the samples only; the broadband part
    is filtered at the raw rate."""
    from scipy import signal

    fs = VIBRATION_RATE_HZ
    warm = int(fs)
    n = int(math.ceil(((n_samples - 1) * period_s + warm / fs) * fs)) + 1  # raw_vibration's length
    f = np.asarray(rotor_hz, dtype=float)
    rms = np.array([effects.get("vibration_gyro_rad_s")] * 3 + [effects.get("vibration_accel_mps2")] * 3)
    n_rot = f.size
    amps = (rms * math.sqrt(2.0 * VIBRATION_SPLIT["rotor"] / n_rot),
            rms * math.sqrt(2.0 * VIBRATION_SPLIT["blade_pass"] / n_rot))
    phase = rng.uniform(0.0, 2.0 * math.pi, size=(2, n_rot, 6))   # as raw_vibration draws them
    noise = rng.standard_normal((n, 6))
    b, a = imu_filter(effects.get("imu_cutoff_hz"))
    idx = np.minimum(warm + np.round(np.arange(n_samples) * period_s * fs).astype(int), n - 1)
    tau = idx / fs  # the samples on the raw signal's clock
    out = signal.lfilter(b, a, rms * math.sqrt(VIBRATION_SPLIT["broadband"]) * noise, axis=0)[idx]
    for i in range(n_rot):
        for h, amp in ((1.0, amps[0]), (float(ROTOR_BLADES), amps[1])):
            _, resp = signal.freqz(b, a, worN=[h * f[i]], fs=fs)
            gain, lag = abs(resp[0]), float(np.angle(resp[0]))
            out += (amp * gain) * np.sin((2.0 * math.pi * h * f[i]) * tau[:, None] + phase[int(h > 1.0), i] + lag)
    return np.ascontiguousarray(out)

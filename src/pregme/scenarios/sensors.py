"""What a scenario says about its sensors: rates, noise, latency and dropouts (:class:`SensorConfig`).

The models that use these numbers are in :mod:`pregme.sim.sensors` (their docstring states each one).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from pregme.errors import ConfigError


@dataclass(frozen=True)
class SensorConfig:
    """Sensor rates (Hz), noise SDs (units in the names), latency (s) and dropouts.

    ``mocap_outages`` is a tuple of ``(t_start_s, t_end_s)`` windows with no frames at all.
    ``estimator_delay_s = None`` lets the velocity estimator assume the nominal ``mocap_latency_s``.
    ``imu_rate_hz = None`` samples the IMU at every controller tick (the controller's rate), as an
    autopilot whose rate loop runs on each new gyro sample.
    """

    imu_rate_hz: float | None = None
    gyro_noise_sd_rad_s: float = 2.0e-3
    gyro_bias_sd_rad_s: float = 0.0
    accel_noise_sd_mps2: float = 0.03
    attitude_noise_sd_deg: float = 0.15
    attitude_noise_tau_s: float = 0.1
    mocap_rate_hz: float = 100.0
    mocap_pos_noise_sd_m: float = 4.0e-4
    mocap_latency_s: float = 0.020
    mocap_jitter_sd_s: float = 0.003
    mocap_drop_prob: float = 0.0075
    mocap_max_age_s: float = 0.1
    mocap_outages: tuple = ()
    joint_pos_noise_sd_rad: float = 1.0e-4
    joint_vel_noise_sd_rad_s: float = 1.0e-3
    estimator_accel_noise_sd_mps2: float = 0.35
    estimator_pos_noise_sd_m: float = 3.0e-3
    estimator_delay_s: float | None = None

    # (low, high, low inclusive) for every float field: the valid ranges, stated once.
    _RANGES = {
        "imu_rate_hz": (1.0, 1.0e5, True), "mocap_rate_hz": (1.0, 1.0e4, True),
        "mocap_latency_s": (0.0, 1.0, True), "mocap_jitter_sd_s": (0.0, 0.1, True),
        "mocap_drop_prob": (0.0, 0.99, True), "mocap_max_age_s": (0.0, 10.0, False),
        "attitude_noise_tau_s": (0.0, 100.0, True),
        "estimator_accel_noise_sd_mps2": (0.0, 100.0, False),
        "estimator_pos_noise_sd_m": (0.0, 10.0, False),
    }

    def __post_init__(self):
        for f in dataclasses.fields(self):
            name, val = f.name, getattr(self, f.name)
            if name == "mocap_outages":
                windows = []
                for w in val:
                    if (len(w) != 2 or not all(isinstance(x, (int, float)) for x in w)
                            or not 0.0 <= w[0] < w[1]):
                        raise ConfigError(f"sensors.mocap_outages: window {w!r} must be [t_start_s, t_end_s] "
                                          "with 0 <= t_start_s < t_end_s")
                    windows.append((float(w[0]), float(w[1])))
                object.__setattr__(self, name, tuple(windows))
                continue
            if name in ("estimator_delay_s", "imu_rate_hz") and val is None:
                continue
            if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
                raise ConfigError(f"sensors.{name}={val!r} must be a finite number")
            lo, hi, lo_incl = self._RANGES.get(name, (0.0, 1.0e3, True))
            ok = (val >= lo if lo_incl else val > lo) and val <= hi
            if not ok:
                bracket = "[" if lo_incl else "("
                raise ConfigError(f"sensors.{name}={val!r} is outside the valid range {bracket}{lo}, {hi}]")
            object.__setattr__(self, name, float(val))

    def replace(self, **changes) -> "SensorConfig":
        """A copy with some fields changed (validated); unknown names raise ConfigError."""
        known = {f.name for f in dataclasses.fields(self)}
        for k in changes:
            if k not in known:
                raise ConfigError(f"sensors.{k} is not a sensor setting; valid: {', '.join(sorted(known))}")
        return dataclasses.replace(self, **changes)

    @classmethod
    def noiseless(cls, **changes) -> "SensorConfig":
        """Perfect, instantaneous sensors (for tests that need the truth through the sensor path)."""
        base = dict(gyro_noise_sd_rad_s=0.0, accel_noise_sd_mps2=0.0, attitude_noise_sd_deg=0.0,
                    mocap_pos_noise_sd_m=0.0, mocap_latency_s=0.0, mocap_jitter_sd_s=0.0,
                    mocap_drop_prob=0.0, joint_pos_noise_sd_rad=0.0, joint_vel_noise_sd_rad_s=0.0)
        base.update(changes)
        return cls(**base)

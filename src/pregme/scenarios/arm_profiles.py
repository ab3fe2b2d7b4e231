"""Named joint-trajectory profiles for the arm (the paper's arm motions, Sections IV-V).

Every profile is a pose offset plus sinusoids per joint, faded in by a quintic ramp
``s(t) = 10u³ - 15u⁴ + 6u⁵`` (``u = t / ramp_s``) so that it starts at the zero pose at rest with
continuous velocity and acceleration::

    q_ref(t)  = s(t) · y(t),          y(t) = q_offset + Σ_k A_k sin(ω_k t + φ_k)
    qd_ref(t) = s'(t) · y(t) + s(t) · y'(t)

The amplitudes are chosen so that the end effector, on the plant's joint PID with the base held
still, reaches the paper's peak numbers (``benchmarks/plant_arm_profile_peaks.py`` measures them):

==============  =======================================================================
``hold``        the arm still in its zero pose (hanging straight down)
``fast_swing``  end-effector up to 0.76 m/s and 9.28 rad/s relative to the base (Sec. IV)
``staff_twirl`` last joint at 5.6 rad/s peak (back and forth: the joint's range is ±π);
                end-effector 0.51 m/s (Sec. V-A)
``shake``       end-effector 1.02 m/s and 5.10 m/s² (Sec. V-B): a 0.8 Hz shake of joint 2
                with the elbow bent
==============  =======================================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from pregme.errors import ConfigError

N_JOINTS = 6


@dataclass(frozen=True)
class Sinusoid:
    """``amplitude · sin(omega · t + phase)`` on one joint (index 0..5); rad, rad/s, rad."""

    joint: int
    amplitude: float
    omega: float
    phase: float = 0.0


@dataclass(frozen=True)
class ArmProfile:
    """A joint-trajectory profile. See the module docstring for the formula.

    Attributes
    ----------
    name : str
    q_offset : tuple of 6 float
        Pose the motion is centred on, rad.
    terms : tuple of Sinusoid
    ramp_s : float
        Fade-in time, s (> 0).
    paper_peaks : dict
        The paper's peak numbers this profile is meant to reach, by TruthState-derived name.
    """

    name: str
    q_offset: tuple[float, ...] = (0.0,) * N_JOINTS
    terms: tuple[Sinusoid, ...] = ()
    ramp_s: float = 1.0
    paper_peaks: dict = field(default_factory=dict)

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Joint angle (rad) and rate (rad/s) references at time ``t`` (s) since the profile started."""
        if not math.isfinite(t):
            raise ConfigError(f"t={t!r} s must be finite")
        t = max(float(t), 0.0)
        y = np.asarray(self.q_offset, dtype=float).copy()
        yd = np.zeros(N_JOINTS)
        for s in self.terms:
            y[s.joint] += s.amplitude * math.sin(s.omega * t + s.phase)
            yd[s.joint] += s.amplitude * s.omega * math.cos(s.omega * t + s.phase)
        u = min(t / self.ramp_s, 1.0)
        ramp = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
        ramp_d = 30.0 * u * u * (1.0 - u) ** 2 / self.ramp_s if u < 1.0 else 0.0
        return ramp * y, ramp_d * y + ramp * yd


_TWO_PI = 2.0 * math.pi

PROFILES: dict[str, ArmProfile] = {
    p.name: p
    for p in [
        ArmProfile("hold"),
        ArmProfile(
            "fast_swing",
            terms=(
                Sinusoid(0, 0.50, _TWO_PI * 0.5),
                Sinusoid(1, 0.34, _TWO_PI * 0.5, 0.5),
                Sinusoid(2, 0.30, _TWO_PI * 0.5, 1.5),
                Sinusoid(3, 0.65, _TWO_PI * 0.7),
                Sinusoid(4, 0.40, _TWO_PI * 0.7, 0.8),
                Sinusoid(5, 0.90, 6.0),
            ),
            paper_peaks={"ee_speed_mps": 0.76, "ee_angular_speed_radps": 9.28},
        ),
        ArmProfile(
            "staff_twirl",
            q_offset=(0.0, 0.0, 0.5, 0.0, 0.0, 0.0),
            terms=(
                Sinusoid(0, 0.60, _TWO_PI * 0.25),
                Sinusoid(1, 0.57, _TWO_PI * 0.25, 0.5),
                Sinusoid(3, 1.00, _TWO_PI * 0.4),
                Sinusoid(5, 2.80, 2.0),
            ),
            paper_peaks={"ee_speed_mps": 0.51, "last_joint_speed_radps": 5.6},
        ),
        ArmProfile(
            "shake",
            q_offset=(0.0, 0.3, -0.6, 0.0, 0.0, 0.0),
            terms=(
                Sinusoid(1, 0.35, 5.0),
            ),
            paper_peaks={"ee_speed_mps": 1.02, "ee_accel_mps2": 5.10},
        ),
    ]
}


def list_profiles() -> list[str]:
    """Names of the available profiles."""
    return list(PROFILES)


def get_profile(name: str) -> ArmProfile:
    """The profile called ``name``.

    Raises
    ------
    ConfigError
        If there is no such profile.
    """
    if name not in PROFILES:
        raise ConfigError(f"arm profile={name!r} is unknown; valid: {list(PROFILES)}")
    return PROFILES[name]


PAYLOAD_OF_PROFILE = {"staff_twirl": "staff", "shake": "shaker"}

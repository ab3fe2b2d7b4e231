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

N_JOINTS = 6  # the paper's arm (the profiles below); any other arm: derived_profile


@dataclass(frozen=True)
class Sinusoid:
    """``amplitude · sin(omega · t + phase)`` on one joint (index 0..k-1); rad, rad/s, rad."""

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
    q_offset : tuple of k float
        Pose the motion is centred on, rad (k = 6 for the paper's profiles below).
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
        yd = np.zeros(len(y))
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


# ---- Any arm: the profiles derived from its joint ranges ----------------------------------------
#
# An arm that is not the paper's (another joint count, or ranges the paper's motions leave) flies
# profiles of the same kind derived from its joint ranges. On joint j, with c_j the zero pose
# clipped into [lo_j, hi_j] and room_j = min(hi_j - c_j, c_j - lo_j) the travel on both sides:
#
# * ``fast_swing``: every joint swings about c_j, the proximal half of the chain at 0.5 Hz, the
#   distal half at 0.7 Hz, the last joint at 6 rad/s (the paper's frequencies), with the paper's
#   phases in turn; amplitude s · min(0.5 room_j, 0.65 rad) (the last joint 0.9 rad);
# * ``staff_twirl``: the last joint twirls back and forth at the paper's 5.6 rad/s peak (amplitude
#   min(2.8 rad, 0.9 room), frequency 5.6 / amplitude), the elbow (joint 3) bent 0.5 rad, the
#   first two joints swing at 0.25 Hz with amplitude s · min(0.5 room_j, 0.6 rad);
# * ``shake``: the shoulder (joint 2; joint 1 on a one-joint arm) shakes at 5 rad/s (0.8 Hz) with
#   amplitude s · min(0.9 room, 1.0 rad), the elbow bent -0.6 rad;
# * ``hold``: every joint at c_j.
#
# The scale s in (0, 1] is the one at which the end effector's peak speed relative to the base,
# along the reference, reaches the paper's number for the profile (DERIVED_PEAK_EE_SPEED_MPS);
# s = 1 when the arm cannot reach it (and the twirl alone may exceed it). The sim layer finds s from the arm's kinematics
# (pregme.sim.arm_motion); this module only writes the shape.

#: The paper's peak end-effector speeds relative to the base that the derived profiles are scaled to.
DERIVED_PEAK_EE_SPEED_MPS = {"fast_swing": 0.76, "staff_twirl": 0.51, "shake": 1.02}

_PAPER_PHASES = (0.0, 0.5, 1.5, 0.0, 0.8)


def fits(profile: ArmProfile, lo, hi) -> bool:
    """Whether ``profile`` is written for this many joints and stays inside the ranges ``[lo, hi]``."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    if len(profile.q_offset) != len(lo):
        return False
    reach = np.zeros(len(lo))
    for s in profile.terms:
        reach[s.joint] += abs(s.amplitude)
    off = np.asarray(profile.q_offset, dtype=float)
    return bool(np.all(off - reach >= lo) and np.all(off + reach <= hi) and np.all((lo <= 0.0) & (hi >= 0.0)))


def derived_profile(name: str, lo, hi, scale: float = 1.0) -> ArmProfile:
    """The profile ``name`` derived for an arm with joint ranges ``[lo, hi]`` (rad, one per joint)
    at amplitude scale ``scale`` in [0, 1] (the rule above).

    Raises
    ------
    ConfigError
        If there is no such profile, the ranges are not ``lo < hi``, or ``scale`` is outside [0, 1].
    """
    get_profile(name)
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    k = len(lo)
    if k == 0 or lo.shape != hi.shape or not np.all(lo < hi):
        raise ConfigError(f"joint ranges lo={lo.tolist()}, hi={hi.tolist()} must be one [low, high] per joint, low < high")
    if not (math.isfinite(scale) and 0.0 <= scale <= 1.0):
        raise ConfigError(f"scale={scale!r} is out of range; valid: [0, 1]")
    c = np.clip(0.0, lo, hi)
    room = np.minimum(hi - c, c - lo)
    offset = c.copy()
    terms = []
    if name == "fast_swing":
        for j in range(k):
            last = j == k - 1 and k > 1
            omega = 6.0 if last else _TWO_PI * (0.5 if j < k / 2 else 0.7)
            amp = min(0.5 * room[j], 0.9 if last else 0.65)
            terms.append(Sinusoid(j, float(scale * amp), float(omega), _PAPER_PHASES[j % len(_PAPER_PHASES)]))
    elif name == "staff_twirl":
        if k >= 3:
            offset[2] = np.clip(c[2] + 0.5, lo[2], hi[2])
        for j, phase in ((0, 0.0), (1, 0.5)):
            if j < k - 1:
                terms.append(Sinusoid(j, float(scale * min(0.5 * room[j], 0.6)), _TWO_PI * 0.25, phase))
        amp = float(min(2.8, 0.9 * room[-1]))
        terms.append(Sinusoid(k - 1, amp, 5.6 / amp))
    elif name == "shake":
        j = 1 if k > 1 else 0
        if k >= 3:
            offset[2] = np.clip(c[2] - 0.6, lo[2], hi[2])
        terms.append(Sinusoid(j, float(scale * min(0.9 * room[j], 1.0)), 5.0))
    # the offset plus the swing stays inside the ranges
    reach = np.zeros(k)
    for s in terms:
        reach[s.joint] += abs(s.amplitude)
    offset = np.clip(offset, lo + reach, hi - reach)
    base = PROFILES[name]
    return ArmProfile(name, q_offset=tuple(float(x) for x in offset), terms=tuple(terms), ramp_s=base.ramp_s,
                      paper_peaks=dict(base.paper_peaks))

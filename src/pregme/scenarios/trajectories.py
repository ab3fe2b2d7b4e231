"""Reference trajectories of the base: analytic position, velocity and acceleration (NED, SI).

A trajectory is a chain of segments, each starting where the previous one ended:

* ``hold``     stay at the current point.
* ``step``     jump to a new setpoint at the segment's start (a *new manoeuvre*: controllers with a
               performance envelope restart it there); velocity and acceleration zero.
* ``move``     minimum-jerk (quintic) transfer to a point: v and a are zero at both ends.
* ``cruise``   straight line to a point at a constant speed, with smooth speed ramps at both ends.
* ``circle``   horizontal circle through the current point.
* ``figure8``  horizontal figure-eight through the current point:
               ``x = a_x sin(4π s/T)``, ``y = a_y sin(2π s/T)`` (the paper's lemniscate).

``cruise``, ``circle`` and ``figure8`` are paths ``f(s)`` traversed with a time warp ``s(τ)`` whose
rate ``s'`` rises from 0 to 1 over ``ramp_in_s`` and falls back to 0 over ``ramp_out_s`` with a
smoothstep ``σ(x) = 3x² - 2x³``. Then ``v = f'(s) s'`` and ``a = f''(s) s'² + f'(s) s''`` are
continuous, and both are zero where a ramp starts or ends (the "smooth start").
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

_ZERO3 = np.zeros(3)


class TimeWarp:
    """Path parameter ``s(τ)`` (s) whose rate ramps smoothly from 0 to 1 and back to 0.

    Parameters
    ----------
    duration_s : float
        Length of the segment, s (> 0).
    ramp_in_s, ramp_out_s : float
        Lengths of the speed-up and slow-down ramps, s (>= 0, together at most ``duration_s``).
    """

    def __init__(self, duration_s: float, ramp_in_s: float = 0.0, ramp_out_s: float = 0.0):
        if not duration_s > 0.0:
            raise ValueError(f"duration_s={duration_s!r} must be > 0")
        if ramp_in_s < 0.0 or ramp_out_s < 0.0 or ramp_in_s + ramp_out_s > duration_s + 1e-12:
            raise ValueError(f"ramps ({ramp_in_s!r}, {ramp_out_s!r}) s must be >= 0 and together "
                             f"at most duration_s={duration_s!r}")
        self.duration_s = float(duration_s)
        self.ramp_in_s = float(ramp_in_s)
        self.ramp_out_s = float(ramp_out_s)
        self.s_end = self.duration_s - 0.5 * (self.ramp_in_s + self.ramp_out_s)

    @staticmethod
    def path_time(path_length_s: float, ramp_in_s: float, ramp_out_s: float) -> float:
        """Segment duration (s) whose warp ends at ``s = path_length_s``."""
        return path_length_s + 0.5 * (ramp_in_s + ramp_out_s)

    def __call__(self, tau: float) -> tuple[float, float, float]:
        """``(s, s', s'')`` at local time ``tau`` (clamped to the segment)."""
        tau = min(max(tau, 0.0), self.duration_s)
        r_in, r_out, d = self.ramp_in_s, self.ramp_out_s, self.duration_s
        if r_in > 0.0 and tau < r_in:
            x = tau / r_in
            return r_in * (x**3 - 0.5 * x**4), x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x) / r_in
        if r_out > 0.0 and tau > d - r_out:
            x = (d - tau) / r_out
            return (self.s_end - r_out * (x**3 - 0.5 * x**4), x * x * (3.0 - 2.0 * x),
                    -6.0 * x * (1.0 - x) / r_out)
        return tau - 0.5 * r_in, 1.0, 0.0


class Segment:
    """One piece of a trajectory; ``evaluate(tau)`` gives ``(p, v, a)`` at local time ``tau``."""

    kind = "segment"
    new_manoeuvre = False
    duration_s: float
    start: np.ndarray

    def evaluate(self, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    @property
    def end(self) -> np.ndarray:
        return self.evaluate(self.duration_s)[0]


class Hold(Segment):
    kind = "hold"

    def __init__(self, start, duration_s: float):
        self.start = np.array(start, dtype=float)
        self.duration_s = float(duration_s)

    def evaluate(self, tau):
        return self.start.copy(), _ZERO3.copy(), _ZERO3.copy()


class Step(Hold):
    """Jump to ``target`` at the segment's start and hold it."""

    kind = "step"
    new_manoeuvre = True

    def __init__(self, start, target, duration_s: float):
        super().__init__(target, duration_s)
        self.origin = np.array(start, dtype=float)


class MinJerkMove(Segment):
    """Quintic ``p0 + (p1 - p0) m(τ/D)``, ``m = 10x³ - 15x⁴ + 6x⁵``."""

    kind = "move"

    def __init__(self, start, target, duration_s: float):
        if not duration_s > 0.0:
            raise ValueError(f"duration_s={duration_s!r} must be > 0")
        self.start = np.array(start, dtype=float)
        self.delta = np.array(target, dtype=float) - self.start
        self.duration_s = float(duration_s)

    def evaluate(self, tau):
        d = self.duration_s
        x = min(max(tau / d, 0.0), 1.0)
        m = x**3 * (10.0 + x * (-15.0 + 6.0 * x))
        dm = 30.0 * x * x * (1.0 - x) ** 2 / d
        ddm = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (d * d)
        return self.start + m * self.delta, dm * self.delta, ddm * self.delta


class WarpedPath(Segment):
    """A path ``f(s)`` traversed with a :class:`TimeWarp`; subclasses give ``f, f', f''``."""

    def __init__(self, start, warp: TimeWarp):
        self.start = np.array(start, dtype=float)
        self.warp = warp
        self.duration_s = warp.duration_s

    def path(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def evaluate(self, tau):
        s, ds, dds = self.warp(tau)
        f, df, ddf = self.path(s)
        return f, df * ds, ddf * (ds * ds) + df * dds


class Cruise(WarpedPath):
    """Straight line to ``target`` at ``speed_mps`` with smooth ramps of ``ramp_s`` at both ends."""

    kind = "cruise"

    def __init__(self, start, target, speed_mps: float, ramp_s: float):
        start = np.array(start, dtype=float)
        delta = np.array(target, dtype=float) - start
        length = float(np.linalg.norm(delta))
        if not speed_mps > 0.0 or not length > 0.0:
            raise ValueError(f"cruise needs speed_mps={speed_mps!r} > 0 and a target away from the start")
        self.velocity = delta / length * speed_mps
        super().__init__(start, TimeWarp(TimeWarp.path_time(length / speed_mps, ramp_s, ramp_s),
                                         ramp_s, ramp_s))

    def path(self, s):
        return self.start + self.velocity * s, self.velocity, _ZERO3


class Circle(WarpedPath):
    """Horizontal circle of ``radius_m`` and ``period_s`` starting at the current point.

    The centre is ``radius_m`` behind the start along -x (north); ``direction`` +1 turns from north
    towards east (clockwise seen from above in NED), -1 the other way.
    """

    kind = "circle"

    def __init__(self, start, radius_m: float, period_s: float, warp: TimeWarp, direction: int = 1):
        super().__init__(start, warp)
        self.radius_m = float(radius_m)
        self.omega = 2.0 * math.pi / float(period_s) * direction
        self.centre = self.start - np.array([self.radius_m, 0.0, 0.0])

    def path(self, s):
        th = self.omega * s
        c, sn = math.cos(th), math.sin(th)
        r, w = self.radius_m, self.omega
        return (self.centre + np.array([r * c, r * sn, 0.0]),
                np.array([-r * w * sn, r * w * c, 0.0]),
                np.array([-r * w * w * c, -r * w * w * sn, 0.0]))


class FigureEight(WarpedPath):
    """``x = a_x sin(4π s/T)``, ``y = a_y sin(2π s/T)`` about the start point (z constant)."""

    kind = "figure8"

    def __init__(self, start, amp_x_m: float, amp_y_m: float, period_s: float, warp: TimeWarp):
        super().__init__(start, warp)
        self.amp = (float(amp_x_m), float(amp_y_m))
        self.omega = 2.0 * math.pi / float(period_s)

    def path(self, s):
        ax, ay = self.amp
        w = self.omega
        sx, cx = math.sin(2.0 * w * s), math.cos(2.0 * w * s)
        sy, cy = math.sin(w * s), math.cos(w * s)
        return (self.start + np.array([ax * sx, ay * sy, 0.0]),
                np.array([2.0 * w * ax * cx, w * ay * cy, 0.0]),
                np.array([-4.0 * w * w * ax * sx, -w * w * ay * sy, 0.0]))


@dataclass(frozen=True)
class RefSample:
    """The reference at one instant (NED): position (m), velocity (m/s), acceleration (m/s²)."""

    p_W: np.ndarray
    v_W: np.ndarray
    a_W: np.ndarray
    segment: int


class Trajectory:
    """Segments laid end to end from ``t = 0``; after the last one, its end point is held (with zero
    velocity and acceleration: continuous only if the last segment ends at rest, see
    :meth:`ends_at_rest`).

    Parameters
    ----------
    segments : sequence of Segment
        Each one starting where the previous one ends (see :func:`build_trajectory`).
    """

    def __init__(self, segments):
        if not segments:
            raise ValueError("a trajectory needs at least one segment")
        self.segments = tuple(segments)
        self.starts = np.concatenate([[0.0], np.cumsum([s.duration_s for s in self.segments])])
        self._starts = [float(x) for x in self.starts]  # bisect on a list: cheaper than numpy per call
        self.duration_s = float(self.starts[-1])
        self._final = self.segments[-1].end

    def segment_index(self, t: float) -> int:
        """Index of the segment active at time ``t`` (the last one after the end)."""
        i = bisect.bisect_right(self._starts, t) - 1
        return min(max(i, 0), len(self.segments) - 1)

    def ends_at_rest(self, tol: float = 1e-9) -> bool:
        """True if velocity and acceleration are zero at the end of the last segment."""
        _, v, a = self.segments[-1].evaluate(self.segments[-1].duration_s)
        return bool(np.all(np.abs(v) <= tol) and np.all(np.abs(a) <= tol))

    def manoeuvre_start_times(self) -> tuple[float, ...]:
        """Start times (s) of segments that begin a new manoeuvre (setpoint steps)."""
        return tuple(float(self.starts[i]) for i, s in enumerate(self.segments) if s.new_manoeuvre)

    def __call__(self, t: float) -> RefSample:
        i = self.segment_index(t)
        seg = self.segments[i]
        if t > self.duration_s:  # after the end (at it, the last segment still answers)
            return RefSample(self._final.copy(), _ZERO3.copy(), _ZERO3.copy(), i)
        p, v, a = seg.evaluate(t - self._starts[i])
        return RefSample(p, v, a, i)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and accelerations at times ``t``; each of shape (len(t), 3)."""
        out = [self(float(ti)) for ti in np.asarray(t, dtype=float)]
        return (np.array([o.p_W for o in out]), np.array([o.v_W for o in out]),
                np.array([o.a_W for o in out]))


def build_trajectory(start_p_W, specs) -> Trajectory:
    """Chain segments from specifications.

    Parameters
    ----------
    start_p_W : array_like (3,)
        Where the first segment starts, NED, m.
    specs : iterable of mapping
        Each with ``kind`` and that kind's fields (as in :class:`pregme.scenarios.SegmentSpec`):
        ``duration_s``; ``to`` (3,) for step/move/cruise; ``speed_mps``, ``ramp_s`` for cruise;
        ``radius_m``, ``period_s``, ``direction`` for circle; ``amp_x_m``, ``amp_y_m``, ``period_s`` for
        figure8; ``ramp_in_s``, ``ramp_out_s`` for circle and figure8.
    """
    p = np.array(start_p_W, dtype=float)
    segments: list[Segment] = []
    for spec in specs:
        g = spec.get if isinstance(spec, dict) else (lambda k, d=None, _s=spec: getattr(_s, k, d))
        kind = g("kind")
        if kind == "hold":
            seg: Segment = Hold(p, g("duration_s"))
        elif kind == "step":
            seg = Step(p, g("to"), g("duration_s"))
        elif kind == "move":
            seg = MinJerkMove(p, g("to"), g("duration_s"))
        elif kind == "cruise":
            seg = Cruise(p, g("to"), g("speed_mps"), g("ramp_s", 0.0))
        elif kind in ("circle", "figure8"):
            warp = TimeWarp(g("duration_s"), g("ramp_in_s", 0.0) or 0.0, g("ramp_out_s", 0.0) or 0.0)
            if kind == "circle":
                seg = Circle(p, g("radius_m"), g("period_s"), warp, int(g("direction", 1) or 1))
            else:
                seg = FigureEight(p, g("amp_x_m"), g("amp_y_m"), g("period_s"), warp)
        else:
            raise ValueError(f"segment kind={kind!r} is not known; valid: "
                             "hold, step, move, cruise, circle, figure8")
        segments.append(seg)
        p = seg.end
    return Trajectory(segments)

"""Parameter checker for the conditions of Theorems 1 and 2 and the lemma (DESIGN.md, "Conditions").

Per loop (position, attitude) and axis i, with ``κ_i = δ_f/(Λ_ii λmin(K))`` and
``κ_b,i = δ_b/(Λ_ii λmin(K))``, ``e0_i = |ξ̃_i(0)|``, ``b_i = l_i ξ̃_i(0) + ξ̃_i'(0)``:

(a) ``κ_i < min(ρ∞_i, ρ0_i − e0_i)``
(b) ``c_i > |b_i| / (ρ0_i − e0_i − κ_i)``       (the lemma with ε = κ_i: then |β_i| < ρ_i − κ_i)
(c) ``ρ0_i > (e0_i + κ_b,i − ρ∞_i) e^{l_i t_f} + ρ∞_i``

``δ_f`` is the ESO error bound after convergence, ``δ_b`` before it (at most the coupling's bound,
since Δ̂ starts at 0), ``t_f`` the convergence time. Unless given, ``t_f`` is estimated as the time
the linearised observer error needs to decay from δ_b to δ_f at the small-error bandwidth
``k = α g'(0)/ε``: ``t_f = ln(δ_b/δ_f)/k`` (an estimate, not a bound: the variable gain is faster
for large errors, noise and a fast-changing Δ make it slower).

Margins are "how much it passes by" (negative: fails by that much), in the condition's units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pregme.control.config import LoopConfig, PreGMEConfig, _vec3

#: Defaults of the checker's bounds, per loop: (position m/s², attitude rad/s²).
DEFAULT_DELTA_F = (0.2, 2.0)
DEFAULT_DELTA_B = (2.0, 20.0)
#: The setpoint scenario's initial position error (NED, m): from (0,0,-1.5) to (0.8,-0.8,-0.7).
DEFAULT_INITIAL_ERROR = (-0.8, 0.8, -0.8)


@dataclass(frozen=True)
class AxisCheck:
    """Result for one loop and axis. ``margin_*`` > 0 means the condition holds."""

    loop: str
    axis: int
    e0: float
    b: float
    kappa_f: float
    kappa_b: float
    t_f: float
    margin_a: float
    margin_b: float
    margin_c: float
    c_min: float
    rho0_min: float
    a_fixable: bool  # (a)'s ρ∞ part does not depend on ρ0 or c

    @property
    def ok_a(self) -> bool:
        return self.margin_a > 0

    @property
    def ok_b(self) -> bool:
        return self.margin_b > 0

    @property
    def ok_c(self) -> bool:
        return self.margin_c > 0

    @property
    def ok(self) -> bool:
        return self.ok_a and self.ok_b and self.ok_c


@dataclass(frozen=True)
class ConditionReport:
    """All axes of both loops; ``ok`` when every condition holds."""

    config_name: str
    axes: tuple[AxisCheck, ...]

    @property
    def ok(self) -> bool:
        return all(a.ok for a in self.axes)

    def failures(self) -> list[str]:
        """One line per failing condition: loop, axis, condition and by how much."""
        out = []
        for a in self.axes:
            for cond, m in (("a", a.margin_a), ("b", a.margin_b), ("c", a.margin_c)):
                if not m > 0:
                    out.append(f"{a.loop}[{'xyz'[a.axis]}] condition ({cond}) fails by {-m:.4g}")
        return out

    def table(self) -> str:
        """A fixed-width table, one row per loop and axis."""
        head = (f"{'loop':<9}{'axis':<5}{'|xi0|':>9}{'kappa_f':>10}{'t_f[s]':>9}"
                f"{'(a)':>12}{'(b)':>12}{'(c)':>12}{'c_min':>10}{'rho0_min':>11}  ok")
        rows = [f"conditions of Theorems 1-2 for config {self.config_name!r} (margins > 0 pass)", head]
        for a in self.axes:
            rows.append(f"{a.loop:<9}{'xyz'[a.axis]:<5}{a.e0:>9.4g}{a.kappa_f:>10.4g}{a.t_f:>9.3g}"
                        f"{_fmt(a.margin_a):>12}{_fmt(a.margin_b):>12}{_fmt(a.margin_c):>12}"
                        f"{_fmt(a.c_min):>10}{_fmt(a.rho0_min):>11}  {'yes' if a.ok else 'NO'}")
        return "\n".join(rows)


def _fmt(x: float) -> str:
    return f"{x:.4g}" if math.isfinite(x) else ("inf" if x > 0 else "-inf")


def _check_loop(name: str, loop: LoopConfig, bandwidth: np.ndarray, xi0, xi0_dot, delta_f: float,
                delta_b: float, t_f) -> list[AxisCheck]:
    lam_min_K = min(loop.K)
    out = []
    for i in range(3):
        e0 = abs(xi0[i])
        b = loop.l[i] * xi0[i] + xi0_dot[i]
        gain = loop.Lambda[i] * lam_min_K
        kf, kb = delta_f / gain, delta_b / gain
        if t_f is None:
            tf = math.log(delta_b / delta_f) / bandwidth[i] if delta_b > delta_f else 0.0
        else:
            tf = float(t_f)
        rho0, rinf, l, c = loop.rho0[i], loop.rho_inf[i], loop.l[i], loop.c[i]
        margin_a = min(rinf, rho0 - e0) - kf
        room = rho0 - e0 - kf
        c_min = abs(b) / room if room > 0 else math.inf
        margin_b = c - c_min
        with np.errstate(over="ignore"):
            growth = float(np.exp(l * tf))
        bound_c = (e0 + kb - rinf) * growth + rinf
        if not math.isfinite(bound_c):
            bound_c = math.inf
        margin_c = rho0 - bound_c
        rho0_min = max(e0 + kf, e0 + kf + abs(b) / c, bound_c, rinf)
        out.append(AxisCheck(name, i, e0, b, kf, kb, tf, margin_a, margin_b, margin_c, c_min,
                             rho0_min, kf < rinf))
    return out


def check_conditions(config: PreGMEConfig, *, initial_error=DEFAULT_INITIAL_ERROR,
                     initial_error_rate=(0.0, 0.0, 0.0), initial_attitude_error=(0.0, 0.0, 0.0),
                     initial_attitude_error_rate=(0.0, 0.0, 0.0), delta_f=DEFAULT_DELTA_F,
                     delta_b=DEFAULT_DELTA_B, t_f=(None, None)) -> ConditionReport:
    """Evaluate conditions (a)-(c) on every axis of both loops.

    Parameters
    ----------
    config : PreGMEConfig
    initial_error, initial_error_rate : (3,)
        ξ̃_p(0) = p(0) − p_d(0) (m) and its rate (m/s).
    initial_attitude_error, initial_attitude_error_rate : (3,)
        q̃_v(0) (dimensionless) and its rate (1/s).
    delta_f, delta_b : (2,) float
        ESO error bounds after / before convergence, (position m/s², attitude rad/s²), > 0.
    t_f : (2,) float or None
        Convergence times, s (None: estimated from the small-error bandwidth, see module doc).

    Raises
    ------
    ConfigError
        Non-finite or non-positive bounds, |q̃_v(0)| > 1.
    """
    cfg = config.validated()
    xi0 = _vec3("initial_error", initial_error)
    xi0d = _vec3("initial_error_rate", initial_error_rate)
    q0 = _vec3("initial_attitude_error", initial_attitude_error, low=-1.0, high=1.0,
               low_inclusive=True, high_inclusive=True)
    q0d = _vec3("initial_attitude_error_rate", initial_attitude_error_rate)
    df = _pair("delta_f", delta_f)
    db = _pair("delta_b", delta_b)
    tf = tuple(None if v is None else _pair("t_f", (v, v), allow_zero=True)[0] for v in t_f)
    from pregme.control.core import VariableGainESO  # the core's own bandwidth, not a re-derivation

    axes = []
    for k, (name, loop, e, ed) in enumerate((("position", cfg.position, xi0, xi0d),
                                             ("attitude", cfg.attitude, q0, q0d))):
        bw = VariableGainESO(loop.alpha, loop.eps, cfg.w, cfg.d, cfg.observer_gain).small_error_bandwidth()
        axes += _check_loop(name, loop, bw, e, ed, df[k], db[k], tf[k])
    return ConditionReport(cfg.name, tuple(axes))


def _pair(name: str, value, allow_zero: bool = False) -> tuple[float, float]:
    v = np.asarray(value, dtype=float).reshape(-1)
    if v.size == 1:
        v = np.repeat(v, 2)
    if v.size != 2:
        from pregme.errors import ConfigError
        raise ConfigError(f"{name}={value!r}: expected 1 or 2 numbers (position, attitude)")
    _vec3(name, (v[0], v[1], v[1]), low=0.0, low_inclusive=allow_zero)
    return float(v[0]), float(v[1])

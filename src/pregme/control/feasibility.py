"""Actuator feasibility of a manoeuvre: what the preset trajectory and the laws ask of the rotors.

For a manoeuvre (a setpoint step, or a reference trajectory with its restart times) the position
law asks, while the error rides its preset trajectory (z = 0, Δ̂ = 0),
``T_vec(t) = m (g n − p_d''(t) − β''(t))``; its norm is the collective thrust, its angle to n the
tilt. The torque is what the attitude law commands to follow the resulting R_d through the
motor lag, at the configured rates: the linearised loop of :mod:`pregme.control.margins`
(:meth:`~pregme.control.margins.AxisModel.track`, with the core's ω_d clamps) driven by the
feed-forward, ``τ_i = I_ii a_c,i``. The same simulation gives the attitude error θ − θ_d
(q̃_v ≈ half of it) and the position error's deviation z from β, which are held against the
envelopes ρ_q and ρ_p.

Checks (each a demand against a limit, failing when the demand exceeds it):

* ``rotor thrust``: the largest rotor thrust ``T/4 + Σ_i |W⁻¹|_{r,i} |τ_i|`` (worst sign
  combination of the torques, W the rotor-to-wrench matrix) against ``thrust_max_N``; and the
  smallest against ``thrust_min_N``;
* ``tilt``: the angle of T_vec to the vertical against the configuration's tilt limit
  (``tilt_max_rad``, default 45°, PX4's MPC_TILTMAX_AIR default);
* ``attitude envelope``: max |q̃_v,i|/ρ_q,i(t) < 1 (ρ_q restarts with the manoeuvre only if
  ``restart_attitude_on_manoeuvre``; otherwise it is taken at ρ∞, where it is after the start);
* ``position envelope``: max |β_i + z_i|/ρ_p,i(t) < 1.

It is a linearised prediction (no saturation, no coupling Δ, small attitude errors); beyond the
limits the real loop saturates and the prediction stops being one: that is the point of failing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pregme.control.config import PreGMEConfig, _scalar, _vec3
from pregme.control.margins import Timing, axis_models
from pregme.errors import ConfigError
from pregme.vehicle import rotor_wrench_matrix

#: Tilt limit used when the configuration has none, degrees (PX4's MPC_TILTMAX_AIR default).


@dataclass(frozen=True)
class Demand:
    """One check: ``demand`` against ``limit`` (same unit); ``ok`` when within it."""

    name: str
    demand: float
    limit: float
    unit: str
    at_s: float          # time of the peak, s (from the step, or from the scenario's start)
    upper: bool = True   # the demand must stay below the limit (False: above it)

    @property
    def ok(self) -> bool:
        return self.demand <= self.limit if self.upper else self.demand >= self.limit


@dataclass(frozen=True)
class FeasibilityReport:
    manoeuvre: str
    config_name: str
    checks: tuple[Demand, ...]
    peak_torque_Nm: tuple[float, float, float]
    available_torque_Nm: tuple[float, float]   # roll, pitch torque at hover thrust with nothing else asked

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)

    def failures(self) -> list[str]:
        return [f"feasibility[{self.manoeuvre}]: {c.name} {c.demand:.4g}{_u(c.unit)} "
                f"{'>' if c.upper else '<'} {c.limit:.4g}{_u(c.unit)} (at t = {c.at_s:.3f} s)"
                for c in self.checks if not c.ok]

    def table(self) -> str:
        lines = [f"actuator feasibility of {self.manoeuvre} for config {self.config_name!r} "
                 f"(linearised prediction, no saturation): peak torque "
                 f"({', '.join(f'{x:.3g}' for x in self.peak_torque_Nm)}) N·m; roll/pitch torque available at "
                 f"hover ({self.available_torque_Nm[0]:.3g}, {self.available_torque_Nm[1]:.3g}) N·m",
                 f"{'check':<26}{'demand':>11}{'limit':>11}  {'unit':<6}{'at t[s]':>8}  ok"]
        for c in self.checks:
            lines.append(f"{c.name:<26}{c.demand:>11.4g}{c.limit:>11.4g}  {c.unit:<6}{c.at_s:>8.3f}  "
                         f"{'yes' if c.ok else 'NO'}")
        return "\n".join(lines)


def _u(unit: str) -> str:
    return f" {unit}" if unit else ""


def tilt_limit_deg(config: PreGMEConfig) -> float:
    """The configuration's tilt limit (``tilt_max_rad``), deg: what the position law caps R_d at."""
    return math.degrees(float(config.tilt_max_rad))


def _wrench_inverse(vehicle) -> np.ndarray:
    return np.linalg.inv(rotor_wrench_matrix(vehicle))  # f = W⁻¹ (τx, τy, τz, T)


def check_manoeuvre(config: PreGMEConfig, vehicle, *, step=None, reference=None, restart_times=(0.0,),
                    duration_s: float | None = None, timing: Timing = Timing(), name: str | None = None,
                    ) -> FeasibilityReport:
    """Feasibility of one manoeuvre (see the module docstring).

    Parameters
    ----------
    step : (3,) or None
        A setpoint step (m, NED) from rest on the old setpoint: ξ̃(0) = −step, ξ̃'(0) = 0.
    reference : callable or None
        Instead of ``step``: ``reference(t) -> (p_d, v_d, a_d)`` (NED, SI), with the manoeuvre
        (re)starts at ``restart_times`` (s; the vehicle is on the reference just before each, so
        ξ̃ jumps by the reference's jump there).
    duration_s : float
        How long to follow (default: 5/l of the position envelope, at least 3 s, for a step; the
        reference's span otherwise).
    timing : Timing
        Rates, motor lag and delay, as for the margins.
    """
    cfg = config.validated()
    if (step is None) == (reference is None):
        raise ConfigError("check_manoeuvre: give exactly one of step=(dx, dy, dz) or reference=")
    m, g = float(vehicle.mass_total_kg), float(vehicle.gravity_mps2)
    P = cfg.position
    l, c = np.array(P.l), np.array(P.c)
    if step is not None:
        s = np.asarray(_vec3("step", step, low=-100.0, high=100.0), dtype=float)
        name = name or f"step ({s[0]:g}, {s[1]:g}, {s[2]:g}) m"
        duration = duration_s if duration_s is not None else max(3.0, 5.0 / float(np.min(l)))

        def reference(t):  # noqa: F811 - the step's reference: constant after the jump
            return s.copy(), np.zeros(3), np.zeros(3)

        jumps = {0.0: (-s, np.zeros(3))}
    else:
        if duration_s is None:
            raise ConfigError("duration_s: needed with a reference")
        duration = duration_s
        name = name or "reference"
        jumps = {}
        for t0 in restart_times:
            before, after = reference(max(t0 - 1e-6, 0.0)), reference(t0)
            jumps[float(t0)] = (np.asarray(before[0]) - np.asarray(after[0]),
                                np.asarray(before[1]) - np.asarray(after[1]))
    duration = _scalar("duration_s", duration, low=0.0, high=600.0)
    starts = sorted(jumps)

    def preset(t):
        """β, β', β'' per axis at absolute time t (the newest restart before t)."""
        t0 = max([s0 for s0 in starts if s0 <= t], default=None)
        if t0 is None:
            return np.zeros(3), np.zeros(3), np.zeros(3)
        xi0, xi0d = jumps[t0]
        b = l * xi0 + xi0d
        tt = t - t0
        E, F = np.exp(-l * tt), np.exp(-c * tt)
        A = xi0 + (b / c) * (1.0 - F)
        return E * A, E * (b * F - l * A), E * (l * l * A - (c + 2 * l) * b * F)

    if not cfg.preset_trajectory:
        def preset(t):  # noqa: F811 - Baseline III: β ≡ 0, the error is the raw step
            return np.zeros(3), np.zeros(3), np.zeros(3)

    dt = 1.0 / timing.validated().attitude_hz
    t = np.arange(int(round(duration / dt))) * dt
    ref_t = [reference(tk) for tk in t]
    pre_t = [preset(tk) for tk in t]
    pre_mid = [preset(tk + 0.5 * dt) for tk in t]
    ref_mid = [reference(tk + 0.5 * dt) for tk in t]
    ff = -np.array([r[2] for r in ref_t]) - np.array([b_[2] for b_ in pre_t])
    ff_mid = -np.array([r[2] for r in ref_mid]) - np.array([b_[2] for b_ in pre_mid])
    voff = np.array([r[1] for r in ref_t]) + np.array([b_[1] for b_ in pre_t])
    models = axis_models(cfg, vehicle, timing)
    # with β ≡ 0 (Baseline III) z is the error itself: it jumps at each restart
    z_jumps = [] if cfg.preset_trajectory else [(int(round(t0 / dt)), *jumps[t0]) for t0 in starts]
    runs = {i: models[key].track(ff[:, i], ff_mid[:, i], voff[:, i],
                                 jumps=[(k0, dz[i], dzd[i]) for k0, dz, dzd in z_jumps])
            for i, key in ((0, "horizontal_x"), (1, "horizontal_y"), (2, "vertical"))}
    # what the position law asks: the feed-forward plus the feedback the lag and the rates cause
    # (x, y from the held desired tilt w/g; z from the thrust command δT/m)
    w_total = np.stack([g * runs[0]["tilt_d"], g * runs[1]["tilt_d"], runs[2]["cmd"]], axis=1)
    T_vec = m * (g * np.array([0.0, 0.0, 1.0]) + w_total)
    T = np.linalg.norm(T_vec, axis=1)
    tilt = np.degrees(np.arccos(np.clip(T_vec[:, 2] / T, -1.0, 1.0)))
    I = np.asarray(vehicle.inertia_base_B, dtype=float)
    # pitch (body y) moves x, roll (body x) moves y
    tau = np.stack([I[0, 0] * runs[1]["cmd"], I[1, 1] * runs[0]["cmd"], np.zeros_like(t)], axis=1)
    Winv = _wrench_inverse(vehicle)
    f_mean = T[:, None] * Winv[:, 3][None, :]
    spread = np.abs(tau) @ np.abs(Winv[:, :3]).T
    f_hi = np.max(f_mean + spread, axis=1)
    f_lo = np.min(f_mean - spread, axis=1)
    # envelopes
    A = cfg.attitude
    t_abs = t
    rho_q = np.array([(np.array(A.rho0) - np.array(A.rho_inf)) * np.exp(-np.array(A.l) * tk) + np.array(A.rho_inf)
                      if cfg.restart_attitude_on_manoeuvre else np.array(A.rho_inf) for tk in t_abs])
    qv = 0.5 * np.stack([runs[1]["att_err"], runs[0]["att_err"], np.zeros_like(t)], axis=1)
    starts_arr = np.array(starts)

    def rho_p_at(tk):
        t0 = starts_arr[starts_arr <= tk].max() if np.any(starts_arr <= tk) else 0.0
        return (np.array(P.rho0) - np.array(P.rho_inf)) * np.exp(-l * (tk - t0)) + np.array(P.rho_inf)

    rho_p = np.array([rho_p_at(tk) for tk in t])
    xi = np.array([b_[0] for b_ in pre_t]) + np.stack([runs[i]["z"] for i in range(3)], axis=1)
    att_use = np.max(np.abs(qv[:, :2]) / rho_q[:, :2], axis=1)
    pos_use = np.max(np.abs(xi) / rho_p, axis=1)
    tilt_max = tilt_limit_deg(cfg)
    k = {n_: int(np.argmax(v)) for n_, v in (("hi", f_hi), ("tilt", tilt), ("att", att_use), ("pos", pos_use),
                                            ("T", T))}
    klo = int(np.argmin(f_lo))
    checks = (
        Demand("max rotor thrust", float(f_hi[k["hi"]]), float(vehicle.thrust_max_N), "N", float(t[k["hi"]])),
        Demand("min rotor thrust", float(f_lo[klo]), float(vehicle.thrust_min_N), "N", float(t[klo]), upper=False),
        Demand("collective thrust", float(T[k["T"]]), 4.0 * float(vehicle.thrust_max_N), "N", float(t[k["T"]])),
        Demand("tilt", float(tilt[k["tilt"]]), tilt_max, "deg", float(t[k["tilt"]])),
        Demand("attitude envelope |q_v|/rho_q", float(att_use[k["att"]]), 1.0, "", float(t[k["att"]])),
        Demand("position envelope |e|/rho_p", float(pos_use[k["pos"]]), 1.0, "", float(t[k["pos"]])),
    )
    hover = m * g / 4.0
    head = min(float(vehicle.thrust_max_N) - hover, hover - float(vehicle.thrust_min_N))
    avail = (head / float(np.max(np.abs(Winv[:, 0]))), head / float(np.max(np.abs(Winv[:, 1]))))
    return FeasibilityReport(name, cfg.name, checks, tuple(float(x) for x in np.max(np.abs(tau), axis=0)), avail)


def check_scenario(config: PreGMEConfig, vehicle, scenario, *, timing: Timing = Timing()) -> FeasibilityReport:
    """Feasibility of a scenario (a :class:`pregme.scenarios.Scenario`): its reference of the base
    and its manoeuvre (re)starts (t = 0 and each setpoint step)."""
    traj = scenario.trajectory()

    def reference(t):
        r = traj(t)
        return np.asarray(r.p_W), np.asarray(r.v_W), np.asarray(r.a_W)

    restarts = tuple(sorted({0.0, *traj.manoeuvre_start_times()}))
    return check_manoeuvre(config, vehicle, reference=reference, restart_times=restarts,
                           duration_s=min(float(scenario.duration_s), traj.duration_s + 3.0),
                           timing=timing, name=f"scenario {scenario.name}")

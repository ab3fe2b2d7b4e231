"""Actuator feasibility of a manoeuvre: what the preset trajectory and the laws ask of the rotors.

For a manoeuvre (a setpoint step, or a reference trajectory with its restart times) the position
law asks, while the error rides its preset trajectory (z = 0, Δ̂ = 0),
``T_vec(t) = m (g n − p_d''(t) − β''(t))``; its norm is the collective thrust, its angle to n the
tilt. β is the core's own: at each (re)start the rate c is the one the core picks
(``feasible_preset``: the core's controller is restarted on the manoeuvre and its c read back,
:func:`core_preset_rate`; one implementation of the rule, ``limits.hpp``), and β is sampled by the
core's ``PresetTrajectory`` with that c. As in the core, the restart's step in R_d is recorded,
not differentiated into ω_d (with ``feasible_preset``, and always at a reset), and the attitude
envelope restarts with each manoeuvre when ``restart_attitude_envelope`` (or
``restart_attitude_on_manoeuvre``). The torque is what the attitude law commands to follow the resulting R_d through the
motor lag, at the configured rates: the linearised loop of :mod:`pregme.control.margins`
(:meth:`~pregme.control.margins.AxisModel.track`, with the core's ω_d clamps) driven by the
feed-forward, ``τ_i = I_ii a_c,i``; on yaw, the yaw loop started at each restart from the yaw
component of R_d's jump (``_restart_yaw_demand``). The same simulation gives the attitude error θ − θ_d
(q̃_v ≈ half of it) and the position error's deviation z from β, which are held against the
envelopes ρ_q and ρ_p.

Checks (each a demand against a limit, failing when the demand exceeds it):

* ``rotor thrust``: the largest rotor thrust ``T/N + Σ_i |W⁻¹|_{r,i} |τ_i|`` (worst sign
  combination of the torques, W the 4×N rotor-to-wrench matrix, W⁻¹ its inverse for N = 4 and its
  minimum-norm right inverse Wᵀ(WWᵀ)⁻¹ otherwise, as the allocation takes) against
  ``thrust_max_N``; and the smallest against ``thrust_min_N``;
* ``tilt``: the angle of T_vec to the vertical against the configuration's tilt limit
  (``tilt_max_rad``, default 45°, PX4's MPC_TILTMAX_AIR default);
* ``attitude envelope``: max |q̃_v,i|/ρ_q,i(t) < 1 (ρ_q restarts with the manoeuvre if
  ``restart_attitude_envelope`` or ``restart_attitude_on_manoeuvre``; otherwise it runs from the
  reset: for a scenario from t = 0, for a step from hover it is taken at ρ∞);
* ``position envelope``: max |β_i + z_i|/ρ_p,i(t) < 1.

**The coupling** (``coupling=``, a :class:`Coupling`): the arm's and the payload's or the cart's
push on the base, Δ_v (world, m/s²) and Δ_ω (body, rad/s²) over the manoeuvre's time. The same
linearised loops are driven by it (:meth:`~pregme.control.margins.AxisModel.respond`: Δ_v,x and
Δ_ω,y on x and pitch, Δ_v,y and −Δ_ω,x on y and roll (the model's tilt is −roll there), Δ_v,z on z,
Δ_ω,z on yaw) and, by linearity, their response is added to the manoeuvre's: to z, the attitude
error, the desired tilt, the thrust and the torque. So the envelopes and the rotors are judged
with what the observers have not yet cancelled and with what their compensation costs. Where the
coupling comes from is the caller's (``pregme check-params`` records it in the simulator:
:func:`pregme.sim.coupling.record_coupling`); without it the check models none.

It is a linearised prediction (no saturation, small attitude errors, the coupling taken as given,
not as a reaction to the vehicle's motion); beyond the limits the real loop saturates and the
prediction stops being one: that is the point of failing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from pregme import _core
from pregme.control.config import PreGMEConfig, _scalar, _vec3
from pregme.control.margins import Timing, axis_models
from pregme.errors import ConfigError
from pregme.vehicle import rotor_wrench_matrix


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
class Coupling:
    """A coupling profile: ``accel_W[k]`` = Δ_v (NED, m/s²) and ``angular_B[k]`` = Δ_ω (FRD body,
    rad/s²) at ``t_s[k]`` (s, increasing, from the manoeuvre's or scenario's t = 0); linear in
    between, zero outside. ``source`` says where it was measured (printed in the report)."""

    t_s: np.ndarray
    accel_W: np.ndarray
    angular_B: np.ndarray
    source: str = ""

    def validated(self) -> "Coupling":
        t = np.asarray(self.t_s, dtype=float).reshape(-1)
        a = np.asarray(self.accel_W, dtype=float)
        w = np.asarray(self.angular_B, dtype=float)
        if t.size < 2 or a.shape != (t.size, 3) or w.shape != (t.size, 3):
            raise ConfigError(f"coupling: t_s {t.shape}, accel_W {a.shape}, angular_B {w.shape}: expected "
                              "(N,), (N, 3), (N, 3) with N >= 2")
        for name, v in (("t_s", t), ("accel_W", a), ("angular_B", w)):
            if not np.all(np.isfinite(v)):
                raise ConfigError(f"coupling.{name}: every entry must be finite")
        if not np.all(np.diff(t) > 0):
            raise ConfigError("coupling.t_s: must be strictly increasing")
        return Coupling(t, a, w, str(self.source))

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Δ_v, Δ_ω) at the times ``t``, each (len(t), 3)."""
        def one(v):
            return np.stack([np.interp(t, self.t_s, v[:, i], left=0.0, right=0.0) for i in range(3)], axis=1)
        return one(self.accel_W), one(self.angular_B)


@dataclass(frozen=True)
class FeasibilityReport:
    manoeuvre: str
    config_name: str
    checks: tuple[Demand, ...]
    peak_torque_Nm: tuple[float, float, float]
    available_torque_Nm: tuple[float, float]   # roll, pitch torque at hover thrust with nothing else asked
    preset_rates: tuple = ()   # (restart time s, PresetRate) the core chose at each (re)start with an error
    coupling: str | None = None  # the coupling profile's source; None: no coupling modelled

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
                 f"hover ({self.available_torque_Nm[0]:.3g}, {self.available_torque_Nm[1]:.3g}) N·m"
                 + "".join(f"\n  restart at t = {t0:.2f} s: the core's preset rate c = "
                           f"({', '.join(f'{x:.3g}' for x in r.c)}) 1/s, peak |beta''| = "
                           f"({', '.join(f'{x:.3g}' for x in r.peak_accel)}) m/s^2"
                           f"{'' if r.feasible else ' (the core flags it infeasible)'}"
                           for t0, r in self.preset_rates)
                 + f"\n  coupling: {self.coupling if self.coupling is not None else 'none modelled'}",
                 f"{'check':<26}{'demand':>11}{'limit':>11}  {'unit':<6}{'at t[s]':>8}  ok"]
        for c in self.checks:
            lines.append(f"{c.name:<26}{c.demand:>11.4g}{c.limit:>11.4g}  {c.unit:<6}{c.at_s:>8.3f}  "
                         f"{'yes' if c.ok else 'NO'}")
        return "\n".join(lines)


def _u(unit: str) -> str:
    return f" {unit}" if unit else ""


def _envelope_params(loop) -> "_core.EnvelopeParams":
    e = _core.EnvelopeParams()
    e.rho0, e.rho_inf, e.l, e.c = (np.array(loop.rho0), np.array(loop.rho_inf), np.array(loop.l), np.array(loop.c))
    return e


def tilt_limit_deg(config: PreGMEConfig) -> float:
    """The configuration's tilt limit (``tilt_max_rad``), deg: what the position law caps R_d at."""
    return math.degrees(float(config.tilt_max_rad))


def _wrench_inverse(vehicle) -> np.ndarray:
    """f = W⁻¹ (τx, τy, τz, T): W⁻¹ for 4 rotors, the minimum-norm right inverse for more."""
    W = rotor_wrench_matrix(vehicle)
    if W.shape[1] == 4:
        return np.linalg.inv(W)
    return W.T @ np.linalg.inv(W @ W.T)


@dataclass(frozen=True)
class PresetRate:
    """What the core chose at one (re)start: c (1/s), its preset's peak |β''| (m/s²) per axis, and
    whether the actuator constraints held at that c (the core's ``preset_infeasible`` bit clear)."""

    c: tuple[float, float, float]
    peak_accel: tuple[float, float, float]
    feasible: bool


def core_preset_rate(config: PreGMEConfig, vehicle, before, after, *, yaw: float = 0.0) -> PresetRate:
    """The preset rate the core picks when a manoeuvre restarts from ``before`` to ``after``
    (each ``(p_d, v_d, a_d)``, NED SI): the core's controller is reset on the old reference (on it,
    hovering at the attitude that holds its acceleration, Δ̂ = 0) and restarted on the new one;
    c and the peak are read from its diagnostics. With ``feasible_preset`` off: the configured c."""
    from pregme.control.core import PreGMEController, STATUS_FLAGS

    cfg = config.validated()
    p0, v0, a0 = (np.asarray(x, dtype=float) for x in before)
    p1, v1, a1 = (np.asarray(x, dtype=float) for x in after)
    m, g = float(vehicle.mass_total_kg), float(vehicle.gravity_mps2)
    R, _, _, _ = _core.desired_attitude(m * (g * np.array([0.0, 0.0, 1.0]) - a0), yaw, np.eye(3), 1e-9)
    q = np.asarray(_core.quat_from_rotation(np.asarray(R)))
    ctrl = PreGMEController(vehicle, cfg)
    ctrl.reset(p0, v0, q, np.zeros(3), p0, v0, a0, yaw, strict=False)
    ctrl.restart_manoeuvre(p0, v0, q, np.zeros(3), p1, v1, a1, yaw, strict=False)
    d = ctrl.diagnostics()
    feasible = not (ctrl.status & STATUS_FLAGS["preset_infeasible"])
    return PresetRate(tuple(float(x) for x in d["c_p"]), tuple(float(x) for x in d["peak_accel_p"]), feasible)


def check_manoeuvre(config: PreGMEConfig, vehicle, *, step=None, reference=None, restart_times=(0.0,),
                    duration_s: float | None = None, timing: Timing = Timing(), name: str | None = None,
                    coupling: Coupling | None = None) -> FeasibilityReport:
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
    coupling : Coupling or None
        The coupling on the base over the manoeuvre's time (module docstring); None: none.
    """
    cfg = config.validated()
    if coupling is not None and not isinstance(coupling, Coupling):
        raise ConfigError(f"coupling={type(coupling).__name__}: expected a feasibility.Coupling or None")
    coupling = coupling.validated() if coupling is not None else None
    if (step is None) == (reference is None):
        raise ConfigError("check_manoeuvre: give exactly one of step=(dx, dy, dz) or reference=")
    m, g = float(vehicle.mass_total_kg), float(vehicle.gravity_mps2)
    P = cfg.position
    l = np.array(P.l)
    if step is not None:
        s = np.asarray(_vec3("step", step, low=-100.0, high=100.0), dtype=float)
        name = name or f"step ({s[0]:g}, {s[1]:g}, {s[2]:g}) m"
        duration = duration_s if duration_s is not None else max(3.0, 5.0 / float(np.min(l)))

        def reference(t):  # noqa: F811 - the step's reference: constant after the jump
            return s.copy(), np.zeros(3), np.zeros(3)

        jumps = {0.0: (-s, np.zeros(3))}
        rates = {0.0: core_preset_rate(cfg, vehicle, (np.zeros(3),) * 3, (s, np.zeros(3), np.zeros(3)))}
        resets = ()          # a step from hover is a restart long after the reset (the setpoint scenario's)
    else:
        if duration_s is None:
            raise ConfigError("duration_s: needed with a reference")
        duration = duration_s
        name = name or "reference"
        jumps, rates = {}, {}
        for t0 in restart_times:
            before, after = reference(max(t0 - 1e-6, 0.0)), reference(t0)
            jumps[float(t0)] = (np.asarray(before[0]) - np.asarray(after[0]),
                                np.asarray(before[1]) - np.asarray(after[1]))
            rates[float(t0)] = (core_preset_rate(cfg, vehicle, before, after) if float(t0) > 0.0 else
                                PresetRate(tuple(P.c), (0.0,) * 3, True))  # at the reset ξ̃ = 0: β ≡ 0
        resets = (0.0,)      # the scenario starts with the controller's reset
    duration = _scalar("duration_s", duration, low=0.0, high=600.0)
    starts = sorted(jumps)
    envelope = _envelope_params(P)
    presets = {}
    for t0 in starts:  # the core's preset trajectory, restarted with the core's c
        pre = _core.PresetTrajectory(envelope)
        pre.restart_with_rate(jumps[t0][0], jumps[t0][1], np.array(rates[t0].c))
        presets[t0] = pre

    def preset(t):
        """β, β', β'' per axis at absolute time t (the newest restart before t)."""
        t0 = max([s0 for s0 in starts if s0 <= t], default=None)
        if t0 is None:
            return np.zeros(3), np.zeros(3), np.zeros(3)
        b_, bd, bdd = presets[t0].sample(t - t0)
        return np.array(b_), np.array(bd), np.array(bdd)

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
    # the restart's step in R_d kept out of ω_d: always at a reset, at a restart with feasible_preset
    no_rate = [int(round(t0 / dt)) for t0 in starts if t0 in resets or cfg.feasible_preset]
    runs = {i: models[key].track(ff[:, i], ff_mid[:, i], voff[:, i],
                                 jumps=[(k0, dz[i], dzd[i]) for k0, dz, dzd in z_jumps], restarts=no_rate)
            for i, key in ((0, "horizontal_x"), (1, "horizontal_y"), (2, "vertical"))}
    yaw_coupling, yaw_err = np.zeros(len(t)), np.zeros(len(t))
    if coupling is not None:  # linear: the coupling's response adds to the manoeuvre's
        dv, dw = coupling.sample(t)
        drive = {0: (dv[:, 0], dw[:, 1]), 1: (dv[:, 1], -dw[:, 0]), 2: (dv[:, 2], np.zeros(len(t)))}
        for i, key in ((0, "horizontal_x"), (1, "horizontal_y"), (2, "vertical")):
            r = models[key].respond(*drive[i])
            runs[i]["z"] = runs[i]["z"] + r["p"]
            runs[i]["cmd"] = runs[i]["cmd"] + r["cmd"]
            if i < 2:
                runs[i]["att_err"] = runs[i]["att_err"] + r["att_err"]
                runs[i]["tilt_d"] = runs[i]["tilt_d"] + r["tilt_d"]
        r = models["yaw"].respond(np.zeros(len(t)), dw[:, 2])
        yaw_coupling, yaw_err = r["cmd"], r["att_err"]
    # what the position law asks: the feed-forward plus the feedback the lag and the rates cause
    # (x, y from the held desired tilt w/g; z from the thrust command δT/m)
    w_total = np.stack([g * runs[0]["tilt_d"], g * runs[1]["tilt_d"], runs[2]["cmd"]], axis=1)
    T_vec = m * (g * np.array([0.0, 0.0, 1.0]) + w_total)
    T = np.linalg.norm(T_vec, axis=1)
    tilt = np.degrees(np.arccos(np.clip(T_vec[:, 2] / T, -1.0, 1.0)))
    I = np.asarray(vehicle.inertia_base_B, dtype=float)
    # pitch (body y) moves x, roll (body x) moves y; yaw: what the restarts' R_d jumps ask (below)
    tau = np.stack([I[0, 0] * runs[1]["cmd"], I[1, 1] * runs[0]["cmd"],
                    I[2, 2] * (_restart_yaw_demand(cfg, vehicle, models["yaw"], T_vec, starts, jumps, reference, dt)
                               + yaw_coupling)],
                   axis=1)
    Winv = _wrench_inverse(vehicle)
    f_mean = T[:, None] * Winv[:, 3][None, :]
    spread = np.abs(tau) @ np.abs(Winv[:, :3]).T
    f_hi = np.max(f_mean + spread, axis=1)
    f_lo = np.min(f_mean - spread, axis=1)
    # envelopes
    A = cfg.attitude
    starts_arr = np.array(starts)
    att_restarts = starts_arr if (cfg.restart_attitude_envelope or cfg.restart_attitude_on_manoeuvre) \
        else np.array(resets)
    env_q = _core.PerformanceEnvelope(_envelope_params(A))

    def rho_q_at(tk):
        before = att_restarts[att_restarts <= tk]
        return np.array(env_q.rho(tk - before.max())) if before.size else np.array(A.rho_inf)

    rho_q = np.array([rho_q_at(tk) for tk in t])
    qv = 0.5 * np.stack([runs[1]["att_err"], runs[0]["att_err"], yaw_err], axis=1)

    env_p = _core.PerformanceEnvelope(envelope)

    def rho_p_at(tk):
        t0 = starts_arr[starts_arr <= tk].max() if np.any(starts_arr <= tk) else 0.0
        return np.array(env_p.rho(tk - t0))

    rho_p = np.array([rho_p_at(tk) for tk in t])
    xi = np.array([b_[0] for b_ in pre_t]) + np.stack([runs[i]["z"] for i in range(3)], axis=1)
    att_use = np.max(np.abs(qv) / rho_q, axis=1)
    pos_use = np.max(np.abs(xi) / rho_p, axis=1)
    tilt_max = tilt_limit_deg(cfg)
    k = {n_: int(np.argmax(v)) for n_, v in (("hi", f_hi), ("tilt", tilt), ("att", att_use), ("pos", pos_use),
                                            ("T", T))}
    klo = int(np.argmin(f_lo))
    checks = (
        Demand("max rotor thrust", float(f_hi[k["hi"]]), float(vehicle.thrust_max_N), "N", float(t[k["hi"]])),
        Demand("min rotor thrust", float(f_lo[klo]), float(vehicle.thrust_min_N), "N", float(t[klo]), upper=False),
        Demand("collective thrust", float(T[k["T"]]), vehicle.n_rotors * float(vehicle.thrust_max_N), "N",
               float(t[k["T"]])),
        Demand("tilt", float(tilt[k["tilt"]]), tilt_max, "deg", float(t[k["tilt"]])),
        Demand("attitude envelope |q_v|/rho_q", float(att_use[k["att"]]), 1.0, "", float(t[k["att"]])),
        Demand("position envelope |e|/rho_p", float(pos_use[k["pos"]]), 1.0, "", float(t[k["pos"]])),
    )
    hover = m * g / vehicle.n_rotors
    head = min(float(vehicle.thrust_max_N) - hover, hover - float(vehicle.thrust_min_N))
    avail = (head / float(np.max(np.abs(Winv[:, 0]))), head / float(np.max(np.abs(Winv[:, 1]))))
    used = tuple((t0, rates[t0]) for t0 in starts if np.any(jumps[t0][0] != 0) or np.any(jumps[t0][1] != 0))
    return FeasibilityReport(name, cfg.name, checks, tuple(float(x) for x in np.max(np.abs(tau), axis=0)), avail,
                             used if cfg.preset_trajectory else (),
                             None if coupling is None else (coupling.source or "given"))


def _restart_yaw_demand(cfg, vehicle, yaw_model, T_vec, starts, jumps, reference, dt) -> np.ndarray:
    """The yaw loop's angular-acceleration command (rad/s², per attitude tick) that the restarts ask.

    At a restart R_d jumps to the new thrust direction; built from b3 and the heading (the core's
    ``desiredAttitude``), a diagonal tilt has a yaw component against the attitude the vehicle had
    (on the old reference), and the attitude law turns it into yaw torque at once (for a 27°
    diagonal tilt about 1 N·m, which a quad-X makes from its rotors' differences). It is the
    linearised yaw loop (``margins.AxisModel``, one step per tick) started from that yaw error,
    the responses of the restarts added."""
    m, g = float(vehicle.mass_total_kg), float(vehicle.gravity_mps2)
    model = replace(yaw_model, substeps=1)
    maps = model.period_maps()
    lay_th, lay_cmd = model.state_index("th"), model.state_index("cmd")
    out = np.zeros(len(T_vec))
    for t0 in starts:
        if not (np.any(jumps[t0][0] != 0) or np.any(jumps[t0][1] != 0)):
            continue
        k0 = int(round(t0 / dt))
        a_before = np.asarray(reference(max(t0 - 1e-6, 0.0))[2], dtype=float)
        R_before = np.asarray(_core.desired_attitude(m * (g * _E3 - a_before), 0.0, np.eye(3), 1e-9)[0])
        R_after = np.asarray(_core.desired_attitude(T_vec[k0], 0.0, R_before, 1e-9)[0])
        q = np.asarray(_core.attitude_error(R_before, R_after, np.zeros(3), np.zeros(3))[0])
        x = np.zeros(maps[0][0].shape[0])
        x[lay_th] = 2.0 * q[3]          # the yaw error, rad (q̃_z ≈ half of it)
        for k in range(k0, len(T_vec)):
            x = maps[(k - k0) % len(maps)][0] @ x
            out[k] += x[lay_cmd]
    return out


_E3 = np.array([0.0, 0.0, 1.0])


def check_scenario(config: PreGMEConfig, vehicle, scenario, *, timing: Timing = Timing(),
                   coupling: Coupling | None = None) -> FeasibilityReport:
    """Feasibility of a scenario (a :class:`pregme.scenarios.Scenario`): its reference of the base,
    its manoeuvre (re)starts (t = 0 and each setpoint step) and, if given, its coupling (from the
    scenario's t = 0)."""
    traj = scenario.trajectory()

    def reference(t):
        r = traj(t)
        return np.asarray(r.p_W), np.asarray(r.v_W), np.asarray(r.a_W)

    restarts = tuple(sorted({0.0, *traj.manoeuvre_start_times()}))
    return check_manoeuvre(config, vehicle, reference=reference, restart_times=restarts,
                           duration_s=min(float(scenario.duration_s), traj.duration_s + 3.0),
                           timing=timing, name=f"scenario {scenario.name}", coupling=coupling)

"""The margins-guided search behind the ``tuned`` preset (``pregme-checked``).

The extended checker (``pregme check-params``) is cheap where the flights are not: the linearised,
discrete-time margins of one loop pair take a fraction of a second. So the preset is chosen on
the linear model, then certified (Theorems 1-2, margins, feasibility of the setpoint step and the
six scenarios with their coupling, on both vehicles), then flown.

Search (the horizontal model: position x/y with pitch/roll, ``pregme.control.margins``):

* parameters: K_q, Λ_q (roll/pitch), K_p, Λ_p, ε_ω, ε_v (α = 1), the ω_d filter;
* constraints: (1) every margin at or above the checker's thresholds (6 dB both ways, 30°, 10 ms)
  with a normalised slack (``--slack``, default 0.05: 6.3 dB, 31.5°, 10.5 ms), at the paper
  vehicle's 50 ms and q940's 12.5 ms motor lag, position loop at 100 Hz and at every 250 Hz
  attitude tick (four timings); (2) Theorems 1-2's conditions (a)-(c) at the checker's default
  bounds on the setpoint step with the paper's envelopes (``conditions_ok``); (3) a box (``BOX``);
* objective ``coupling`` (default): the worst envelope use the scenarios' coupling causes, max over
  the six scenarios, both vehicles, position (max |p|/ρ∞_p) and attitude (max |θ − θ_d|/2/ρ∞_q),
  from t = 3 s: the linear loop (``AxisModel.respond``) driven by the ground-truth Δ_v, Δ_ω of the
  paper preset's nominal flight of each scenario (``pregme.sim.coupling.record_coupling``; one fixed
  set of disturbances for every candidate: the checker itself uses each configuration's own
  flight). Objective ``step`` (the previous derivation): the peak |p| after a unit step of
  horizontal acceleration disturbance plus the peak |θ| after a unit step of angular acceleration,
  relative to the issue's ``tuned`` (2 = that preset);
* method: log-uniform random samples of the box (``--samples``), then Nelder-Mead on the objective
  plus a penalty on the constraints from the best feasible sample and from ``STARTS``.

    python benchmarks/tuned_preset_search.py [--objective coupling|step] [--slack 0.05] [--samples 400]

Measured (coupling objective, seed 0): 1 of 400 random samples meets (1) and (2) (use 1.50);
Nelder-Mead from it reaches 0.946 at K_q = 26.7, Λ_q = 2.59, K_p = 2.89, Λ_p = 2.48, ε_ω = 0.001
(the box edge), ε_v = 0.11, ω_d filter 0.07 s (the preset before it: 1.50; paper mixology
position 1.47 → 0.87, q940 cart 1.35 → 0.95). The step objective (the previous derivation) ended
at K_q = 14.6, Λ_q = 4.0, K_p = 2.78, Λ_p = 1.51: it rewards the low-frequency rejection of a
step and misses the 0.8 Hz shaker, which the stiffer point rejects.

The preset rounds the coupling result (K_q 27, Λ_q 2.6, K_p 2.9, Λ_p 2.5, ε_v 0.11, ε_ω 0.001,
filter 0.07 s) and sets yaw's K_q to 20: with 27 the setpoint step's restart asks a rotor for
-0.8 N on the paper vehicle (feasibility), with 20 it keeps 1.9 N and Theorems 1-2 still hold.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace

import numpy as np
from scipy.optimize import minimize

from pregme.control import check_conditions, get_preset
from pregme.control.margins import DEFAULT_THRESHOLDS, Timing, axis_models
from pregme.sim.rigid_body import vehicle_info

W, D = 0.5, 5.0            # the gain function's shape (unchanged): small-error bandwidth = α/(ε (w + d/2))
TIMINGS = [Timing(position_hz=p, motor_tau_s=lag, controller_motor_tau_s=lag)
           for lag in (0.05, 0.0125) for p in (100.0, 250.0)]

# (name, low, high) of each model's parameters
BOX = {
    "horizontal": [("Kq", 4.0, 30.0), ("Lq", 2.0, 20.0), ("Kp", 1.0, 6.0), ("Lp", 0.5, 6.0),
                   ("eps_w", 0.001, 0.05), ("eps_v", 0.03, 1.0), ("filt", 0.01, 0.3)],
    "yaw": [("Kq", 3.0, 25.0), ("Lq", 3.0, 25.0), ("eps_w", 0.01, 0.5)],
}
STARTS = {"horizontal": [(14.5, 4.0, 2.7, 1.5, 0.0025, 0.1, 0.2)],   # the preset before the coupling
          "yaw": [(6.0, 10.0, 0.01), (10.0, 10.0, 0.02)]}
BREAKS = {"horizontal": ("position", "attitude"), "yaw": ("attitude",)}
HORIZONTAL: dict = {}   # the horizontal result, in place while yaw is searched
def bandwidth(eps: float) -> float:
    return 1.0 / (eps * (W + D / 2))


def model_of(kind: str, x: dict, timing: Timing):
    base = axis_models(get_preset("tuned"), vehicle_info("paper"), timing)
    m = base["horizontal_x" if kind == "horizontal" else kind]
    ch = {}
    if "Kq" in x:
        ch.update(Kq=x["Kq"], Lq=x["Lq"], Lw=bandwidth(x["eps_w"]))
    if "Kp" in x:
        ch.update(Kp=x["Kp"], Lp=x["Lp"], Lv=bandwidth(x["eps_v"]))
    if "filt" in x:
        ch.update(omega_d_filter_s=x["filt"])
    return replace(m, **ch)


def config_of(kind: str, x: dict):
    """The whole configuration a model's parameters stand for (the rest: the old tuned, z kept)."""
    base = get_preset("paper")
    pos = {"alpha": (1.0,) * 3, "eps": (0.05,) * 3}
    att = {"alpha": (1.0,) * 3, "eps": (0.03,) * 3}
    h = x if kind == "horizontal" else HORIZONTAL
    if h:
        pos.update(K=(h["Kp"], h["Kp"], 3.0), Lambda=(h["Lp"], h["Lp"], 3.0), eps=(h["eps_v"], h["eps_v"], 0.05))
        att.update(K=(h["Kq"],) * 3, Lambda=(h["Lq"],) * 3, eps=(h["eps_w"],) * 3)
    if kind == "yaw":
        att.update(K=(h["Kq"], h["Kq"], x["Kq"]), Lambda=(h["Lq"], h["Lq"], x["Lq"]),
                   eps=(h["eps_w"], h["eps_w"], x["eps_w"]))
    return base.replace(position=pos, attitude=att, omega_d_filter_s=h.get("filt", base.omega_d_filter_s))


def conditions_ok(kind: str, x: dict) -> float:
    """How far Theorems 1-2's conditions (a)-(c) fail on the loops this model sets (0: they hold),
    at the checker's default bounds and the setpoint step, the paper's envelopes."""
    rep = check_conditions(config_of(kind, x))
    loops = ("position", "attitude") if kind == "horizontal" else ("attitude",)
    return sum(max(0.0, -a.margin_a) * 100 + max(0.0, -a.margin_c) * 10 for a in rep.axes if a.loop in loops)


def worst_margin(kind: str, x: dict) -> float:
    """max over timings, breaks and margins of 1 − margin/threshold (< 0: all pass, by that share)."""
    g, p, d = DEFAULT_THRESHOLDS
    w = -math.inf
    for t in TIMINGS:
        m = model_of(kind, x, t)
        for brk in BREAKS[kind]:
            mg = m.margins(brk)
            if not mg.stable:
                return 5.0
            w = max(w, 1 - mg.gain_up_db / g, 1 + mg.gain_down_db / g, 1 - mg.phase_deg / p,
                    1 - min(mg.delay_s, 0.05) / d)
    return w


def objective(kind: str, x: dict) -> float:
    m = model_of(kind, x, TIMINGS[0])
    if kind == "horizontal":
        _, X = m.simulate(4.0, "accel", 1.0)
        pk = np.abs(X[:, m.state_index("p")]).max() / REF["horizontal_p"]
        _, X = m.simulate(4.0, "angular", 1.0)
        return pk + np.abs(X[:, m.state_index("th")]).max() / REF["horizontal_th"]
    if kind == "vertical":
        _, X = m.simulate(4.0, "accel", 1.0)
        return 2.0 * np.abs(X[:, m.state_index("p")]).max() / REF["vertical_p"]
    _, X = m.simulate(4.0, "angular", 1.0)
    return 2.0 * np.abs(X[:, m.state_index("th")]).max() / REF["yaw_th"]


def _old() -> dict:
    cfg = get_preset("paper")
    eps_v, eps_w = 0.05, 0.03  # the old tuned observers
    return {"horizontal": dict(Kq=cfg.attitude.K[0], Lq=cfg.attitude.Lambda[0], Kp=cfg.position.K[0],
                               Lp=cfg.position.Lambda[0], eps_w=eps_w, eps_v=eps_v, filt=cfg.omega_d_filter_s),
            "vertical": dict(Kp=cfg.position.K[2], Lp=cfg.position.Lambda[2], eps_v=eps_v),
            "yaw": dict(Kq=cfg.attitude.K[2], Lq=cfg.attitude.Lambda[2], eps_w=eps_w)}


REF: dict = {}


def _set_reference() -> None:
    old = _old()
    m = model_of("horizontal", old["horizontal"], TIMINGS[0])
    _, X = m.simulate(4.0, "accel", 1.0)
    REF["horizontal_p"] = np.abs(X[:, m.state_index("p")]).max()
    _, X = m.simulate(4.0, "angular", 1.0)
    REF["horizontal_th"] = np.abs(X[:, m.state_index("th")]).max()
    m = model_of("vertical", old["vertical"], TIMINGS[0])
    _, X = m.simulate(4.0, "accel", 1.0)
    REF["vertical_p"] = np.abs(X[:, m.state_index("p")]).max()
    m = model_of("yaw", old["yaw"], TIMINGS[0])
    _, X = m.simulate(4.0, "angular", 1.0)
    REF["yaw_th"] = np.abs(X[:, m.state_index("th")]).max()


def search(kind: str, start, slack: float, maxfev: int = 300) -> tuple[dict, float]:
    box = BOX[kind]

    def unpack(z):
        return {n: math.exp(min(max(zi, math.log(lo)), math.log(hi))) for zi, (n, lo, hi) in zip(z, box)}

    def f(z):
        x = unpack(z)
        pen = conditions_ok(kind, x)
        if pen > 0:
            return 100.0 + pen
        return objective(kind, x) + 50.0 * max(0.0, worst_margin(kind, x) + slack)

    r = minimize(f, np.log(start), method="Nelder-Mead", options=dict(maxfev=maxfev, xatol=1e-3, fatol=1e-4))
    return unpack(r.x), float(r.fun)


# -- the coupling objective ----------------------------------------------------------------------
SCENARIOS = ("setpoint", "circle", "figure8", "staff", "mixology", "cart")
VEHICLE_LAG = {"paper": 0.05, "q940": 0.0125}
PROFILES: dict = {}     # (scenario, vehicle) -> (t, Δ_v, Δ_ω) at the attitude ticks


def record_profiles() -> None:
    """The paper preset's nominal flight of each scenario on each vehicle (about 1 s each)."""
    from pregme.sim.coupling import record_coupling
    for veh in VEHICLE_LAG:
        for sc in SCENARIOS:
            c = record_coupling(sc, veh)
            t = np.arange(0.0, c.t_s[-1], 1.0 / 250.0)
            PROFILES[(sc, veh)] = (t, *c.sample(t))


def _response(model, accel, angular):
    """(position, θ − θ_d) of ``AxisModel.respond``."""
    r = model.respond(accel, angular)
    return r["p"], r["att_err"]


def coupling_use(x: dict, detail: bool = False):
    """Worst envelope use (module docstring) and, with ``detail``, one row per (vehicle, scenario)."""
    rows = []
    for veh, lag in VEHICLE_LAG.items():
        m = model_of("horizontal", x, Timing(motor_tau_s=lag, controller_motor_tau_s=lag))
        for sc in SCENARIOS:
            t, dv, dw = PROFILES[(sc, veh)]
            keep = t > 3.0
            px, ex = _response(m, dv[:, 0], dw[:, 1])
            py, ey = _response(m, dv[:, 1], -dw[:, 0])   # the model's tilt is −roll on y
            pos = max(np.abs(px[keep]).max(), np.abs(py[keep]).max()) / 0.05
            att = max(np.abs(ex[keep]).max(), np.abs(ey[keep]).max()) / 2.0 / 0.06
            rows.append((veh, sc, float(pos), float(att)))
    worst = max(max(r[2], r[3]) for r in rows)
    return (worst, rows) if detail else worst


def search_coupling(slack: float, samples: int, maxfev: int, seed: int) -> tuple[dict, float]:
    box = BOX["horizontal"]
    logs = [(math.log(lo), math.log(hi)) for _, lo, hi in box]

    def unpack(z):
        return {n: math.exp(min(max(zi, lo), hi)) for zi, (n, _, _), (lo, hi) in zip(z, box, logs)}

    def feasible(x):
        return conditions_ok("horizontal", x) == 0 and worst_margin("horizontal", x) + slack <= 0

    def f(z):
        x = unpack(z)
        pen = conditions_ok("horizontal", x)
        if pen > 0:
            return 100.0 + pen
        wm = worst_margin("horizontal", x)
        if wm + slack > 0:
            return 10.0 + 50.0 * (wm + slack)
        return coupling_use(x)

    rng = np.random.default_rng(seed)
    found = []
    for _ in range(samples):
        x = unpack([rng.uniform(lo, hi) for lo, hi in logs])
        if feasible(x):
            found.append((coupling_use(x), x))
    print(f"  {len(found)} of {samples} random samples meet the constraints"
          + (f" (best use {min(u for u, _ in found):.3f})" if found else ""))
    starts = [dict(zip([n for n, _, _ in box], s)) for s in STARTS["horizontal"]]
    starts += [min(found, key=lambda r: r[0])[1]] if found else []
    best, best_f = None, math.inf
    for x0 in starts:
        r = minimize(f, [math.log(x0[n]) for n, _, _ in box], method="Nelder-Mead",
                     options=dict(maxfev=maxfev, xatol=1e-3, fatol=1e-4))
        x = unpack(r.x)
        print(f"  from {', '.join(f'{k}={v:.4g}' for k, v in x0.items())}: use {r.fun:.3f} at "
              + ", ".join(f"{k}={v:.4g}" for k, v in x.items()))
        if r.fun < best_f:
            best, best_f = x, float(r.fun)
    return best, best_f


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objective", choices=("coupling", "step"), default="coupling")
    ap.add_argument("--slack", type=float, default=0.05)
    ap.add_argument("--models", nargs="+", default=list(BOX), choices=list(BOX), help="step objective only")
    ap.add_argument("--maxfev", type=int, default=200, help="Nelder-Mead evaluations per start")
    ap.add_argument("--samples", type=int, default=400, help="random samples (coupling objective)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if args.objective == "coupling":
        record_profiles()
        before = dict(zip([n for n, _, _ in BOX["horizontal"]], STARTS["horizontal"][0]))
        print(f"constraint: every margin >= (1 + {args.slack:g}) x threshold at {len(TIMINGS)} timings "
              "(lag 50/12.5 ms x position 100/250 Hz), Theorems 1-2; objective: worst envelope use of the "
              f"six scenarios' coupling on both vehicles; the preset before it: {coupling_use(before):.3f}")
        best, use = search_coupling(args.slack, args.samples, args.maxfev, args.seed)
        worst, rows = coupling_use(best, detail=True)
        print(f"best: use {worst:.3f}, worst margin {worst_margin('horizontal', best):+.3f}; per vehicle and "
              "scenario (position, attitude):")
        for veh, sc, pos, att in rows:
            print(f"  {veh:<6}{sc:<10}{pos:7.3f}{att:7.3f}")
        return
    _set_reference()
    old = _old()
    print(f"constraint: every margin >= (1 + {args.slack:g}) x threshold at {len(TIMINGS)} timings "
          "(lag 50/12.5 ms x position 100/250 Hz), Theorems 1-2; objective: 2 = old tuned")
    for kind in args.models:
        print(f"\n{kind}: old tuned objective {objective(kind, old[kind]):.3f}, worst margin "
              f"{worst_margin(kind, old[kind]):+.3f} (> 0 fails)")
        best, best_f = None, math.inf
        for start in STARTS[kind]:
            x, fx = search(kind, start, args.slack, args.maxfev)
            print(f"  from {start}: f {fx:.3f} " + ", ".join(f"{n}={v:.4g}" for n, v in x.items()))
            if fx < best_f:
                best, best_f = x, fx
        if kind == "horizontal":
            HORIZONTAL.update(best)
        print(f"  best: objective {objective(kind, best):.3f}, worst margin {worst_margin(kind, best):+.3f}, "
              f"conditions {'hold' if conditions_ok(kind, best) == 0 else 'fail'}; attitude ESO "
              f"{bandwidth(best['eps_w']):.3g} rad/s" + (f", position ESO {bandwidth(best['eps_v']):.3g} rad/s"
                                                          if "eps_v" in best else ""))


if __name__ == "__main__":
    main()

"""The margins-guided search behind the ``tuned`` preset (``pregme-tuned``).

The extended checker (``pregme check-params``) is cheap where the flights are not: the linearised,
discrete-time margins of one loop pair take a fraction of a second. So the preset is chosen on
the linear model, then certified (Theorems 1-2, margins, feasibility of the setpoint step and the
six scenarios, on both vehicles), then flown.

Search (per linearised model, they are independent, ``pregme.control.margins``):

* horizontal (position x/y with pitch/roll): K_q, Λ_q (roll/pitch), K_p, Λ_p, ε_ω, ε_v (α = 1), the
  ω_d filter; yaw: K_q,z, Λ_q,z, ε_ω,z.
* constraints: (1) every margin at or above the checker's thresholds (6 dB both ways, 30°, 10 ms)
  with a normalised slack (``--slack``, default 0.05: 6.3 dB, 31.5°, 10.5 ms), at the paper
  vehicle's 50 ms and q940's 12.5 ms motor lag, position loop at 100 Hz and at every 250 Hz
  attitude tick (four timings); (2) Theorems 1-2's conditions (a)-(c) at the checker's default
  bounds on the setpoint step with the paper's envelopes (``conditions_ok``; λmin(K) couples the
  axes: yaw is searched with the horizontal result in place); (3) a box
  (``BOX``): ε >= 0.01 (the linear model knows no sensor noise, and without a floor the objective
  drives ε_ω towards 0), ω_d filter <= 0.2 s. The observers' ε were then set by MuJoCo flights
  inside the certified set (``pregme/control/config.py``, ``tuned``);
* objective: disturbance rejection relative to the old ``tuned`` preset, the peak |p| after a unit
  step of horizontal acceleration disturbance plus the peak |θ| after a unit step of angular
  acceleration (what the arm's coupling is; both from ``AxisModel.simulate`` on the paper vehicle),
  for yaw twice the peak |ψ|. Lower is better; 1 + 1 = 2 is the old preset;
* method: Nelder-Mead on the objective plus a penalty on the constraints (log parameters clipped
  to the box), from the starts in ``STARTS``.
  Log-uniform random sampling of the box found no point meeting (1) and (2) in 400 samples: the
  feasible set is a thin sliver (position Λ_p K_p just above δ_f/ρ∞ = 4, attitude Λ_q K_q above
  ~60 for (c), and the 50 ms lag capping the attitude loop's crossover).

    python benchmarks/tuned_preset_search.py [--slack 0.05] [--models horizontal yaw]

Measured (the horizontal search from the first start, slack 0.05): K_q = 14.6, Λ_q = 4.0, K_p = 2.78, Λ_p = 1.51,
ε_ω = ε_v = 0.01, ω_d filter 0.2 s, objective 3.12 (the old preset's 2.0, which fails the margins).

The preset rounds it and gives every axis the x/y values (one value per loop field, as the tuner's
parameter space has; position z and yaw pass the margins with them too). Prints the best point per model, its margins, and the objective of the old preset.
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
    "horizontal": [("Kq", 4.0, 20.0), ("Lq", 4.0, 20.0), ("Kp", 1.0, 5.0), ("Lp", 1.0, 5.0),
                   ("eps_w", 0.01, 0.5), ("eps_v", 0.01, 0.5), ("filt", 0.005, 0.2)],
    "yaw": [("Kq", 3.0, 25.0), ("Lq", 3.0, 25.0), ("eps_w", 0.01, 0.5)],
}
STARTS = {"horizontal": [(10.9, 9.1, 2.1, 2.0, 0.01, 0.05, 0.2), (8.0, 8.0, 2.2, 2.2, 0.01, 0.05, 0.15)],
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--slack", type=float, default=0.05)
    ap.add_argument("--models", nargs="+", default=list(BOX), choices=list(BOX))
    ap.add_argument("--maxfev", type=int, default=300, help="Nelder-Mead evaluations per start")
    args = ap.parse_args()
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

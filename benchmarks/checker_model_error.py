"""Model error each PreGME preset tolerates on the non-MuJoCo rigid-body plant, and what the
checker predicts.

Usage: python benchmarks/checker_model_error.py [--vehicle paper] [--presets pregme pregme-checked ...]
       python benchmarks/checker_model_error.py --simulator [--seeds 2] [--workers 2] [--presets ...]

The controller is always told the vehicle's nominal numbers (50 ms motor lag on the paper
vehicle); the plant's motor lag, base inertia (a factor on it) or centre of mass (an offset along
x_B) differ. For each preset it prints

* predicted: the plant lags (grid below) where the linearised loop is stable
  (``pregme.control.is_stable`` with the plant lag differing from the controller's), and the
  inertia factors the attitude gain margins tolerate at the nominal lag
  (``MarginReport.inertia_scale_range``);
* simulated, small signal: stability after a 0.01 rad/s roll-rate kick over the same lag grid and
  an inertia grid (``simulated_stable``);
* simulated, the setpoint step (0.8, -0.8, 0.8) m for 8 s: "flies" = no tip-over and mean
  |p - p_d| over the last second below 5 cm (the paper's rho_inf), with the fraction of samples
  outside the position and attitude envelopes.

Sizes: 7 lags, 5 inertia factors, 4 centre-of-mass offsets per preset (about 1 min for five presets).

``--simulator``: the same question in the MuJoCo simulator (the arm swinging, sensors, the full
vehicle), with its model-error vehicle (``paper:motor-tau=F``, ``paper:base-inertia=F``,
``paper:com=X,0,0``; :mod:`pregme.sim.model_error`): the setpoint scenario, seeds 0..N-1; a
setting "flies" when no trial fails and the steady-state error (the paper's metric) stays below
the position envelope's ρ∞ (5 cm). Beside it the checker's prediction: the margins (all loops
and axes, thresholds 6 dB / 30° / 10 ms) with the plant's lag differing from the controller's,
and the inertia factors the attitude gain margins tolerate; for the centre of mass the checker has
no model (a constant torque m g |Δc| the attitude observer must absorb), its feasibility bound is
the roll/pitch torque available at hover, ``Δc_max = τ_avail/(m g)``.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from pregme.control import Timing, analyse_margins, check_manoeuvre, get_preset, is_stable
from pregme.sim.rigid_body import fly, simulated_stable, vehicle_info

LAGS = (0.0, 0.025, 0.04, 0.05, 0.065, 0.08, 0.1)
INERTIA = (0.25, 0.5, 1.0, 2.0, 4.0)
COM_X = (0.0, 0.02, 0.05, 0.1)
STEP = (0.8, -0.8, 0.8)
CONFIGS = {"pregme": ("paper", {}), "pregme-checked": ("tuned", {}), "baseline-2": ("paper", {"eso_compensation": False}),
           "baseline-3": ("paper", {"preset_trajectory": False}), "gme-linear": ("paper", {"observer_gain": "linear"})}


def _flies(f) -> tuple[bool, float, float, float]:
    err = math.inf if f.diverged else float(np.mean(np.linalg.norm(f.p_err[-250:], axis=1)))
    return err < 0.05, f.envelope_violation(0.5, "position"), f.envelope_violation(0.0, "attitude"), err


def _fmt_step(values, rows) -> str:
    """value:final error cm, '+' flies, '-' not ('x' tipped over)."""
    return " ".join(f"{v:g}:{'x' if not math.isfinite(r[3]) else f'{r[3] * 100:.1f}'}{'+' if r[0] else '-'}"
                    for v, r in zip(values, rows))


def _fmt(values, oks) -> str:
    return " ".join(f"{v:g}{'+' if ok else '-'}" for v, ok in zip(values, oks))


SIM_TAU = (0.3, 0.5, 1.0, 1.3, 1.6, 2.0, 2.5, 3.0)       # motor time constant x factor
SIM_INERTIA = (0.3, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0)   # base inertia x factor
SIM_COM_X = (0.0, 0.03, 0.06, 0.1)          # CoM offset along x_B, m
SIM_LABEL_SEP = "@"


def model_error_trial(spec):
    """One MuJoCo trial on the model-error vehicle its label names (module level: picklable)."""
    from pregme.sim.runner import run_trial

    return run_trial(spec.scenario, spec.controller, seed=spec.seed, duration_s=spec.duration_s,
                     vehicle=spec.label.split(SIM_LABEL_SEP, 1)[1],
                     controller_options=dict(spec.controller_options) or None)


def simulator_settings():
    """(kind, value, vehicle string) of every model-error setting flown."""
    out = [("motor-tau", f, "paper" if f == 1.0 else f"paper:motor-tau={f:g}") for f in SIM_TAU]
    out += [("base-inertia", f, f"paper:base-inertia={f:g}") for f in SIM_INERTIA if f != 1.0]
    out += [("com", c, f"paper:com={c:g},0,0") for c in SIM_COM_X if c != 0.0]
    return out


def predicted(cfg, veh) -> dict:
    """The checker's predictions for ``cfg`` on ``veh`` (module docstring)."""
    tau0 = veh.motor_time_constant_s
    ctau = tau0 if cfg.motor_model else 0.0
    lag_ok = {f: analyse_margins(cfg, veh, Timing(motor_tau_s=f * tau0, controller_motor_tau_s=ctau)).ok
              for f in SIM_TAU}
    lag_stable = {f: is_stable(cfg, veh, Timing(motor_tau_s=f * tau0, controller_motor_tau_s=ctau)) for f in SIM_TAU}
    lo, hi = analyse_margins(cfg, veh, Timing()).inertia_scale_range()
    avail = min(check_manoeuvre(cfg, veh, step=(0.01, 0.0, 0.0)).available_torque_Nm)
    return {"lag_ok": lag_ok, "lag_stable": lag_stable, "inertia": (lo, hi),
            "com_max": avail / (veh.mass_total_kg * veh.gravity_mps2)}


def simulator_main(args) -> None:
    from pregme.experiments.sweep import TrialSpec, run_sweep
    from pregme.sim.rigid_body import vehicle_info

    veh = vehicle_info("paper")
    settings = simulator_settings()
    specs = [TrialSpec("setpoint", name, seed, label=f"{name}{SIM_LABEL_SEP}{v}")
             for name in args.presets for _, _, v in settings for seed in range(args.seeds)]
    records = run_sweep(specs, args.out, trial_fn=model_error_trial, workers=args.workers, progress=False)
    print(f"MuJoCo setpoint scenario, seeds 0..{args.seeds - 1}; '+' flies (no failed trial, steady error "
          f"< 5 cm), '-' not; checker: margins pass / linearised loop stable")
    for name in args.presets:
        preset, change = CONFIGS[name]
        cfg = get_preset(preset).replace(**change) if change else get_preset(preset)
        pr = predicted(cfg, veh)
        print(f"\n{name} (config {cfg.name!r})")
        for kind in ("motor-tau", "base-inertia", "com"):
            cells = []
            for k, value, v in [s_ for s_ in settings if s_[0] == kind] + (
                    [("base-inertia", 1.0, "paper"), ] if kind == "base-inertia" else []):
                rs = [r for r in records if r["spec"]["label"] == f"{name}{SIM_LABEL_SEP}{v}"]
                failed = sum(r["status"] != "OK" for r in rs)
                st = [r["metrics"].get("steady_mean_err_cm") for r in rs if r["status"] == "OK"]
                st = [x for x in st if x is not None]
                err = max(st) if len(st) == len(rs) and st else math.inf
                vq = max((r["metrics"].get("envelope_violation_frac_q") or 0.0) for r in rs) if rs else math.nan
                vp = max((r["metrics"].get("envelope_violation_frac_p") or 0.0) for r in rs) if rs else math.nan
                flies = failed == 0 and err < 5.0
                cells.append((value, f"{value:g}:{'+' if flies else '-'}"
                              f"({failed}f,{err:.2f}cm,viol p {100 * vp:.1f}% q {100 * vq:.1f}%)"))
            cells.sort()
            print(f"  simulated {kind:<13}: " + " ".join(c for _, c in cells))
        print("  checker, motor-tau x      : " + " ".join(
            f"{f:g}:{'pass' if pr['lag_ok'][f] else ('stable' if pr['lag_stable'][f] else 'unstable')}"
            for f in SIM_TAU))
        lo, hi = pr["inertia"]
        print(f"  checker, inertia x range   : {lo:.3g} .. {hi:.3g} (attitude gain margins)" if np.isfinite(lo)
              else "  checker, inertia x range   : none (unstable at the nominal lag)")
        print(f"  checker, CoM offset bound  : {pr['com_max'] * 100:.0f} cm (roll/pitch torque at hover)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="paper")
    ap.add_argument("--presets", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--simulator", action="store_true", help="fly the MuJoCo simulator's model-error vehicles")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="results/i11-model-error")
    args = ap.parse_args()
    if args.simulator:
        simulator_main(args)
        return
    veh = vehicle_info(args.vehicle)
    tau0 = veh.motor_time_constant_s
    print(f"vehicle {args.vehicle}: controller told motor lag {tau0 * 1e3:g} ms; '+' stable/flies, '-' not")
    for name in args.presets:
        preset, change = CONFIGS[name]
        cfg = get_preset(preset).replace(**change) if change else get_preset(preset)
        ctau = tau0 if cfg.motor_model else 0.0
        pred_lag = [is_stable(cfg, veh, Timing(motor_tau_s=x, controller_motor_tau_s=ctau)) for x in LAGS]
        lo, hi = analyse_margins(cfg, veh, Timing()).inertia_scale_range()
        kick = dict(duration_s=3.0, initial_omega_B=(0.01, 0.0, 0.0), physics_dt=0.004)
        sim_lag = [simulated_stable(fly(name, veh, motor_tau_s=x, **kick)) for x in LAGS]
        sim_in = [simulated_stable(fly(name, veh, inertia_scale=s, **kick)) for s in INERTIA]
        step = dict(duration_s=8.0, step_W=STEP, step_at_s=0.5, physics_dt=0.004)
        fl_lag = [_flies(fly(name, veh, motor_tau_s=x, **step)) for x in LAGS]
        fl_in = [_flies(fly(name, veh, inertia_scale=s, **step)) for s in INERTIA]
        fl_com = [_flies(fly(name, veh, com_offset_B=(c, 0.0, 0.0), **step)) for c in COM_X]
        print(f"\n{name} (config {cfg.name!r}, motor_model={cfg.motor_model})")
        print(f"  predicted stable, plant lag ms : {_fmt([x * 1e3 for x in LAGS], pred_lag)}")
        print(f"  simulated stable, plant lag ms : {_fmt([x * 1e3 for x in LAGS], sim_lag)}")
        print(f"  predicted inertia factor range : {lo:.3g} .. {hi:.3g}" if np.isfinite(lo) else
              "  predicted inertia factor range : none (unstable at the nominal lag)")
        print(f"  simulated stable, inertia x    : {_fmt(INERTIA, sim_in)}")
        print("  setpoint step (value:final |p - p_d| cm, x: tipped over):")
        print(f"    plant lag ms  : {_fmt_step([x * 1e3 for x in LAGS], fl_lag)}")
        print(f"    inertia x     : {_fmt_step(INERTIA, fl_in)}")
        print(f"    CoM x_B cm    : {_fmt_step([c * 100 for c in COM_X], fl_com)}")
        nominal = fl_lag[LAGS.index(tau0)] if tau0 in LAGS else None
        if nominal:
            print(f"  nominal step: envelope violations position {nominal[1]:.1%}, attitude {nominal[2]:.1%}")


if __name__ == "__main__":
    main()

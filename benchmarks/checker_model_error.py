"""Model error each PreGME preset tolerates on the non-MuJoCo rigid-body plant, and what the
checker predicts.

Usage: python benchmarks/checker_model_error.py [--vehicle paper] [--presets pregme pregme-tuned ...]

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
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from pregme.control import Timing, analyse_margins, get_preset, is_stable
from pregme.sim.rigid_body import fly, simulated_stable, vehicle_info

LAGS = (0.0, 0.025, 0.04, 0.05, 0.065, 0.08, 0.1)
INERTIA = (0.25, 0.5, 1.0, 2.0, 4.0)
COM_X = (0.0, 0.02, 0.05, 0.1)
STEP = (0.8, -0.8, 0.8)
CONFIGS = {"pregme": ("paper", {}), "pregme-tuned": ("tuned", {}), "baseline-2": ("paper", {"eso_compensation": False}),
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="paper")
    ap.add_argument("--presets", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    args = ap.parse_args()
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

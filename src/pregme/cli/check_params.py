"""``pregme check-params``: the conditions of Theorems 1 and 2 for a preset or a TOML config."""

from __future__ import annotations

import argparse

from pregme.control.conditions import DEFAULT_DELTA_B, DEFAULT_DELTA_F, DEFAULT_INITIAL_ERROR, check_conditions
from pregme.control.config import PRESETS, get_preset, load_config


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "check-params", help="check the conditions of Theorems 1-2 (exit 1 if one fails)",
        description="Evaluate conditions (a)-(c) of Theorems 1 and 2 per loop and axis; print the "
                    "margins, the smallest c and rho0 that pass; exit 1 when a condition fails.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    src = p.add_mutually_exclusive_group()
    src.add_argument("--preset", choices=sorted(PRESETS), default="paper")
    src.add_argument("--config", metavar="FILE.toml", help="a TOML configuration (overrides a preset)")
    p.add_argument("--initial-error", nargs=3, type=float, metavar=("EX", "EY", "EZ"),
                   default=list(DEFAULT_INITIAL_ERROR), help="position error p(0) - p_d(0), m")
    p.add_argument("--initial-error-rate", nargs=3, type=float, metavar=("VX", "VY", "VZ"),
                   default=[0.0, 0.0, 0.0], help="its rate, m/s")
    p.add_argument("--initial-attitude-error", nargs=3, type=float, metavar=("QX", "QY", "QZ"),
                   default=[0.0, 0.0, 0.0], help="vector part of the error quaternion at t=0")
    p.add_argument("--delta-f", nargs=2, type=float, metavar=("POS", "ATT"), default=list(DEFAULT_DELTA_F),
                   help="ESO error bound after convergence (m/s^2, rad/s^2)")
    p.add_argument("--delta-b", nargs=2, type=float, metavar=("POS", "ATT"), default=list(DEFAULT_DELTA_B),
                   help="ESO error bound before convergence (m/s^2, rad/s^2)")
    p.add_argument("--t-f", nargs=2, type=float, metavar=("POS", "ATT"), default=None,
                   help="ESO convergence time, s (default: ln(delta_b/delta_f)/small-error bandwidth)")
    p.set_defaults(handler=_run)


def _run(args) -> int:
    cfg = load_config(args.config) if args.config else get_preset(args.preset)
    report = check_conditions(
        cfg, initial_error=args.initial_error, initial_error_rate=args.initial_error_rate,
        initial_attitude_error=args.initial_attitude_error, delta_f=args.delta_f,
        delta_b=args.delta_b, t_f=tuple(args.t_f) if args.t_f else (None, None))
    print(report.table())
    if report.ok:
        print("all conditions hold")
        return 0
    for line in report.failures():
        print(line)
    return 1

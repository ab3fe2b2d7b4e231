"""``pregme faults``: every controller under each in-flight fault, as a table."""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

from pregme.cli.flags import add_plant_flag, check_duration, check_trials, check_workers
from pregme.errors import ConfigError
from pregme.experiments.faults import DEFAULT_CONTROLLERS, aggregate, run_faults, save, table_markdown
from pregme.scenarios.faults import FAULT_KINDS


def register(subparsers) -> None:
    """Add ``faults`` to the ``pregme`` command."""
    p = subparsers.add_parser("faults", help="every controller under each fault in flight (table)",
                              description="Fly a base scenario with one fault at a time (each kind of "
                                          "pregme.scenarios.faults, at its default duration and magnitude) for "
                                          "every controller; print and save the table.")
    p.add_argument("--trials", type=int, default=3, help="seeds 0..N-1 per fault and controller (default 3)")
    p.add_argument("--scenario", default="setpoint", help="base scenario name or TOML path (default setpoint)")
    p.add_argument("--at", type=float, default=10.0, metavar="S", help="fault start, s (default 10)")
    p.add_argument("--duration", type=float, default=20.0, metavar="S",
                   help="trial length, s (default 20)")
    p.add_argument("--controllers", nargs="+", default=None, metavar="NAME",
                   help=f"controllers (default: {' '.join(DEFAULT_CONTROLLERS)})")
    p.add_argument("--kinds", nargs="+", default=None, metavar="KIND",
                   help=f"fault kinds (default all: {' '.join(FAULT_KINDS)})")
    p.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--out", type=Path, default=Path("results/faults"), help="output directory")
    p.add_argument("--vehicle", default="paper", help="vehicle of every trial: a shipped name or a vehicle file "
                   "PATH.toml (default paper)")
    add_plant_flag(p)
    p.set_defaults(handler=_cmd_faults)


def _cmd_faults(args: argparse.Namespace) -> int:
    from pregme.controllers.registry import CONTROLLERS

    check_trials(args.trials)
    check_workers(args.workers)
    check_duration(args.duration)
    if not (math.isfinite(args.at) and 0.0 <= args.at < args.duration):
        raise ConfigError(f"--at={args.at} is not valid; valid: [0, --duration={args.duration:g}) s")
    controllers = tuple(args.controllers or DEFAULT_CONTROLLERS)
    for c in controllers:
        if c not in CONTROLLERS and ":" not in c:
            raise ConfigError(f"--controllers {c!r} is not known; valid: {', '.join(CONTROLLERS)}")
    kinds = tuple(args.kinds or FAULT_KINDS)
    for k in kinds:
        if k not in FAULT_KINDS:
            raise ConfigError(f"--kinds {k!r} is not valid; valid: {', '.join(FAULT_KINDS)}")
    from pregme.sim.model_builder import load_parameters

    try:
        load_parameters(args.vehicle)  # a bad vehicle fails here, before any trial
    except ConfigError as err:
        raise ConfigError(f"--vehicle: {err}") from None
    start = time.perf_counter()

    def progress(i, n, rec):
        print(f"[{i}/{n}] {rec['fault']} / {rec['controller']} / seed {rec['seed']}: {rec['status']}", flush=True)

    records = run_faults(args.scenario, controllers=controllers, kinds=kinds, n_trials=args.trials, plant=args.plant,
                         t_s=args.at, duration_s=args.duration, workers=args.workers, progress=progress,
                         vehicle=args.vehicle)
    rows = aggregate(records)
    meta = {"scenario": args.scenario, "plant": args.plant or "scenario's", "trials": args.trials, "at_s": args.at, "duration_s": args.duration,
            "controllers": list(controllers), "kinds": list(kinds),
            "wall_s": time.perf_counter() - start}
    path = save(args.out, records, rows, meta)
    print(table_markdown(rows))
    print(f"wrote {path} (.csv, trials.json) in {time.perf_counter() - start:.0f} s")
    return 0

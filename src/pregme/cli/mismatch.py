"""``pregme mismatch``: every controller on a plant that differs from what it is told (model error)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from pregme.cli.flags import check_duration, check_trials, check_workers
from pregme.errors import ConfigError
from pregme.experiments.mismatch import (DEFAULT_CONTROLLERS, DEFAULT_SCENARIOS, LEVELS, default_controllers,
                                         mismatch_markdown, run_mismatch)


def register(subparsers) -> None:
    """Add ``mismatch`` to the ``pregme`` command."""
    p = subparsers.add_parser("mismatch", help="every controller on a plant that differs from its model (table)",
                              description="Sweep each model-error setting (pregme.sim.model_error) over its "
                                          "levels for every controller on evaluation seeds; write mismatch.md "
                                          "and mismatch.json.")
    p.add_argument("--trials", type=int, default=5, help="evaluation seeds 0..N-1 per cell (default 5)")
    p.add_argument("--controllers", nargs="+", default=None, metavar="NAME",
                   help=f"controllers (default: {' '.join(DEFAULT_CONTROLLERS)} and every shipped tuned preset)")
    p.add_argument("--scenarios", nargs="+", default=list(DEFAULT_SCENARIOS), metavar="NAME",
                   help=f"scenarios (default: {' '.join(DEFAULT_SCENARIOS)})")
    p.add_argument("--settings", nargs="+", default=list(LEVELS), metavar="KEY",
                   help=f"model-error settings swept (default all: {' '.join(LEVELS)})")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="flight length, s (default the scenario's)")
    p.add_argument("--workers", type=int, default=None, help="worker processes")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--out", type=Path, default=Path("results/mismatch"), help="output directory")
    p.add_argument("--vehicle", default="paper", help="the nominal vehicle (model error is applied to it): a "
                   "shipped name or a vehicle file PATH.toml (default paper)")
    p.set_defaults(handler=_cmd_mismatch)


def _cmd_mismatch(args: argparse.Namespace) -> int:
    from pregme.controllers.registry import CONTROLLERS
    from pregme.scenarios import load_scenario

    check_trials(args.trials)
    check_duration(args.duration)
    check_workers(args.workers)
    for s in args.scenarios:
        load_scenario(s)
    from pregme.sim.model_builder import load_parameters

    try:
        load_parameters(args.vehicle)  # a bad vehicle fails here, before any trial
    except ConfigError as err:
        raise ConfigError(f"--vehicle: {err}") from None
    from pregme.experiments.flight_comparison import claim_vehicle

    claim_vehicle(args.out, args.vehicle)  # one vehicle per output directory (trials resume by name)
    if args.controllers is None:
        controllers = default_controllers()
    else:
        for c in args.controllers:
            if c not in CONTROLLERS:
                raise ConfigError(f"--controllers={c!r} is not valid; valid: {', '.join(CONTROLLERS)}")
        controllers = list(args.controllers)
    start = time.perf_counter()
    rows = run_mismatch(args.out, controllers=controllers, scenarios=tuple(args.scenarios), n_trials=args.trials,
                        settings=tuple(args.settings), duration_s=args.duration, workers=args.workers,
                        progress=not args.no_progress, vehicle=args.vehicle)
    print(mismatch_markdown(rows))
    print(f"wrote {args.out / 'mismatch.md'} (.json) in {time.perf_counter() - start:.0f} s")
    return 0

"""``pregme calibrate`` (the lab profile from the baselines' real flights) and ``pregme real-flights``
(the held-out prediction on a plant profile beside the real numbers)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pregme.cli.flags import check_workers
from pregme.errors import ConfigError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "calibrate", help="fit the lab plant profile to Baseline I/II's real flights (never PreGME's)",
        description="Sensitivity of each baseline target to each effect magnitude, then a regularised "
                    "coordinate search of the most sensitive ones on training seeds "
                    "(pregme.experiments.calibrate; docs/real-flights.md). Writes calibration.json and lab.toml.")
    p.add_argument("--out", default="results/calibration", metavar="DIR", help="output directory")
    p.add_argument("--budget", type=int, default=24, metavar="N",
                   help="fit evaluations after the sensitivity (each: 8 trials; default 24)")
    p.add_argument("--fit", type=int, default=4, metavar="K", help="how many magnitudes to fit (default 4)")
    p.add_argument("--seeds", type=int, nargs="+", default=[100, 101], metavar="SEED",
                   help="training seeds (>= 10; default 100 101)")
    p.add_argument("--workers", type=int, default=2, help="trials flown at once (threads; default 2)")
    p.set_defaults(handler=_calibrate)

    q = subparsers.add_parser(
        "real-flights", help="PreGME and the baselines on plant profiles beside the paper's real flights",
        description="Fly staff, mixology and cart on seeds 0..N-1 with PreGME (paper preset, tuned), "
                    "Baseline I and II on each --plant, beside the real numbers, with the pass criteria "
                    "and each controller's sensitivity to each effect (pregme.experiments.real_flights).")
    q.add_argument("--plant", nargs="+", default=["ideal", "lab"], metavar="ideal|lab|FILE.toml",
                   help="plant profiles (default: ideal lab; the last one gets the sensitivity)")
    q.add_argument("--trials", type=int, default=10, help="seeds 0..N-1 (default 10)")
    q.add_argument("--no-sensitivity", action="store_true", help="skip the per-effect sensitivity")
    q.add_argument("--workers", type=int, default=2, help="trials flown at once (threads; default 2)")
    q.add_argument("--out", default="results/real_flights.json", metavar="FILE.json")
    q.set_defaults(handler=_real_flights)


def _calibrate(args: argparse.Namespace) -> int:
    from pregme.experiments.calibrate import calibrate

    check_workers(args.workers)
    cmd = "pregme " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["calibrate"] else "pregme calibrate"
    calibrate(args.out, budget=args.budget, seeds=tuple(args.seeds), n_fitted=args.fit, workers=args.workers,
              command=cmd)
    print(f"-> {Path(args.out) / 'calibration.json'}, {Path(args.out) / 'lab.toml'}")
    return 0


def _real_flights(args: argparse.Namespace) -> int:
    from pregme.experiments.real_flights import predict
    from pregme.report.real_flights import section
    from pregme.scenarios.plant_effects import load_plant

    check_workers(args.workers)
    if not 1 <= args.trials <= 100:
        raise ConfigError(f"--trials={args.trials} is not valid; valid: an integer in [1, 100]")
    for p in args.plant:
        load_plant(p)
    if not str(args.out).endswith(".json"):
        raise ConfigError(f"--out={args.out!r} must name a .json file")
    record = predict(plants=tuple(args.plant), seeds=range(args.trials), workers=args.workers,
                     sensitivity=not args.no_sensitivity)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(record, indent=1) + "\n")
    md = out.with_suffix(".md")
    md.write_text(section(record))
    print(f"-> {out}, {md}")
    return 0

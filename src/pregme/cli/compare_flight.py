"""``pregme compare-flight``: the paper's reading against the public flight code's, both vehicles."""

from __future__ import annotations

import argparse
from pathlib import Path

from pregme.errors import ConfigError
from pregme.experiments.flight_comparison import report_section_text, run_comparison


def register(subparsers) -> None:
    p = subparsers.add_parser("compare-flight", help="paper vs public flight code: comparison table and ablations",
                              description="Fly pregme, pregme-flight (both presets), pregme-checked and px4 on "
                                          "the paper's vehicle and q940, plus one ablation per difference; "
                                          "write comparison.md.")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (resumable)")
    p.add_argument("--trials", type=int, default=3, help="trials per (scenario, controller) (default 3)")
    p.add_argument("--ablation-trials", type=int, default=2, help="trials per ablation row (default 2; 0: none)")
    p.add_argument("--workers", type=int, default=None, help="parallel processes (default: all cores)")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="override every flight's length, s")
    p.add_argument("--scenario", action="append", default=None, help="only this scenario (repeatable)")
    p.set_defaults(handler=_cli)


def _cli(args: argparse.Namespace) -> int:
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers={args.workers} must be >= 1")
    recs = run_comparison(args.out, n_trials=args.trials, ablation_trials=args.ablation_trials,
                          scenarios=args.scenario, duration_s=args.duration, workers=args.workers)
    text = "# PreGME: paper vs public flight code\n\n## Paper vs public code\n\n" + report_section_text(recs)
    path = Path(args.out) / "comparison.md"
    path.write_text(text)
    print(f"comparison -> {path}")
    return 0

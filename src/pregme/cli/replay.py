"""``pregme replay``: our PX4 port open-loop on a real PX4 flight log, against what the firmware commanded."""

from __future__ import annotations

import json
from pathlib import Path

from pregme.experiments.replay import jsonable, format_summary, replay, replay_figure


def register(subparsers) -> None:
    p = subparsers.add_parser("replay", help="replay our PX4 port open-loop on a real PX4 flight log (ULog)",
                              description="Feed our PX4 v1.13 port the measured rates, attitudes and setpoints "
                                          "of a PX4 log, with the log's parameters, and compare with what the "
                                          "firmware commanded (per axis correlation, RMS difference, lag).")
    p.add_argument("log", metavar="LOG.ulg", help="a PX4 ULog file (multicopter or VTOL in multicopter mode)")
    p.add_argument("--controller", default="px4", help="the port to replay (only px4)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="where replay.json and replay.png go (default: runs/replay-<log name>)")
    p.set_defaults(handler=_cli)


def _cli(args) -> int:
    summary, loops = replay(args.log, args.controller)
    out = Path(args.out) if args.out else Path("runs") / f"replay-{Path(args.log).stem}"
    out.mkdir(parents=True, exist_ok=True)
    (out / "replay.json").write_text(json.dumps(jsonable(summary), indent=1) + "\n")
    replay_figure(loops, out / "replay.png", f"{summary['log']} (PX4 {summary['px4']}): firmware vs our port")
    print(format_summary(summary))
    print(f"-> {out / 'replay.json'}, {out / 'replay.png'}")
    return 0

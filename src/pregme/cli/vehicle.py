"""``pregme vehicle``: one screen about a vehicle (a shipped name or a file) and its three views."""

from __future__ import annotations

from pathlib import Path

from pregme.errors import ConfigError


def register(sub) -> None:
    p = sub.add_parser("vehicle", help="one screen about a vehicle (mass, balance, authority, arm reach and "
                       "rotor clearance) and a PNG of it in three views")
    p.add_argument("vehicle", help="a shipped vehicle (pregme list) or a vehicle file PATH.toml (docs/vehicles.md)")
    p.add_argument("--png", type=Path, default=None,
                   help="where the three views go (default: <vehicle>-views.png in the current folder)")
    p.add_argument("--samples", type=int, default=4000,
                   help="random arm configurations for the reach and the strike check, besides the joint box's "
                        "corners (default 4000, [0, 1000000])")
    p.set_defaults(handler=_run)


def _run(args) -> int:
    from pregme.plotting.vehicle import three_views
    from pregme.sim.vehicle_summary import summarize

    if not 0 <= args.samples <= 1_000_000:
        raise ConfigError(f"--samples={args.samples!r} is out of range; valid: [0, 1000000]")
    summary = summarize(args.vehicle, samples=args.samples)
    print(summary.table())
    stem = Path(args.vehicle).stem if args.vehicle.endswith(".toml") else args.vehicle.replace(":", "_")
    png = args.png if args.png is not None else Path(f"{stem}-views.png")
    print(f"  three views       {three_views(summary.geometry, args.vehicle, png)}")
    return 0

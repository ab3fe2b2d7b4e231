"""``pregme px4-sim``: serve PX4 (SITL over TCP, or HITL over a serial port) as its simulator and
fly a scenario with it (:mod:`pregme.sim.px4_sitl`; step by step in ``docs/px4.md``)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from pregme.errors import ConfigError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "px4-sim", help="be PX4's external simulator (MAVLink HIL) and fly a scenario with PX4",
        description="Listen on TCP 4560+N for PX4 SITL (or talk to a Pixhawk in HIL mode over --serial), "
                    "serve HIL_SENSOR, mocap ODOMETRY and HIL_STATE_QUATERNION, drive the rotors from "
                    "HIL_ACTUATOR_CONTROLS, arm PX4 and fly the scenario's reference in offboard mode; "
                    "write series.npz, summary.json, pretrial.npz and trial.ulg. See docs/px4.md.")
    p.add_argument("scenario", help="scenario name (see `pregme list`) or path to a TOML file")
    p.add_argument("--vehicle", default="paper", help="vehicle parameter table (default: paper)")
    p.add_argument("--instance", type=int, default=0, metavar="N",
                   help="PX4 instance (px4 -i N): TCP port 4560+N, offboard UDP 14540+N (default 0)")
    p.add_argument("--out", default=None, metavar="DIR", help="output directory (default: runs/<scenario>-px4-sitl-seed<N>)")
    p.add_argument("--seed", type=int, default=0, help="trial seed, integer >= 0 (default 0)")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="trial length, s (default: the scenario's)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on for PX4 (default 127.0.0.1; 0.0.0.0 for a PX4 in a container or "
                        "on another machine, started with PX4_SIM_HOSTNAME)")
    p.add_argument("--free-run", action="store_true",
                   help="pace the physics by the wall clock instead of lockstep (always so with --serial)")
    p.add_argument("--serial", default=None, metavar="DEVICE[:BAUD]",
                   help="HITL: a Pixhawk in HIL mode on this serial port (pyserial; default baud 921600)")
    p.add_argument("--no-offboard", action="store_true",
                   help="do not run our offboard client (you arm PX4 and fly it yourself)")
    p.add_argument("--connect-timeout", type=float, default=120.0, metavar="S",
                   help="wait this long for PX4 to connect, s (default 120)")
    p.add_argument("--stall-timeout", type=float, default=10.0, metavar="S",
                   help="end the trial if PX4 sends no actuator message for this long, s (default 10)")
    p.add_argument("--arm-timeout", type=float, default=90.0, metavar="S",
                   help="end the trial if PX4 has not armed by this PX4 time, s (default 90)")
    p.add_argument("--write-params", default=None, metavar="FILE",
                   help="write the PX4 parameter file of --vehicle for this scenario's sensors and exit "
                        "(the shipped vehicles' are in pregme/models/px4_<vehicle>.params)")
    p.set_defaults(handler=_run)


def _run(args: argparse.Namespace) -> int:
    if args.write_params:
        from pregme.scenarios import load_scenario
        from pregme.sim.px4_params import write_px4_parameters

        sc = load_scenario(args.scenario)
        path = write_px4_parameters(args.write_params, args.vehicle, sc.sensors,
                                    f"pregme vehicle {args.vehicle!r}, scenario {sc.name!r}: PX4 parameters for pregme px4-sim")
        print(f"PX4 parameters -> {path}")
        return 0

    try:
        import pymavlink  # noqa: F401
    except ImportError:
        raise ConfigError("px4-sim needs pymavlink: install the px4 extra (pip install 'pregme[px4]')") from None
    from pregme.sim.px4_sitl import Px4SimOptions, fly_px4

    if args.seed < 0:
        raise ConfigError(f"--seed={args.seed} must be an integer >= 0")
    if args.duration is not None and not (math.isfinite(args.duration) and 0.0 < args.duration <= 3600.0):
        raise ConfigError(f"--duration={args.duration} must be in (0, 3600] s")
    flags = {"instance": ("--instance", args.instance), "connect_timeout_s": ("--connect-timeout", args.connect_timeout),
             "stall_timeout_s": ("--stall-timeout", args.stall_timeout), "arm_timeout_s": ("--arm-timeout", args.arm_timeout)}
    try:
        opt = Px4SimOptions(instance=args.instance, host=args.host, lockstep=not args.free_run, serial=args.serial,
                            offboard=not args.no_offboard, connect_timeout_s=args.connect_timeout,
                            stall_timeout_s=args.stall_timeout, arm_timeout_s=args.arm_timeout)
    except ConfigError as err:
        name = str(err).split("=", 1)[0]
        flag, _ = flags.get(name, (name, None))
        raise ConfigError(f"{flag}{str(err)[len(name):]}") from None
    result = fly_px4(args.scenario, vehicle=args.vehicle, seed=args.seed, duration_s=args.duration, options=opt,
                     log=lambda s: print(f"px4-sim: {s}", file=sys.stderr, flush=True))
    out = Path(args.out) if args.out else Path("runs") / f"{result.scenario}-px4-sitl-seed{args.seed}"
    result.save(out)
    print(f"{result.one_line()} -> {out}")
    return 0 if result.status.name == "OK" else 1

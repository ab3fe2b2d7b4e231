"""``pregme run`` (one closed-loop trial) and ``pregme list`` (controllers and scenarios)."""

from __future__ import annotations

import argparse
from pathlib import Path

from pregme.cli.flags import add_plant_flag, check_plant
from pregme.errors import ConfigError


def register(subparsers) -> None:
    p = subparsers.add_parser("run", help="fly one scenario with one controller in the simulator",
                              description="Fly one closed-loop trial; write series.npz and summary.json.")
    p.add_argument("scenario", help="scenario name (see `pregme list`) or path to a TOML file")
    p.add_argument("--controller", required=True,
                   help="controller name (see `pregme list`), or module:factory")
    p.add_argument("--seed", type=int, default=0, help="trial seed, integer >= 0 (default 0)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="flight length in s (default: the scenario's)")
    p.add_argument("--vehicle", default="paper", help="vehicle: a shipped name or a vehicle file PATH.toml (docs/vehicles.md), with optional :variant and model-error suffixes (see `pregme list`; default: paper)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output directory (default: runs/<scenario>-<controller>-seed<N>)")
    p.add_argument("--video", default=None, metavar="FILE.mp4",
                   help="also render the flight offscreen to this .mp4/.gif (MUJOCO_GL=egl or osmesa)")
    p.add_argument("--ulog", default=None, metavar="FILE.ulg",
                   help="also write the trial as a PX4 ULog (Flight Review, PlotJuggler; see pregme.sim.ulog)")
    p.add_argument("--fault", action="append", default=[], metavar="KIND[:T[:DUR[:MAG[:TARGET]]]]",
                   help="add a fault in flight (repeatable): kind, start s (default 5), duration s "
                        "('inf': to the end), magnitude, target; see pregme.scenarios.faults")
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                   help="set one parameter of the controller's parameter space (repeatable; the rest keep "
                        "their defaults); see pregme.controllers.space")
    add_plant_flag(p)
    p.set_defaults(handler=_run)

    if "list" not in subparsers.choices:
        q = subparsers.add_parser("list", help="list the controllers and the scenarios",
                                  description="List the registered controllers and the shipped scenarios.")
        q.set_defaults(handler=_list)


def _run(args: argparse.Namespace) -> int:
    from pregme.sim.runner import run_trial

    if args.seed < 0:
        raise ConfigError(f"--seed={args.seed} must be an integer >= 0")
    if args.duration is not None and not 0.0 < args.duration <= 3600.0:
        raise ConfigError(f"--duration={args.duration} must be in (0, 3600] s")
    if args.ulog and Path(args.ulog).suffix.lower() != ".ulg":
        raise ConfigError(f"--ulog={args.ulog!r} must name a .ulg file")
    if args.video and Path(args.video).suffix.lower() not in (".mp4", ".gif"):
        raise ConfigError(f"--video={args.video!r} must name a .mp4 or .gif file")
    check_plant(args.plant)
    scenario = args.scenario
    if args.fault:
        import dataclasses

        from pregme.scenarios import load_scenario
        from pregme.scenarios.faults import check_combination, parse_fault_spec

        sc = load_scenario(scenario)
        trial_s = sc.duration_s if args.duration is None else args.duration
        faults = tuple(sc.faults) + tuple(parse_fault_spec(f, trial_s) for f in args.fault)
        check_combination(faults, "--fault")
        scenario = dataclasses.replace(sc, faults=faults)
    result = run_trial(scenario, args.controller, seed=args.seed, duration_s=args.duration,
                       vehicle=args.vehicle, controller_options=_param_options(args), plant_profile=args.plant)
    label = args.controller.replace(":", "_").replace("/", "_")
    out = Path(args.out) if args.out else Path("runs") / f"{result.scenario}-{label}-seed{args.seed}"
    result.save(out)
    print(f"{result.one_line()} -> {out}")
    if args.ulog:
        from pregme.sim.ulog import trial_ulog

        print(f"ulog -> {trial_ulog(result, args.ulog, args.controller)}")
    if args.video:
        from pregme.experiments.video import render_video

        print(f"video -> {render_video(result, args.video)}")
    return 0 if result.status.name == "OK" else 1


def _param_options(args: argparse.Namespace) -> dict | None:
    """Controller options from ``--param NAME=VALUE`` over the controller's parameter space (None: none given)."""
    if not args.param:
        return None
    from pregme.controllers.registry import parameter_space
    from pregme.controllers.space import parse_assignments

    space = parameter_space(args.controller)
    changes = parse_assignments(args.param, space)
    vehicle = None
    if space.vehicle_defaults is not None:
        from pregme.sim.plant import Plant

        vehicle = Plant(vehicle=args.vehicle).vehicle_info
    return space.options(space.with_values(changes, vehicle))


def _list(args: argparse.Namespace) -> int:
    from pregme.controllers.registry import CONTROLLERS
    from pregme.scenarios import list_scenarios, load_scenario
    from pregme.sim import model_builder as mb
    from pregme.sim.plant import Plant

    print("controllers:")
    width = max(len(n) for n in CONTROLLERS)
    for name, spec in CONTROLLERS.items():
        print(f"  {name:<{width}}  {spec.description}  [{spec.reference}]")
    print("scenarios:")
    names = list_scenarios()
    width = max(len(n) for n in names)
    for name in names:
        sc = load_scenario(name)
        print(f"  {name:<{width}}  {sc.description} ({sc.duration_s:g} s)")
    print("vehicles (--vehicle NAME[:VARIANT], or your own file PATH.toml: docs/vehicles.md):")
    names = mb.available_vehicles()
    width = max(len(n) for n in names)
    for name in names:
        v = Plant(vehicle=name).vehicle_info
        weight = v.mass_total_kg * v.gravity_mps2
        esc = "" if v.esc_omega_min_ratio is None else ", ESC curve for normalised commands"
        print(f"  {name:<{width}}  {v.mass_total_kg:.3f} kg with arm and gripper, rotors 4 x {v.thrust_max_N:g} N "
              f"(thrust-to-weight {4 * v.thrust_max_N / weight:.2f}){esc}")
    for variant, what in mb.VEHICLE_VARIANTS.items():
        print(f"  variant :{variant}  {what}")
    from pregme.sim.model_error import MODEL_ERROR_KEYS

    print("model error (--vehicle NAME:KEY=VALUE..., the plant differs from what controllers are told):")
    for key, (_, what) in MODEL_ERROR_KEYS.items():
        print(f"  :{key}=  {what}")
    return 0

"""Subcommands ``pregme table``, ``pregme reproduce`` and ``pregme tune`` (thin over the library)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from pregme.cli.flags import add_plant_flag
from pregme.errors import ConfigError


def _check_positive(args, names: tuple[str, ...]) -> None:
    """Raise ConfigError (one line, exit 2) for a count or length that is not > 0."""
    for name in names:
        value = getattr(args, name.lstrip("-").replace("-", "_"), None)
        if value is not None and not (value > 0 and value != float("inf")):
            raise ConfigError(f"{name}={value!r} is not valid; expected a finite number > 0")


def _add_px4_sitl_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--px4-sitl", action="store_true",
                   help="also fly Table I's scenarios as the row 'px4-sitl': PX4 SITL itself through "
                        "`pregme px4-sim`, one freshly started PX4 per trial (docs/px4.md)")
    p.add_argument("--px4-instance", type=int, default=0, metavar="N", help="PX4 instance for --px4-sitl (default 0)")


def _add_sweep_options(p: argparse.ArgumentParser) -> None:
    from pregme.experiments.sweep import BACKENDS

    p.add_argument("--backend", choices=BACKENDS, default="process",
                   help="where trials run: local worker processes (default), threads of this process "
                        "(parallel where the compiled runner flies), a Ray cluster, or serially")
    p.add_argument("--address", default=None,
                   help="Ray cluster address (with --backend ray); default: a local Ray")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes (or threads) for --backend process/threads (default: the CPU count)")
    p.add_argument("--extra", nargs="*", default=None, metavar="CONTROLLER",
                   help="controllers flown beside the paper's (default: pregme-checked, every registered peer "
                        "whose module exists and every shipped tuned preset, e.g. 'px4 (tuned)'); "
                        "'--extra' alone flies none")
    p.add_argument("--ulog", action="store_true",
                   help="also write every stored trial as a PX4 ULog (trial.ulg beside its series.npz)")
    p.add_argument("--tuned", type=Path, nargs="+", default=(), metavar="JSON",
                   help="'pregme tune' results (<controller>-tuned.json) flown as the rows '<controller> "
                        "(tuned)', in place of the shipped presets of the same controllers")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--vehicle", default="paper",
                   help="vehicle of every trial: paper (default), q940, q940:no-arm-gravity, or a vehicle file PATH.toml")
    p.add_argument("--synthetic", action="store_true",
                   help="made-up trials instead of the simulator, to check the pipeline (numbers meaningless)")
    add_plant_flag(p)


#: Extra rows by default: the hand-picked preset and the peers beyond the paper, where they exist; the
#: shipped tuned presets join them (:func:`_extras`).
DEFAULT_EXTRAS = ("pregme-checked", "pregme-flight", "pregme-flight-latest", "gme-linear", "indi", "geometric")


def _extras(args) -> list:
    from pregme.controllers.registry import CONTROLLERS
    from pregme.experiments.reproduce import available_extras
    from pregme.experiments.tune_controller import shipped_presets

    if args.extra is None:
        names = [n for n in DEFAULT_EXTRAS if n in CONTROLLERS] + [entry[0] for entry in shipped_presets()]
        return _buildable(available_extras(names, args.tuned))
    return available_extras(list(args.extra), args.tuned)


def _buildable(entries: list) -> list:
    """Keep the registered controllers whose module exists (others are still being written)."""
    import importlib.util

    from pregme.controllers.registry import CONTROLLERS

    out = []
    for entry in entries:
        name = entry if isinstance(entry, str) else entry[1]
        module = CONTROLLERS[name].factory.split(":")[0]
        if importlib.util.find_spec(module) is not None:
            out.append(entry)
    return out


def _trial_fn(args):
    if args.synthetic:
        from pregme.experiments.synthetic import synthetic_trial

        return synthetic_trial
    vehicle = getattr(args, "vehicle", "paper")
    from pregme.experiments.flight_comparison import claim_vehicle, trial_on_vehicle

    if vehicle != "paper":
        from pregme.sim.model_builder import load_parameters

        load_parameters(vehicle)  # a bad name fails here, before any trial
    claim_vehicle(args.out, vehicle)  # one vehicle per output directory (trials resume by name)
    plant = getattr(args, "plant", None)
    if plant is not None:
        from pregme.experiments.flight_comparison import claim_plant
        from pregme.scenarios.plant_effects import load_plant

        load_plant(plant)  # a bad profile fails here, before any trial
        claim_plant(args.out, plant)  # one plant profile per output directory, as the vehicle
    if vehicle != "paper" or plant not in (None, "ideal"):
        import functools

        return functools.partial(trial_on_vehicle, vehicle, plant=plant)
    return None


def _cmd_table(args) -> int:
    from pregme.experiments.reproduce import table
    from pregme.experiments.table import table1_markdown

    _check_positive(args, ("--trials", "--workers", "--duration"))
    start = time.perf_counter()
    rows = table(args.out, n_trials=args.trials, extra=_extras(args), backend=args.backend,
                 workers=args.workers, address=args.address, trial_fn=_trial_fn(args),
                 progress=not args.no_progress, duration_s=args.duration)
    if args.px4_sitl:
        rows = _px4_sitl_row(args)
    print(table1_markdown(rows))
    print(f"wrote {Path(args.out) / 'table1.md'} (.csv, .json) in {time.perf_counter() - start:.0f} s")
    _write_ulogs(args)
    return 0


def _px4_sitl_row(args) -> list:
    """Fly Table I's scenarios with PX4 SITL through ``pregme px4-sim`` (row ``px4-sitl``) and rebuild
    the table from the stored trials (pregme.experiments.px4_row)."""
    from pregme.experiments import table as tables
    from pregme.experiments.px4_row import fly_px4_sitl_row, table_records
    from pregme.experiments.reproduce import make_plan

    if not 0 <= args.px4_instance <= 999:
        raise ConfigError(f"--px4-instance={args.px4_instance} is not valid; valid: an integer in [0, 999]")
    px4 = fly_px4_sitl_row(args.out, tables.TABLE1_SCENARIOS, args.trials, duration_s=args.duration,
                           instance=args.px4_instance, progress=not args.no_progress)
    keys = {s.key for s in make_plan(args.trials, scenarios=tables.TABLE1_SCENARIOS, extra=_extras(args)).specs()}
    rows = tables.build_table1(table_records(args.out, keys | {r["key"] for r in px4}))
    tables.write_table(rows, args.out, "table1")
    return rows


def _write_ulogs(args) -> None:
    if getattr(args, "ulog", False):
        from pregme.sim.ulog import write_stored_ulogs

        print(f"wrote {write_stored_ulogs(args.out)} ULog files (trial.ulg) under {args.out}")


def _cmd_reproduce(args) -> int:
    from pregme.experiments.reproduce import QUICK_TRIALS, SCENARIOS, reproduce
    from pregme.experiments.sweep import shared_flights

    _default_out(args)
    _check_positive(args, ("--trials", "--workers"))
    trials = args.trials or (QUICK_TRIALS if args.quick else 10)
    if args.px4_sitl and not 0 <= args.px4_instance <= 999:
        raise ConfigError(f"--px4-instance={args.px4_instance} is not valid; valid: an integer in [0, 999]")
    for s in args.scenarios or ():
        if s not in SCENARIOS:
            raise ConfigError(f"--scenarios={s!r} is not valid; expected some of {', '.join(SCENARIOS)}")
    start = time.perf_counter()
    with shared_flights() as share:
        report = reproduce(args.out, n_trials=trials, quick=args.quick, scenarios=args.scenarios or SCENARIOS,
                           extra=_extras(args), backend=args.backend, workers=args.workers,
                           address=args.address, trial_fn=_trial_fn(args), progress=not args.no_progress,
                           videos=args.videos, flight_comparison=args.flight_comparison,
                           single_file=not args.linked_figures,
                           px4_sitl_instance=args.px4_instance if args.px4_sitl else None)
    took = time.perf_counter() - start
    print(f"wrote {report} in {took:.0f} s")
    print(share.timing_line(took))
    _write_ulogs(args)
    return 0


def _cmd_tune(args) -> int:
    """``pregme tune [--controller NAME]``: the one tuner, the same for every controller
    (experiments.tune_controller); default controller pregme."""
    from pregme.experiments import tune_controller as tc

    _check_positive(args, ("--iterations", "--population", "--seeds", "--sigma", "--workers", "--scored"))
    for seed in args.search_seed:
        if seed < 0:
            raise ConfigError(f"--search-seed={seed} is not valid; expected integers >= 0")
    if len(set(args.search_seed)) != len(args.search_seed):
        raise ConfigError(f"--search-seed={' '.join(map(str, args.search_seed))} is not valid; expected distinct seeds")
    from pregme.sim.model_builder import load_parameters

    try:
        load_parameters(args.vehicle)  # a bad vehicle fails here, before any flight
    except ConfigError as err:
        raise ConfigError(f"--vehicle: {err}") from None
    default_out = args.controller if args.row == "tuned" else f"{args.controller}-{args.row}"
    out = args.out if args.out is not None else Path("results/tune") / default_out
    from pregme.experiments.flight_comparison import claim_vehicle

    claim_vehicle(out, args.vehicle)  # one vehicle per output directory (flights resume by name)
    start = time.perf_counter()
    record = tc.run_row(
        args.controller, out, search_seeds=tuple(args.search_seed), row=args.row, iterations=args.iterations,
        population=args.population, n_seeds=args.seeds, scenarios=tuple(args.scenarios or tc.TRAINING_SCENARIOS),
        scored_s=args.scored, sigma0=args.sigma, workers=args.workers, backend=args.backend,
        progress=not args.no_progress, gate_checks=None if args.gate_checks is None else tuple(args.gate_checks),
        repair=None if args.no_repair else "theorems", repair_margin=args.repair_margin,
        confirm_seeds=args.confirm_seeds, confirm_top=args.confirm_top, gate_scenarios=tuple(args.gate_scenarios),
        vehicle=args.vehicle)
    agreement = record["agreement"]
    agree = ("" if agreement is None else f"; {len(agreement['search_seeds'])} searches within "
             f"{100 * agreement['spread']:.1f} % ({'agree' if agreement['agree'] else 'DO NOT agree'} at "
             f"{100 * agreement['tolerance']:g} %)")
    print(f"{record['label']}: best objective {record['objective_cm']:.3f} cm (start {record['start']['from']}: "
          f"{record['start']['objective_cm']:.3f} cm) after {record['budget']['evaluations']} evaluations{agree}; "
          f"wrote {out / tc.preset_name(args.controller, args.row)} in {time.perf_counter() - start:.0f} s")
    return 0


def register(subparsers) -> None:
    """Add ``table``, ``reproduce`` and ``tune`` to the ``pregme`` command."""
    p = subparsers.add_parser("table", help="Table I: setpoint, circle, figure8 x the paper's controllers",
                              description="Fly Table I's trials (resuming stored ones) and write it as "
                                          "Markdown, CSV and JSON beside the paper's numbers.")
    p.add_argument("--trials", type=int, default=10,
                   help="trials per scenario and controller, seeds 0..N-1 (default 10)")
    p.add_argument("--out", type=Path, default=Path("results/table1"), help="output directory")
    p.add_argument("--duration", type=float, default=None,
                   help="override every flight's length, s (default: the scenario's)")
    _add_px4_sitl_options(p)
    _add_sweep_options(p)
    p.set_defaults(handler=_cmd_table)

    p = subparsers.add_parser("reproduce", help="all six experiments, every figure, one HTML report",
                              description="Fly the paper's six experiments (resuming stored trials), draw "
                                          "its kinds of figures and write report.html with the tables.")
    p.add_argument("--trials", type=int, default=None,
                   help="trials per scenario and controller (default 10; 2 with --quick)")
    p.add_argument("--quick", action="store_true", help="few trials, short flights: minutes on 2 cores")
    p.add_argument("--scenarios", nargs="+", default=None, metavar="NAME", help="a subset of the six")
    p.add_argument("--flight-comparison", action="store_true",
                   help="also fly the paper-vs-public-code comparison on both vehicles (section 'Paper vs "
                        "public code'; pregme.experiments.flight_comparison)")
    p.add_argument("--videos", action="store_true",
                   help="also render one flight per scenario to videos/<scenario>.mp4 (MUJOCO_GL=egl or osmesa)")
    p.add_argument("--linked-figures", action="store_true",
                   help="link the figures from report.html instead of embedding them (default: embedded, so "
                        "the file alone can be mailed; the PNGs are in figures/ either way)")
    p.add_argument("--out", type=Path, default=None,
                   help="output directory (default results/reproduce, or results/reproduce-quick)")
    _add_px4_sitl_options(p)
    _add_sweep_options(p)
    p.set_defaults(handler=_cmd_reproduce)

    from pregme.experiments import tune_controller as tc

    p = subparsers.add_parser("tune", help="CMA-ES tuning of one controller on training seeds (the same tuner, "
                                           "objective and budget for every controller)",
                              description="CMA-ES over the controller's parameter space (pregme.controllers.space) "
                                          "in its unit cube, objective: the common trial cost over the paper's six "
                                          "scenarios on training seeds (>= 1000000) only, from the best of the "
                                          "defaults and shipped presets; --row robust: every candidate must pass "
                                          "the discrete-time margins first, every controller alike "
                                          "(pregme.experiments.tune_controller).")
    p.add_argument("--controller", default="pregme", metavar="NAME",
                   help="the controller to tune (default pregme); one with a parameter space")
    p.add_argument("--vehicle", default="paper",
                   help="the tuning vehicle: its flights and its gate (default paper; a shipped name or a vehicle "
                        "file PATH.toml)")
    p.add_argument("--out", type=Path, default=None, help="output directory (default results/tune/NAME)")
    p.add_argument("--iterations", type=int, default=tc.ITERATIONS,
                   help=f"CMA-ES generations (default {tc.ITERATIONS})")
    p.add_argument("--population", type=int, default=tc.POPULATION,
                   help=f"candidates per generation (default {tc.POPULATION})")
    p.add_argument("--seeds", type=int, default=tc.N_SEEDS,
                   help=f"training seeds (1000000..) per candidate and scenario (default {tc.N_SEEDS})")
    p.add_argument("--scenarios", nargs="+", default=None, metavar="NAME",
                   help="training scenarios (default: the paper's six)")
    p.add_argument("--scored", type=float, default=None, metavar="S",
                   help="fly each scenario only S s into its scored window (default: all of it)")
    p.add_argument("--sigma", type=float, default=tc.SIGMA0,
                   help=f"initial CMA-ES step in the unit cube (default {tc.SIGMA0:g})")
    p.add_argument("--search-seed", type=int, nargs="+", default=[0], metavar="N",
                   help="seed of the search; several: independent searches, the row's preset is the best and "
                        "records their agreement (default 0)")
    p.add_argument("--row", choices=tc.ROWS, default="tuned",
                   help="tuned: every candidate flies (only flights count); robust: every candidate must first "
                        "pass the discrete-time margins (6 dB / 30 deg / 10 ms), the same gate for every "
                        "controller (default tuned)")
    p.add_argument("--gate-checks", nargs="+", choices=tc.GATE_CHECKS, default=None,
                   help="the robust row's checks (default: margins); a PreGME-family controller may add "
                        "theorems and feasibility, which no peer has (a one-sided gate, so recorded as such)")
    p.add_argument("--gate-scenarios", nargs="+", default=[], metavar="NAME",
                   help="also the feasibility of these scenarios ('all': the paper's six) with the coupling of "
                        "each candidate's nominal flight (about 1 s a scenario and candidate; default: none)")
    p.add_argument("--confirm-seeds", type=int, default=tc.CONFIRM_SEEDS, metavar="N",
                   help=f"further training seeds the best candidates fly after the search; the result is the best "
                        f"over all its flights (default {tc.CONFIRM_SEEDS}; 0: none)")
    p.add_argument("--confirm-top", type=int, default=tc.CONFIRM_TOP, metavar="K",
                   help=f"how many of the best distinct candidates fly them (default {tc.CONFIRM_TOP})")
    p.add_argument("--repair-margin", type=float, default=tc.REPAIR_MARGIN, metavar="FRAC",
                   help="how far inside each bound of Theorems 1-2 the theorem repair moves a PreGME-family "
                        f"candidate before the gate, a fraction in (0, {tc.REPAIR_MARGIN_MAX:g}] "
                        f"(default {tc.REPAIR_MARGIN:g})")
    p.add_argument("--no-repair", action="store_true",
                   help="judge the PreGME family's candidates as sampled (no theorem repair; with the full "
                        "gate nearly every one is refused)")
    p.add_argument("--backend", choices=("process", "threads", "ray", "serial"), default="process",
                   help="where the flights run (default process; ray needs the ray extra)")
    p.add_argument("--workers", type=int, default=None, help="worker processes")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(handler=_cmd_tune)


def _default_out(args) -> None:
    if getattr(args, "out", 1) is None:
        args.out = Path("results/reproduce-quick" if args.quick else "results/reproduce")

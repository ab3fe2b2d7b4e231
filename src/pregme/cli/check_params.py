"""``pregme check-params``: Theorems 1-2, discrete-time margins and actuator feasibility of a
preset or a TOML config on a vehicle (:func:`pregme.control.certify.certify`)."""

from __future__ import annotations

import argparse

from pregme.control.certify import CHECKS, certify
from pregme.control.conditions import DEFAULT_DELTA_B, DEFAULT_DELTA_F, DEFAULT_INITIAL_ERROR
from pregme.control.config import PRESETS, _scalar, _vec3, get_preset, load_config
from pregme.control.margins import DEFAULT_THRESHOLDS, Timing
from pregme.errors import ConfigError


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "check-params", help="certify a parameter set: Theorems 1-2, loop margins, feasibility (exit 1 if one fails)",
        description="Evaluate (1) conditions (a)-(c) of Theorems 1 and 2 per loop and axis, with the smallest c "
                    "and rho0 that pass; (2) the linearised discrete-time gain, phase and delay margins of every "
                    "loop and axis at the given rates, motor lag and sensor delay (position and attitude ESOs, the "
                    "omega_d path, the ESO input the config chooses); (3) the peak rotor thrust, tilt, torque and "
                    "envelope use a manoeuvre asks for on the vehicle. Exit 1 when one fails, naming loop, axis and "
                    "margin; exit 2 on bad input.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    src = p.add_mutually_exclusive_group()
    src.add_argument("--preset", choices=sorted(PRESETS), default="paper")
    src.add_argument("--config", metavar="FILE.toml", help="a TOML configuration (overrides a preset)")
    p.add_argument("--vehicle", default="paper", help="vehicle (pregme list) or a vehicle file PATH.toml: its mass, inertia, rotors, "
                   "thrust limits and motor lag")
    p.add_argument("--checks", nargs="+", choices=CHECKS, default=list(CHECKS), help="which checks to run")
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
    t = p.add_argument_group("loop timing (margins and feasibility)")
    t.add_argument("--attitude-hz", type=float, default=250.0, help="attitude loop rate, Hz")
    t.add_argument("--position-hz", type=float, default=100.0,
                   help="position loop rate, Hz (<= attitude rate; equal: position loop every tick)")
    t.add_argument("--motor-lag-ms", type=float, default=None,
                   help="the plant's motor time constant, ms (default: the vehicle's)")
    t.add_argument("--delay-ms", type=float, default=0.0, help="sensor delay on every measurement, ms")
    t.add_argument("--min-gain-margin-db", type=float, default=DEFAULT_THRESHOLDS[0])
    t.add_argument("--min-phase-margin-deg", type=float, default=DEFAULT_THRESHOLDS[1])
    t.add_argument("--min-delay-margin-ms", type=float, default=DEFAULT_THRESHOLDS[2] * 1e3)
    m = p.add_argument_group("manoeuvres (feasibility)")
    m.add_argument("--step", nargs=3, type=float, action="append", metavar=("DX", "DY", "DZ"),
                   help="a setpoint step, m NED (repeatable; default: minus --initial-error)")
    m.add_argument("--scenario", action="append", default=[], metavar="NAME",
                   help="a scenario by name (pregme list), its reference and setpoint steps (repeatable); "
                        "'all': the paper's six")
    m.add_argument("--no-coupling", action="store_true",
                   help="judge the scenarios without their coupling on the base (by default it is measured "
                        "in the nominal flight of each scenario: this config, noiseless, about 1 s each)")
    p.set_defaults(handler=_run)


def _vehicle(name: str):
    from pregme.sim.model_builder import load_parameters
    from pregme.sim.rigid_body import vehicle_info

    try:
        load_parameters(name)  # an unknown name or a bad vehicle file fails here, in one line
    except ConfigError as err:
        raise ConfigError(f"--vehicle: {err}") from None
    return vehicle_info(name)


def _run(args) -> int:
    cfg = load_config(args.config) if args.config else get_preset(args.preset)
    vehicle = _vehicle(args.vehicle)
    lag = None if args.motor_lag_ms is None else _scalar("--motor-lag-ms", args.motor_lag_ms, low=0.0, high=1000.0,
                                                         low_inclusive=True) * 1e-3
    timing = Timing(attitude_hz=_scalar("--attitude-hz", args.attitude_hz, low=0.0, high=10000.0),
                    position_hz=_scalar("--position-hz", args.position_hz, low=0.0, high=args.attitude_hz,
                                        high_inclusive=True),
                    delay_s=_scalar("--delay-ms", args.delay_ms, low=0.0, high=500.0, low_inclusive=True) * 1e-3,
                    motor_tau_s=lag)
    thresholds = (_scalar("--min-gain-margin-db", args.min_gain_margin_db, low=0.0, high=40.0, low_inclusive=True),
                  _scalar("--min-phase-margin-deg", args.min_phase_margin_deg, low=0.0, high=180.0,
                          low_inclusive=True),
                  _scalar("--min-delay-margin-ms", args.min_delay_margin_ms, low=0.0, high=100.0,
                          low_inclusive=True) * 1e-3)
    steps = [_vec3("--step", s, low=-100.0, high=100.0) for s in args.step] if args.step else None
    scenarios = []
    if args.scenario and "feasibility" in args.checks:
        from pregme.scenarios import load_scenario, scenario_names
        from pregme.sim.arm_motion import scenario_unfit

        scenarios = [load_scenario(n) for n in scenario_names(args.scenario, "--scenario")]
        unfit = {s.name: scenario_unfit(s, args.vehicle) for s in scenarios}
        for name in (n for n in args.scenario if n != "all"):
            if unfit.get(name):  # named: the vehicle must fly it
                raise ConfigError(f"--scenario {unfit[name]}")
        for why in filter(None, unfit.values()):  # 'all': the ones this vehicle flies
            print(f"not checked: {why}")
        scenarios = [s for s in scenarios if not unfit[s.name]]
    couplings, unflown = None, []
    if scenarios and not args.no_coupling:
        from pregme.sim.coupling import scenario_couplings
        print(f"measuring the coupling of {', '.join(s.name for s in scenarios)} on {args.vehicle} "
              "(nominal flights)...", flush=True)
        couplings, unflown = scenario_couplings(scenarios, args.vehicle, cfg)
    cert = certify(cfg, vehicle, vehicle_name=args.vehicle, timing=timing, steps=steps, scenarios=scenarios,
                   thresholds=thresholds, checks=tuple(args.checks), initial_error=args.initial_error,
                   couplings=couplings,
                   initial_error_rate=args.initial_error_rate,
                   initial_attitude_error=args.initial_attitude_error, delta_f=args.delta_f,
                   delta_b=args.delta_b, t_f=tuple(args.t_f) if args.t_f else (None, None))
    print(cert.table())
    print()
    if cert.ok and not unflown:
        print(f"certified: every check holds ({', '.join(args.checks)})")
        return 0
    for line in cert.failures() + unflown:
        print(line)
    return 1

"""Issue 11's flight criteria: the PreGME presets over the six scenarios, seeds 0..N-1, both vehicles.

    nice -n 15 python benchmarks/certified_presets_flights.py --trials 20 --workers 2 \
        [--controllers pregme pregme-checked] [--vehicles paper q940] [--out results/i11-flights]

Per controller, vehicle and scenario it prints the failed trials (any exit status but OK), the
envelope violations (fraction of samples with some |e_i| >= rho_i, position and attitude, mean
and worst over the trials) and, for setpoint, the steady-state error (the paper's metric, mean
over the trials), and whether ``pregme.control.certify`` certifies the controller's configuration
for that vehicle and scenario (Theorems 1-2, margins, feasibility of the setpoint step and of the
scenario with the coupling of the configuration's nominal flight, as ``pregme check-params
--scenario`` judges it). Trials resume from ``--out``.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from pregme.experiments.sweep import TrialSpec, run_sweep
from pregme.scenarios import PAPER_SCENARIOS

SEP = "@"


def vehicle_trial(spec: TrialSpec):
    """One MuJoCo trial on the vehicle the label names (module level: picklable)."""
    from pregme.sim.runner import run_trial

    vehicle = spec.label.split(SEP, 1)[1]
    return run_trial(spec.scenario, spec.controller, seed=spec.seed, duration_s=spec.duration_s, vehicle=vehicle,
                     controller_options=dict(spec.controller_options) or None)


def certified(controller: str, vehicle: str, scenarios) -> dict[str, bool]:
    """Per scenario: Theorems 1-2, the margins and the step (once), and that scenario's feasibility
    with the coupling of the configuration's nominal flight (False where that flight fails)."""
    from pregme.control import certify
    from pregme.controllers.registry import make_controller
    from pregme.scenarios import load_scenario
    from pregme.sim.coupling import scenario_couplings
    from pregme.sim.rigid_body import vehicle_info

    veh = vehicle_info(vehicle)
    cfg = make_controller(controller, veh).config
    loaded = [load_scenario(s) for s in scenarios]
    couplings, _ = scenario_couplings(loaded, vehicle, cfg)
    cert = certify(cfg, veh, scenarios=[sc for sc in loaded if sc.name in couplings], couplings=couplings)
    common = cert.conditions.ok and cert.margins.ok and cert.feasibility[0].ok   # [0]: the setpoint step
    by_name = {f.manoeuvre.removeprefix("scenario "): f.ok for f in cert.feasibility[1:]}
    return {sc: common and by_name.get(sc, False) for sc in scenarios}


def _pct(values) -> str:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    return f"{100 * np.mean(vals):.2f} / {100 * max(vals):.2f}" if vals else "-"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--controllers", nargs="+", default=["pregme", "pregme-checked"])
    ap.add_argument("--vehicles", nargs="+", default=["paper", "q940"])
    ap.add_argument("--scenarios", nargs="+", default=list(PAPER_SCENARIOS))
    ap.add_argument("--out", default="results/i11-flights")
    args = ap.parse_args()
    specs = [TrialSpec(sc, ctrl, seed, label=f"{ctrl}{SEP}{veh}")
             for veh in args.vehicles for ctrl in args.controllers for sc in args.scenarios
             for seed in range(args.trials)]
    records = run_sweep(specs, args.out, trial_fn=vehicle_trial, workers=args.workers, progress=False)
    print(f"{len(specs)} trials: {', '.join(args.scenarios)} x seeds 0..{args.trials - 1}")
    print(f"{'controller':<14}{'vehicle':<8}{'certified':<10}{'scenario':<10}{'failed':>7}"
          f"{'viol p % mean/max':>20}{'viol q % mean/max':>20}{'steady cm':>11}")
    for veh in args.vehicles:
        for ctrl in args.controllers:
            cert_of = certified(ctrl, veh, args.scenarios)
            for sc in args.scenarios:
                cert = cert_of[sc]
                rs = [r for r in records if r["spec"]["label"] == f"{ctrl}{SEP}{veh}" and r["spec"]["scenario"] == sc]
                failed = [r["spec"]["seed"] for r in rs if r["status"] != "OK"]
                m = [r["metrics"] for r in rs]
                steady = [x.get("steady_mean_err_cm") for x in m if x.get("steady_mean_err_cm") is not None]
                print(f"{ctrl:<14}{veh:<8}{'yes' if cert else 'no':<10}{sc:<10}{len(failed):>7}"
                      f"{_pct([x.get('envelope_violation_frac_p') for x in m]):>20}"
                      f"{_pct([x.get('envelope_violation_frac_q') for x in m]):>20}"
                      f"{(f'{np.mean(steady):.2f}' if steady and sc == 'setpoint' else '-'):>11}"
                      + (f"  failed seeds {failed}" if failed else ""))


if __name__ == "__main__":
    main()

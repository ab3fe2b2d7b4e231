"""What one evaluation of ``pregme tune --controller NAME`` costs, and what it scores at the defaults.

For each tunable controller, flies one evaluation at the start of its search (its defaults): every
training scenario on the first ``--seeds`` training seeds (1 000 000 ..), scored with the tuner's
objective (:func:`pregme.experiments.tune_controller.trial_cost`). Prints per scenario the cost
(cm) and status, the evaluation's objective, its wall time on this machine, and the projected wall
time of the full budget (``iterations x population`` evaluations) with ``--workers`` processes.

Usage::

    python benchmarks/tune_budget.py [--controllers pregme gme-linear px4 indi pregme-flight]
        [--seeds 1] [--scored S] [--workers 2] [--out DIR]
"""

from __future__ import annotations

import argparse
import tempfile
import time

from pregme.controllers.registry import parameter_space
from pregme.experiments import tune_controller as tc
from pregme.experiments.sweep import TrialSpec, run_sweep, training_seeds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", nargs="+", default=["pregme", "gme-linear", "px4", "indi", "pregme-flight"])
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--scored", type=float, default=None, help="s of each scored window flown (default: all)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=None, help="sweep directory (default: a temporary one)")
    args = ap.parse_args()
    out = args.out or tempfile.mkdtemp(prefix="tune-budget-")
    durations = tc._durations(tc.TRAINING_SCENARIOS, args.scored)
    seeds = training_seeds(args.seeds)
    from pregme.sim.plant import Plant

    vehicle = Plant().vehicle_info
    evals = tc.ITERATIONS * tc.POPULATION
    print(f"one evaluation = {len(tc.TRAINING_SCENARIOS)} scenarios x {len(seeds)} training seed(s); "
          f"budget {tc.ITERATIONS} x {tc.POPULATION} = {evals} evaluations of {len(tc.TRAINING_SCENARIOS)} x "
          f"{tc.N_SEEDS} flights; {args.workers} worker(s)")
    for name in args.controllers:
        space = parameter_space(name)
        options = space.options(space.defaults(vehicle))
        specs = [TrialSpec(s, name, seed, label=f"{name}-defaults", duration_s=durations[s], controller_options=options)
                 for s in tc.TRAINING_SCENARIOS for seed in seeds]
        start = time.perf_counter()
        records = run_sweep(specs, out, trial_fn=tc.tuning_trial, workers=args.workers, progress=False)
        wall = time.perf_counter() - start
        costs = [tc.trial_cost(r) for r in records]
        parts = ", ".join(f"{r['spec']['scenario']} {c:.2f}{'' if r['status'] == 'OK' else ' ' + r['status']}"
                          for r, c in zip(records, costs))
        per_flight = wall / len(records)
        full = evals * len(tc.TRAINING_SCENARIOS) * tc.N_SEEDS * per_flight
        print(f"{name:14s} objective {sum(costs) / len(costs):8.2f} cm  ({parts})")
        print(f"{'':14s} wall {wall:5.1f} s for {len(records)} flights -> full budget about {full / 60:.0f} min "
              f"with {args.workers} worker(s)")


if __name__ == "__main__":
    main()

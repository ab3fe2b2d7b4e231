"""Issue 22's flight criterion: every registered controller on the example vehicles, setpoint and circle.

    nice -n 15 python benchmarks/example_vehicles_flights.py [--seeds 5] [--workers 2] \
        [--vehicles examples/vehicles/hexa_arm3.toml examples/vehicles/quad_plus_arm4.toml]

Prints one row per vehicle, controller and scenario: the trials that failed (any exit status but
OK, with their statuses) and the mean position error over the rest (setpoint: the steady window,
as the README's tables; circle: the whole flight). Each controller flies at its defaults. A trial
that raises is reported as an error in its row and never stops the others. The measured table is
in benchmarks/example_vehicles_flights.md.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
from pathlib import Path

import numpy as np

from pregme.controllers.registry import CONTROLLERS
from pregme.sim.runner import run_trial

ROOT = Path(__file__).resolve().parents[1]
VEHICLES = [str(ROOT / "examples" / "vehicles" / f) for f in ("hexa_arm3.toml", "quad_plus_arm4.toml")]
SCENARIOS = ("setpoint", "circle")


def one(job):
    scenario, controller, vehicle, seed = job
    try:
        r = run_trial(scenario, controller, seed=seed, vehicle=vehicle)
    except Exception as exc:  # noqa: BLE001 - reported in the row, the sweep goes on
        return job, f"error: {type(exc).__name__}: {exc}"[:160], None
    key = "steady_mean_err_cm" if scenario == "setpoint" else "mean_err_cm"
    return job, r.status.name, r.metrics.get(key)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 (default 5)")
    ap.add_argument("--workers", type=int, default=2, help="threads (default 2)")
    ap.add_argument("--vehicles", nargs="+", default=VEHICLES, help="vehicle names or files")
    args = ap.parse_args()
    jobs = [(s, c, v, k) for v in args.vehicles for c in CONTROLLERS for s in SCENARIOS for k in range(args.seeds)]
    rows: dict[tuple, list] = {}
    with cf.ThreadPoolExecutor(args.workers) as ex:
        for (s, c, v, _), status, err in ex.map(one, jobs):
            rows.setdefault((Path(v).name, c, s), []).append((status, err))
    print(f"| vehicle | controller | scenario | failed of {args.seeds} | mean error, cm | statuses of the failed |")
    print("|---|---|---|---|---|---|")
    for (v, c, s), rs in rows.items():
        bad = sorted({st for st, _ in rs if st != "OK"})
        errs = [e for st, e in rs if st == "OK" and e is not None]
        mean = f"{np.mean(errs):.2f}" if errs else "n/a"
        print(f"| {v} | {c} | {s} | {sum(st != 'OK' for st, _ in rs)} | {mean} | {'; '.join(bad)} |")
    failed = sum(st != "OK" for rs in rows.values() for st, _ in rs)
    print(f"\n{len(jobs)} trials, {failed} failed or raised")


if __name__ == "__main__":
    main()

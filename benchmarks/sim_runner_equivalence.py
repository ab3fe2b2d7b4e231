"""Full-length flights through both runners (Python and compiled): how far apart is every series?

For each scenario x C++ controller (default: all of them, each scenario's own duration) it flies
``run_trial(..., runner="python")`` and ``runner="compiled"`` with the same seed and prints, per
trial, the status of each, how many series are bit-identical, and the largest difference among the
rest with its series. ``tests/test_sim_compiled.py`` asserts the same on short flights; this is the
whole-flight check (events, payload grasp and release, the cart, 20-30 s of closed loop).

Usage::

    python benchmarks/sim_runner_equivalence.py [--seed 0] [--scenarios ...] [--controllers ...] [--duration S]

Measured (2026-12-17, seed 0, each scenario's own duration, all 6 scenarios x 9 C++ controllers):
every pair ends with the same status (51 OK; cart with baseline-2, px4 and indi DIVERGED in both),
all series bit-identical but the six recorded-only ones from numpy matrix products (tau, delta_w,
ee_vel_rel, ee_acc_rel; T_cmd and tau_cmd for px4, indi, pregme-flight), which differ by at most
2.8e-14; wall time per trial 3-22 s with the Python runner, 0.4-2.2 s compiled (a loaded machine).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from pregme.sim.runner import run_trial

SCENARIOS = ("setpoint", "circle", "figure8", "staff", "mixology", "cart")
CPP_CONTROLLERS = ("pregme", "pregme-checked", "baseline-2", "baseline-3", "gme-linear", "px4", "indi",
                   "pregme-flight", "pregme-flight-latest")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scenarios", nargs="*", default=list(SCENARIOS))
    ap.add_argument("--controllers", nargs="*", default=list(CPP_CONTROLLERS))
    ap.add_argument("--duration", type=float, default=None, help="flight length, s (default: the scenario's)")
    args = ap.parse_args(argv)
    print(f"{'scenario':<9} {'controller':<21} {'python':<8} {'compiled':<8} {'identical':>9} "
          f"{'largest difference (series)':<34} {'wall py/c (s)':>13}")
    worst = 0.0
    for sc in args.scenarios:
        for ctrl in args.controllers:
            t0 = time.perf_counter()
            a = run_trial(sc, ctrl, seed=args.seed, duration_s=args.duration, runner="python")
            t1 = time.perf_counter()
            b = run_trial(sc, ctrl, seed=args.seed, duration_s=args.duration, runner="compiled")
            t2 = time.perf_counter()
            same, diff, where = 0, 0.0, "-"
            for key, x in a.series.items():
                y = b.series[key]
                if x.shape == y.shape and np.array_equal(x, y, equal_nan=True):
                    same += 1
                    continue
                d = float(np.nanmax(np.abs(x - y))) if x.shape == y.shape else float("inf")
                if d > diff:
                    diff, where = d, key
            worst = max(worst, diff)
            print(f"{sc:<9} {ctrl:<21} {a.status.name:<8} {b.status.name:<8} {same:>4}/{len(a.series):<4} "
                  f"{diff:<10.3g} ({where}){'':<{max(0, 21 - len(where))}} {t1 - t0:>6.2f}/{t2 - t1:<6.2f}")
    print(f"# largest difference over all trials: {worst:.3g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

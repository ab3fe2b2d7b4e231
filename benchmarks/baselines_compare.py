"""Position-error metrics of the baselines beside PreGME on the paper's scenarios (Table I layout).

For each scenario and controller, flies ``--seeds`` trials (seeds 0, 1, ...) with
``pregme.sim.runner.run_trial`` and prints the mean ± SD over trials of the per-trial mean, SD and
max of ‖p − p_d‖ (cm, the scenario's metrics window), the steady-state mean, and how many trials
ended with status ok (the statistics are over those; the others are listed). The paper's numbers (``paper/table1.csv`` of the design notes) are not
reproduced here: compare with them in the report, which says which numbers come from where.

Usage::

    python benchmarks/baselines_compare.py [--scenarios setpoint circle figure8]
        [--controllers px4 baseline-2 baseline-3 pregme indi] [--seeds 3] [--duration S]
"""

from __future__ import annotations

import argparse

import numpy as np

from pregme.sim.runner import ExitStatus, run_trial


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="+", default=["setpoint", "circle", "figure8"])
    ap.add_argument("--controllers", nargs="+", default=["px4", "baseline-2", "baseline-3", "pregme", "indi"])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--duration", type=float, default=None, help="seconds (default: the scenario's)")
    args = ap.parse_args()
    print(f"{'scenario':9s} {'controller':12s} {'ok':>5s} {'mean cm':>13s} {'sd cm':>13s} {'max cm':>13s} "
          f"{'steady cm':>13s}")
    for sc in args.scenarios:
        for name in args.controllers:
            rows, ok = [], 0
            for seed in range(args.seeds):
                r = run_trial(sc, name, seed=seed, duration_s=args.duration)
                if r.status is not ExitStatus.OK:  # its metrics cover a partial flight: left out
                    print(f"  ({r.one_line()})")
                    continue
                ok += 1
                m = r.metrics
                rows.append([m["mean_err_cm"], m["sd_err_cm"], m["max_err_cm"], m["steady_mean_err_cm"]])
            a = np.array(rows, dtype=float).reshape(-1, 4)

            def f(j):
                col = a[:, j]
                col = col[np.isfinite(col)]
                return f"{col.mean():6.2f}±{col.std():5.2f}" if col.size else "          n/a"

            print(f"{sc:9s} {name:12s} {ok:>2d}/{args.seeds:<2d} {f(0):>13s} {f(1):>13s} {f(2):>13s} {f(3):>13s}")


if __name__ == "__main__":
    main()

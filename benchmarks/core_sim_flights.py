"""PreGME, its ablations and observer variants flown in the MuJoCo setpoint scenario.

Usage: python benchmarks/core_sim_flights.py [--seeds N] [--scenario setpoint] [--duration S]
Prints one line per controller (and per controller option set): exit statuses over the seeds,
then the mean over seeds of the runner's metrics (window from the setpoint step on): mean and
max position error (cm), steady-state mean (cm), envelope-violation fractions (position,
attitude), observer RMSE against the simulator's ground-truth coupling, and the fraction of
ticks with allocation saturation. Each trial's seed drives its own generators (the runner's).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pregme.control import STATUS_FLAGS
from pregme.sim.runner import run_trial

VARIANTS = [
    ("pregme", {}),
    ("pregme-checked", {}),
    ("baseline-2", {}),
    ("baseline-3", {}),
    ("gme-linear", {}),
    ("pregme", {"omega_d_feedforward": False}),
    ("pregme-checked", {"omega_d_feedforward": False}),
    ("pregme-checked", {"motor_model": True}),
]
SAT = STATUS_FLAGS["thrust_saturated"] | STATUS_FLAGS["torque_saturated"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--scenario", default="setpoint")
    ap.add_argument("--duration", type=float, default=None)
    args = ap.parse_args()
    keys = ["mean_err_cm", "max_err_cm", "steady_mean_err_cm", "envelope_violation_frac_p",
            "envelope_violation_frac_q", "eso_rmse_v", "eso_rmse_w"]
    print(f"{args.scenario}, seeds 0..{args.seeds - 1}; metrics: mean over the seeds that finished OK")
    print(f"{'controller':<14}{'options':<30}{'status':<18}" + "".join(f"{k:>14}" for k in keys) + f"{'sat_frac':>10}{'wall_s':>8}")
    for name, opts in VARIANTS:
        rows, statuses, sats = [], [], []
        t0 = time.perf_counter()
        for seed in range(args.seeds):
            r = run_trial(args.scenario, name, seed=seed, duration_s=args.duration, controller_options=opts)
            statuses.append(r.status.name)
            if r.status.name == "OK":
                rows.append([float(r.metrics[k]) for k in keys])
                t = r.series["t"]
                w = t >= r.metrics["window_s"][0]
                sats.append(float(np.mean((r.series["ctrl_status"][w].astype(int) & SAT) != 0)))
        wall = (time.perf_counter() - t0) / args.seeds
        status = ",".join(f"{s}x{statuses.count(s)}" for s in sorted(set(statuses)))
        vals = np.mean(rows, axis=0) if rows else [np.nan] * len(keys)
        opt = ",".join(f"{k}={v}" for k, v in opts.items()) or "-"
        sat = np.mean(sats) if sats else np.nan
        print(f"{name:<14}{opt:<30}{status:<18}" + "".join(f"{v:>14.4g}" for v in vals) + f"{sat:>10.3f}{wall:>8.1f}")


if __name__ == "__main__":
    main()

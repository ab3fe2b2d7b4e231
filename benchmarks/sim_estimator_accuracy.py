"""Accuracy of the onboard velocity estimate (``SensorData.v_W``) in closed loop.

For each scenario, flies one trial and compares against the true base velocity:

* ``estimator``: the delay-compensated Kalman filter of :mod:`pregme.sim.estimator`;
* ``no delay comp.``: the same filter told the latency is zero (what ignoring it costs);
* ``finite diff.``: the plain alternative, the backward difference of the newest mocap positions
  over one frame (10 ms, over the frames' own time stamps), which is also late by the latency.

Numbers: RMS of the per-axis error over the whole trial after the first second, m/s.

Usage::

    python benchmarks/sim_estimator_accuracy.py [--controller pregme] [--seed 0] [--duration 10]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from pregme.scenarios import load_scenario
from pregme.sim.runner import run_trial


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.nanmean(x * x)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="pregme")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--scenarios", nargs="*", default=["setpoint", "circle", "figure8", "mixology"])
    args = ap.parse_args(argv)

    print(f"# controller {args.controller}, seed {args.seed}, first {args.duration:g} s; RMS velocity error, m/s")
    print(f"{'scenario':<10} {'estimator':>10} {'no delay comp.':>15} {'finite diff.':>13}")
    for name in args.scenarios:
        sc = load_scenario(name)
        duration = min(args.duration, sc.duration_s)
        r = run_trial(sc, args.controller, seed=args.seed, duration_s=duration, record_hz=1000.0)
        r0 = run_trial(sc, args.controller, seed=args.seed, duration_s=duration, record_hz=1000.0,
                       sensors=sc.sensors.replace(estimator_delay_s=0.0))
        s = r.series
        keep = s["t"] > 1.0
        # finite difference of the mocap frames the controller saw, over their own time stamps
        p, stamp = s["p_meas"], s["mocap_stamp"]
        changed = np.flatnonzero(np.diff(stamp) != 0.0) + 1
        fd = np.full_like(p, np.nan)
        for a, b in zip(changed[:-1], changed[1:]):
            fd[b:] = (p[b] - p[a]) / (stamp[b] - stamp[a])
        k0 = r0.series["t"] > 1.0
        print(f"{name:<10} {rms(s['v_est'][keep] - s['v'][keep]):>10.4f} "
              f"{rms(r0.series['v_est'][k0] - r0.series['v'][k0]):>15.4f} {rms(fd[keep] - s['v'][keep]):>13.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Trials per second of a Table I sweep (``pregme table``'s trials): Python runner against compiled
runner, and the ``threads`` backend's scaling from 1 to 2 workers.

Each configuration flies the same specs as ``pregme table --trials N`` (its default rows: the paper's
controllers and the extras that build here), optionally cut to ``--duration`` seconds, into a fresh
directory, and prints trials/s of wall time (the sweep's own clock: set-up, flights and storage).
The Python-runner rows force ``run_trial(..., runner="python")``, the loop as it was before the
compiled one landed; the others use the default (compiled where it can fly).

Usage::

    python benchmarks/sim_sweep_throughput.py [--trials 1] [--duration 6] [--configs python:process:2 ...]

A config is ``RUNNER:BACKEND:WORKERS`` with RUNNER ``python`` or ``auto``.

Measured idle (2026-12-17, 2 cores, nothing else running, one run each): ``--trials 10`` (the 300
trials of ``pregme table --trials 10``): Python runner, 2 processes 0.79 trials/s (379 s); compiled,
2 processes 5.32 trials/s (56 s), 6.7x. ``--trials 1``: compiled, threads 1 worker 2.73 trials/s,
2 workers 4.50 (1.65x).

Measured (2026-12-17, shared 2-core machine, load average 9-15 from other jobs, ``--trials 2``:
60 full-length trials, one run): Python runner, 2 processes 0.18 trials/s; compiled, 2 processes
0.87; compiled, threads 1 worker 1.24, 2 workers 1.04. On this machine the process got 0.35-0.46
CPU-seconds per second whether it ran 1 or 2 threads, so the 1 -> 2 thread scaling could not be
measured here; what bounds it: 88 % of a full-length trial's wall time is inside the GIL-free
compiled loop (0.61 of 0.70 s, circle with pregme), so two threads can give at most
1 / (0.12 + 0.88 / 2) = 1.8x.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path


def python_runner_trial(spec):
    """One trial of the sweep flown by the Python runner (module level: picklable for processes)."""
    from pregme.sim.runner import run_trial

    return run_trial(spec.scenario, spec.controller, seed=spec.seed, duration_s=spec.duration_s,
                     controller_options=dict(spec.controller_options) or None, runner="python")


def main(argv=None) -> int:
    from pregme.cli.experiments import _extras
    from pregme.experiments.reproduce import table

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=1)
    ap.add_argument("--duration", type=float, default=None, help="cut every flight to this many s")
    ap.add_argument("--configs", nargs="*",
                    default=["python:process:2", "auto:process:2", "auto:threads:1", "auto:threads:2"])
    args = ap.parse_args(argv)
    extra = _extras(argparse.Namespace(extra=None, tuned=None))
    rows = []
    for config in args.configs:
        runner, backend, workers = config.split(":")
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            table(Path(tmp), n_trials=args.trials, extra=extra, backend=backend, workers=int(workers),
                  trial_fn=python_runner_trial if runner == "python" else None, progress=False,
                  duration_s=args.duration)
            wall = time.perf_counter() - t0
            n = len(list(Path(tmp).glob("trials/*/*/seed-*/record.json")))
        rows.append((config, n, wall))
        print(f"{config:<20} {n:>4} trials in {wall:7.1f} s: {n / wall:6.2f} trials/s", flush=True)
    labels = [e if isinstance(e, str) else e[0] for e in extra]
    duration = "each scenario's own" if args.duration is None else f"{args.duration:g} s"
    print(f"# pregme table's specs, --trials {args.trials}, flights: {duration}; extras: {', '.join(labels)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Throughput of the Monte Carlo sweep: serial against worker processes (and Ray), same trials.

Each backend flies the same short real trials into its own fresh directory, one backend after the
other in this run; what matters is the speed-up ratio (absolute times on a shared machine are
noisy). The overhead per trial (process start-up, storing series.npz) shows as the gap between
the speed-up and the worker count.

Run:  python benchmarks/experiments_sweep_scaling.py [--trials 4] [--duration 3] [--workers 2] [--ray]
"""

from __future__ import annotations

import argparse
import tempfile
import time

from pregme.experiments.sweep import make_specs, run_sweep


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=4, help="trials (seeds) of circle / pregme")
    ap.add_argument("--duration", type=float, default=3.0, help="simulated seconds per trial")
    ap.add_argument("--workers", type=int, default=2, help="worker processes")
    ap.add_argument("--ray", action="store_true", help="also a local Ray with --workers CPUs")
    args = ap.parse_args()
    specs = make_specs(["circle"], ["pregme"], args.trials, duration_s=args.duration)
    runs = [("serial", {}), ("process", {"workers": args.workers})]
    if args.ray:
        runs.append(("ray", {}))
    times = {}
    for backend, kw in runs:
        if backend == "ray":
            import ray

            ray.init(num_cpus=args.workers, include_dashboard=False, log_to_driver=False)
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            records = run_sweep(specs, out, backend=backend, progress=False, **kw)
            times[backend] = time.perf_counter() - start
        sim = sum(r["sim_time_s"] or 0.0 for r in records)
        print(f"{backend:8s} {len(records)} trials, {sim:.1f} s simulated in {times[backend]:.2f} s wall "
              f"({sim / times[backend]:.2f}x real time)")
    for backend in times:
        if backend != "serial":
            print(f"speed-up {backend} / serial: {times['serial'] / times[backend]:.2f} "
                  f"with {args.workers} workers")


if __name__ == "__main__":
    main()

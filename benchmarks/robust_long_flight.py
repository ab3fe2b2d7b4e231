"""Long flight: 10 simulated minutes of hover with the arm swinging fast, per controller.

Prints, per controller: the wall time; the process's resident memory (RSS, from /proc) sampled
every ``--sample-s`` seconds of wall time by a side thread while the trial runs, and its growth from
the first sample after 10 % of the run to the end; Python heap (tracemalloc, with ``--tracemalloc``:
slower); and the observers' drift: per minute, the mean and RMS of (Δ̂ − Δ) against the simulator's
ground-truth coupling, for the position (m/s²) and the attitude (rad/s²) ESOs, and the mean position
error (cm). "No drift" means these stay level from minute 1 to minute 10.

Run::

    python benchmarks/robust_long_flight.py [--minutes 10] [--controllers pregme pregme-checked] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import threading
import time
import tracemalloc

import numpy as np

from pregme.scenarios import parse_scenario
from pregme.sim.runner import run_trial


def rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


class Sampler(threading.Thread):
    """Samples (wall s, RSS MB, traced Python heap MB or NaN) every ``period_s`` until stopped."""

    def __init__(self, period_s: float):
        super().__init__(daemon=True)
        self.period_s = period_s
        self.samples: list[tuple[float, float, float]] = []
        self._halt = threading.Event()
        self._t0 = time.perf_counter()

    def run(self) -> None:
        while not self._halt.is_set():
            heap = tracemalloc.get_traced_memory()[0] / 2**20 if tracemalloc.is_tracing() else float("nan")
            self.samples.append((time.perf_counter() - self._t0, rss_mb(), heap))
            self._halt.wait(self.period_s)

    def stop(self) -> None:
        self._halt.set()
        self.join()


def scenario(minutes: float):
    duration = 60.0 * minutes
    return parse_scenario({
        "name": "long_hover_swing", "description": "hover while the arm swings fast",
        "duration_s": duration, "start_p_W": [0.0, 0.0, -2.5],
        "segments": [{"kind": "hold", "duration_s": duration}],
        "arm": [{"t_s": 0.0, "profile": "fast_swing"}],
        "limits": {"flyaway_err_m": 3.0}})


def per_minute(series: dict, minutes: float) -> list[dict]:
    """Per-minute observer error statistics and mean position error."""
    t = series["t"]
    out = []
    for m in range(int(minutes)):
        w = (t >= 60.0 * m + (5.0 if m == 0 else 0.0)) & (t < 60.0 * (m + 1))  # skip the first 5 s
        ev = series["delta_hat_v"][w] - series["delta_v"][w]
        ew = series["delta_hat_w"][w] - series["delta_w"][w]
        out.append({"minute": m + 1,
                    "eso_v_mean": np.nanmean(ev, axis=0), "eso_v_rms": float(np.sqrt(np.nanmean(ev**2))),
                    "eso_w_mean": np.nanmean(ew, axis=0), "eso_w_rms": float(np.sqrt(np.nanmean(ew**2))),
                    "err_cm": float(100 * np.linalg.norm(series["err"][w], axis=1).mean())})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--controllers", nargs="+", default=["pregme", "pregme-checked"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sample-s", type=float, default=1.0, help="memory sampling period, s of wall time")
    ap.add_argument("--tracemalloc", action="store_true", help="also trace the Python heap (slower)")
    args = ap.parse_args()
    sc = scenario(args.minutes)
    if args.tracemalloc:
        tracemalloc.start()
    print(f"{args.minutes:g} simulated minutes, hover + fast arm swing, seed {args.seed}")
    for name in args.controllers:
        sampler = Sampler(args.sample_s)
        sampler.start()
        t0 = time.perf_counter()
        r = run_trial(sc, name, seed=args.seed)
        wall = time.perf_counter() - t0
        sampler.stop()
        s = np.array(sampler.samples)
        k0 = int(np.searchsorted(s[:, 0], 0.1 * wall))
        print(f"\n== {name}: {r.status.name} {r.message} after {r.sim_time_s:.0f} s simulated, wall {wall:.1f} s "
              f"({r.sim_time_s / wall:.1f}x real time)")
        print(f"   RSS: {s[k0, 1]:.1f} MB at 10 % of the run, {s[-1, 1]:.1f} MB at the end "
              f"(growth {s[-1, 1] - s[k0, 1]:+.2f} MB; min {s[k0:, 1].min():.1f}, max {s[k0:, 1].max():.1f}; "
              f"{len(s)} samples)")
        if args.tracemalloc:
            print(f"   Python heap (tracemalloc): {s[k0, 2]:.2f} MB -> {s[-1, 2]:.2f} MB "
                  f"(growth {s[-1, 2] - s[k0, 2]:+.3f} MB)")
        print("   minute | ESO_v mean (m/s²) xyz      | ESO_v rms | ESO_w mean (rad/s²) xyz    | ESO_w rms | err (cm)")
        rows = per_minute(r.series, r.sim_time_s / 60.0)
        for row in rows:
            mv, mw = row["eso_v_mean"], row["eso_w_mean"]
            print(f"   {row['minute']:6d} | {mv[0]:+7.3f} {mv[1]:+7.3f} {mv[2]:+7.3f} | {row['eso_v_rms']:9.3f} | "
                  f"{mw[0]:+7.3f} {mw[1]:+7.3f} {mw[2]:+7.3f} | {row['eso_w_rms']:9.3f} | {row['err_cm']:8.2f}")
        if len(rows) >= 2:
            first, last = rows[0], rows[-1]
            print(f"   drift minute 1 -> {last['minute']}: ESO_v mean {np.abs(last['eso_v_mean'] - first['eso_v_mean']).max():.4f} "
                  f"m/s², ESO_w mean {np.abs(last['eso_w_mean'] - first['eso_w_mean']).max():.4f} rad/s², "
                  f"error {last['err_cm'] - first['err_cm']:+.3f} cm")


if __name__ == "__main__":
    main()

"""Synthetic trial results: the shape of a real flight without the simulator.

For testing the sweep machinery, the figures and the report quickly and deterministically
(and for checking a Ray cluster end to end). Nothing here flies: the series are made up from
smooth curves plus noise, and every number they produce is meaningless as a result. Real
trials come from :func:`pregme.experiments.sweep.run_real_trial`.
"""

from __future__ import annotations

import json
import os
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pregme.metrics import compute_metrics
from pregme.experiments.sweep import TrialSpec

#: Error scale per label (m): made-up values that keep the controllers apart in plots.
_SCALE_M = {"px4": 0.06, "baseline-2": 0.05, "baseline-3": 0.03, "pregme": 0.025}
_RATE_HZ = 100.0


@dataclass
class SyntheticResult:
    """Quacks like :class:`pregme.sim.runner.TrialResult` (status, message, series, metrics, save)."""

    scenario: str
    controller: str
    seed: int
    status: str
    message: str
    sim_time_s: float
    wall_time_s: float
    series: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)

    def summary(self) -> dict:
        return {"scenario": self.scenario, "controller": self.controller, "seed": self.seed,
                "status": self.status, "message": self.message, "sim_time_s": self.sim_time_s,
                "metrics": self.metrics, "synthetic": True}

    def save(self, out_dir: str | os.PathLike) -> None:
        out_dir = Path(out_dir)
        np.savez_compressed(out_dir / "series.npz", **self.series)
        (out_dir / "summary.json").write_text(json.dumps(self.summary(), indent=1))


def synthetic_series(label: str, seed: int, duration_s: float = 4.0) -> dict[str, np.ndarray]:
    """Made-up series with the runner's names and shapes (see docs/architecture.md)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration_s, 1.0 / _RATE_HZ)
    n = t.size
    scale = _SCALE_M.get(label, 0.04)
    p_d = np.stack([1.5 * np.cos(2 * np.pi * t / 16), 1.5 * np.sin(2 * np.pi * t / 16),
                    np.full(n, -1.5)], axis=1)
    decay = np.exp(-t)[:, None]
    err = (0.5 * decay * np.array([1.0, -1.0, 0.5])
           + scale * np.sin(2 * np.pi * 1.2 * t[:, None] + rng.uniform(0, 2 * np.pi, 3))
           + 0.2 * scale * rng.standard_normal((n, 3)))
    rho = (3.0 - 0.05) * decay * np.ones(3) + 0.05
    swing = np.sin(2 * np.pi * 1.0 * t[:, None] + np.arange(6) * 0.5) * 0.8
    delta_v = 0.8 * np.sin(2 * np.pi * 1.0 * t[:, None] + np.array([0.0, 1.0, 2.0]))
    delta_w = 3.0 * np.sin(2 * np.pi * 1.0 * t[:, None] + np.array([0.5, 1.5, 2.5]))
    lag = 5  # samples: the estimate trails the truth
    q = np.zeros((n, 4))
    q[:, 0] = 1.0
    return {
        "t": t, "p": p_d + err, "v": np.gradient(p_d + err, t, axis=0), "q": q,
        "omega": 0.1 * rng.standard_normal((n, 3)), "p_d": p_d, "err": err, "rho_p": rho,
        "beta_p": 0.5 * decay * np.array([1.0, -1.0, 0.5]) * np.ones((n, 3)),
        "T": np.full(n, 75.7), "tau": 0.1 * rng.standard_normal((n, 3)),
        "rotor_thrust": np.full((n, 4), 18.9), "joint_pos": np.roll(swing, lag, axis=0),
        "joint_ref": swing, "ee_vel_rel": 0.5 * rng.standard_normal((n, 3)),
        "ee_acc_rel": 2.0 * rng.standard_normal((n, 3)),
        "delta_v": delta_v, "delta_w": delta_w,
        "delta_hat_v": np.roll(delta_v, lag, axis=0), "delta_hat_w": np.roll(delta_w, lag, axis=0),
    }


def synthetic_trial(spec: TrialSpec) -> SyntheticResult:
    """A made-up trial for ``spec``; options in ``spec.controller_options`` steer it.

    Options
    -------
    sleep_s : float
        Wall time to spend, s (to test progress bars and interrupted sweeps).
    ledger_dir : str
        Directory where every execution leaves one marker file (to count executions).
    fail : {"raise", "diverge", "die"}
        Raise an exception, end with status ``DIVERGED`` (a tilt past the limit), or kill its own
        process (as a segfault would); odd seeds only.
    offset_m : float
        A constant error added on every axis (0.1: the flight never enters the 5 cm band, never settles).
    """
    opts = spec.controller_options
    start = time.perf_counter()
    if opts.get("ledger_dir"):
        marker = Path(opts["ledger_dir"]) / f"{spec.key.replace('/', '__')}.{os.getpid()}.{time.time_ns()}"
        marker.write_text("ran\n")
    if opts.get("sleep_s"):
        time.sleep(float(opts["sleep_s"]))
    if opts.get("fail") == "die" and spec.seed % 2 == 1:
        os.kill(os.getpid(), signal.SIGKILL)
    if opts.get("fail") == "raise" and spec.seed % 2 == 1:
        raise RuntimeError(f"synthetic failure of {spec.key}")
    duration = spec.duration_s or 4.0
    status, message = "OK", ""
    if opts.get("fail") == "diverge" and spec.seed % 2 == 1:
        duration, status, message = duration / 2, "DIVERGED", f"tilt beyond 80 deg at t={duration / 2:.3f} s"
    series = synthetic_series(spec.label, spec.seed, duration)
    if opts.get("offset_m"):
        series["err"] = series["err"] + float(opts["offset_m"])
    return SyntheticResult(spec.scenario_name, spec.label, spec.seed, status, message,
                           float(series["t"][-1]), time.perf_counter() - start, series,
                           compute_metrics(series, settled_from_s=settled_from(spec.scenario)))


def settled_from(scenario: str) -> float | None:
    """The scenario's settled window start (None for a name that is not a shipped scenario)."""
    from pregme.errors import ConfigError
    from pregme.scenarios import load_scenario

    try:
        return load_scenario(scenario).settled_from_s
    except (ConfigError, FileNotFoundError, OSError):
        return None

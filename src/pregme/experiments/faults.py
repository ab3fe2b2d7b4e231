"""``pregme faults``: every controller under each fault kind, as a table.

Each (fault kind, controller, seed) is one trial of a base scenario (default ``setpoint``, 20 s)
with that single fault added at ``t_s`` (default 10 s, after the setpoint step has settled) with
the kind's default duration and magnitude (:mod:`pregme.scenarios.faults`). A row ``none`` flies the
base scenario without a fault, for comparison. Per trial:

* ``status``: how the trial ended (:class:`pregme.sim.runner.ExitStatus`);
* ``max_err_cm``: the largest ‖p − p_d‖ from the fault's start to the trial's end, cm;
* ``recovery_s``: the time from the fault's end (:attr:`Fault.end_s`) until the first instant
  from which ``|e_i| < ρ∞_i`` on every axis holds to the end of the trial (ρ∞ = the scenario's
  ``steady_band_m``, the paper's position ρ∞ of 0.05 m); None if that never happens (or the trial
  stopped early); 0 if the error never left the band;
* ``flagged``: whether the controller's status word showed ``position_stale`` or
  ``attitude_stale`` at some sample (bits 1 << 10 and 1 << 11: the PreGME family, and ``px4``,
  ``indi`` and ``pregme-flight``, which report a stale motion capture and an invalid IMU at the
  same bit positions; a peer that reports neither is never flagged).

Rows aggregate the seeds: status counts, mean and largest max error, mean recovery time over the
trials that recovered, and how many recovered.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from pregme.errors import ConfigError
from pregme.scenarios.faults import FAULT_KINDS, Fault, make_fault

STALE_BITS = (1 << 10) | (1 << 11)  # kPositionStale | kAttitudeStale (controller.hpp); the baselines' too
DEFAULT_CONTROLLERS = ("pregme", "pregme-checked", "baseline-2", "baseline-3", "gme-linear", "pregme-flight",
                       "px4", "indi")


def recovery_time(t: np.ndarray, err: np.ndarray, t_end_fault: float, band_m) -> float | None:
    """Seconds from ``t_end_fault`` until ``|err_i| < band_m`` holds on every axis to the end.

    Parameters
    ----------
    t : (N,) s
    err : (N, 3) m
    t_end_fault : float, s
    band_m : float or (3,), m

    Returns
    -------
    float or None
        0 if the error is inside the band from ``t_end_fault`` on; None if it is outside at the
        last sample (or there is no sample after ``t_end_fault``).
    """
    after = t >= t_end_fault - 1e-9
    if not after.any():
        return None
    inside = np.all(np.abs(err[after]) < np.asarray(band_m, dtype=float), axis=1)
    if not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    if outside.size == 0:
        return 0.0
    return float(t[after][outside[-1] + 1] - t_end_fault)


def score_trial(result, fault: Fault | None, fault_start_s: float, band_m: float) -> dict:
    """The per-trial numbers of the table (see the module docstring)."""
    s = result.series
    t, err = s["t"], s["err"]
    start = fault.t_s if fault is not None else fault_start_s
    end = fault.end_s if fault is not None else fault_start_s
    after = t >= start - 1e-9
    max_err = float(np.max(np.linalg.norm(err[after], axis=1))) * 100.0 if after.any() else None
    rec = recovery_time(t, err, end, band_m) if result.status.name == "OK" else None
    st = s.get("ctrl_status")
    flagged = bool(st is not None and np.any(np.nan_to_num(st).astype(np.int64) & STALE_BITS))
    cmd = s.get("rotor_cmd")
    finite_cmd = bool(cmd is None or np.all(np.isfinite(cmd[1:])))
    return {"fault": "none" if fault is None else fault.kind, "spec": "" if fault is None else fault.spec(),
            "controller": result.controller, "seed": int(result.seed), "status": result.status.name,
            "message": result.message, "max_err_cm": max_err, "recovery_s": rec, "flagged": flagged,
            "finite_command": finite_cmd, "sim_time_s": float(result.sim_time_s)}


def _one(job) -> dict:
    from pregme.sim.runner import run_trial

    scenario, fault, controller, seed, duration, t_s, band, vehicle = job
    sc = scenario if fault is None else dataclasses.replace(scenario, faults=tuple(scenario.faults) + (fault,))
    r = run_trial(sc, controller, seed=seed, duration_s=duration, vehicle=vehicle)
    return score_trial(r, fault, t_s, band)


def run_faults(scenario: str = "setpoint", *, controllers=DEFAULT_CONTROLLERS, kinds=tuple(FAULT_KINDS),
               n_trials: int = 3, t_s: float = 10.0, duration_s: float | None = 20.0, workers: int = 1,
               include_none: bool = True, progress=None, plant: str | None = None,
               vehicle: str = "paper") -> list[dict]:
    """Fly every (kind, controller, seed) and return the per-trial records (:func:`score_trial`).

    Seeds are 0..n_trials-1, the same for every controller and kind. ``plant``: the plant profile
    (None: the scenario's; :mod:`pregme.scenarios.plant_effects`); ``vehicle``: a shipped name or a
    vehicle file.
    """
    from pregme.scenarios import load_scenario
    from pregme.scenarios.plant_effects import load_plant

    sc = load_scenario(scenario)
    if plant is not None:
        load_plant(plant)  # a bad profile fails here, before any trial
        sc = dataclasses.replace(sc, plant=str(plant))
    duration = sc.duration_s if duration_s is None else duration_s
    if not 0.0 <= t_s < duration:
        raise ConfigError(f"--at={t_s!r} must be in [0, duration={duration:g}) s")
    faults: list[Fault | None] = [None] if include_none else []
    faults += [make_fault(f"--kinds {k}", k, t_s, trial_duration_s=duration) for k in kinds]
    jobs = [(sc, f, c, seed, duration, t_s, sc.steady_band_m, vehicle) for f in faults for c in controllers
            for seed in range(n_trials)]
    out = []
    if workers <= 1:
        for i, job in enumerate(jobs):
            out.append(_one(job))
            if progress:
                progress(i + 1, len(jobs), out[-1])
    else:
        import concurrent.futures as cf

        with cf.ProcessPoolExecutor(max_workers=workers) as pool:
            for i, rec in enumerate(pool.map(_one, jobs)):
                out.append(rec)
                if progress:
                    progress(i + 1, len(jobs), rec)
    return out


def aggregate(records: list[dict]) -> list[dict]:
    """One row per (fault, controller), in the order first seen."""
    rows: dict[tuple[str, str], list[dict]] = {}
    for r in records:
        rows.setdefault((r["fault"], r["controller"]), []).append(r)
    out = []
    for (fault, ctrl), rs in rows.items():
        statuses: dict[str, int] = {}
        for r in rs:
            statuses[r["status"]] = statuses.get(r["status"], 0) + 1
        errs = [r["max_err_cm"] for r in rs if r["max_err_cm"] is not None]
        recs = [r["recovery_s"] for r in rs if r["recovery_s"] is not None]
        out.append({
            "fault": fault, "controller": ctrl, "trials": len(rs),
            "status": ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())),
            "max_err_cm_mean": float(np.mean(errs)) if errs else None,
            "max_err_cm_max": float(np.max(errs)) if errs else None,
            "recovery_s_mean": float(np.mean(recs)) if recs else None,
            "recovered": f"{len(recs)}/{len(rs)}",
            "flagged": f"{sum(r['flagged'] for r in rs)}/{len(rs)}",
            "finite_command": all(r["finite_command"] for r in rs),
        })
    return out


def table_markdown(rows: list[dict]) -> str:
    """The aggregated rows as a Markdown table."""
    def f(v, fmt="{:.1f}"):
        return "n/a" if v is None else fmt.format(v)

    lines = ["| fault | controller | trials | status | max err mean (cm) | max err max (cm) | "
             "recovery mean (s) | recovered | stale flag |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['fault']} | {r['controller']} | {r['trials']} | {r['status']} | "
                     f"{f(r['max_err_cm_mean'])} | {f(r['max_err_cm_max'])} | {f(r['recovery_s_mean'], '{:.2f}')} | "
                     f"{r['recovered']} | {r['flagged']} |")
    return "\n".join(lines)


def save(out_dir: str | Path, records: list[dict], rows: list[dict], meta: dict) -> Path:
    """Write ``faults.md``, ``faults.csv`` (rows), ``trials.json`` (per trial, with ``meta``)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "faults.md").write_text(table_markdown(rows) + "\n")
    with open(out / "faults.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]) if rows else ["fault"])
        w.writeheader()
        w.writerows(rows)

    def clean(v):
        return None if isinstance(v, float) and not math.isfinite(v) else v
    (out / "trials.json").write_text(json.dumps({"meta": meta, "trials": [{k: clean(v) for k, v in r.items()}
                                                                            for r in records]}, indent=1) + "\n")
    return out / "faults.md"

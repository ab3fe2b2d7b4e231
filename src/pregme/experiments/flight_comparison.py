"""The two readings of PreGME side by side: the paper's equations and the public flight code.

Runs (through :func:`pregme.experiments.sweep.run_sweep`) the controllers :data:`COMPARISON_CONTROLLERS`
on every scenario, on the paper's vehicle and on ``q940`` (the public code's Gazebo vehicle), and one
ablation of ``pregme-flight`` (the v1.13 port's reading) per difference from the paper that can be
switched (:data:`DIFFERENCES`). Trials are stored per vehicle under ``<out>/<vehicle>/trials/...``.

* :func:`comparison_rows` — Table I-style rows (``pregme.experiments.table.build_table1``) per
  vehicle, for all controllers and scenarios present.
* :func:`paper_vs_code_markdown` — the report section "Paper vs public code": every difference,
  the paper's and the code's version, its ablation row's measured effect, and which reading
  reproduces the paper's Table I ordering (PreGME below Baseline I = PX4 on setpoint, circle and
  figure-eight; the paper's ratios are 0.42, 0.45, 0.46).

Effect of an ablation: per vehicle, the geometric mean over the scenarios where both flew of
(ablation's compared error) / (pregme-flight's), and how many of its trials failed. The compared
error is Table I's (steady-state mean for setpoint, mean otherwise).

CLI: ``pregme compare-flight --out DIR [--trials N] [--ablation-trials N] [--workers N]``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pregme.errors import ConfigError

COMPARISON_CONTROLLERS = ("pregme", "pregme-flight", "pregme-flight-latest", "pregme-checked", "px4")
VEHICLES = ("paper", "q940")
#: The readings whose Table I ordering against px4 is checked.
READINGS = ("pregme", "pregme-flight", "pregme-flight-latest", "pregme-checked")
ABLATION_BASE = "pregme-flight"
_PAPER_RATIO = {"setpoint": 2.35 / 5.54, "circle": 2.78 / 6.13, "figure8": 4.04 / 8.86}


@dataclass(frozen=True)
class Difference:
    """One way the public flight code differs from the paper (reference §3).

    ``ablation`` holds the ``pregme-flight`` options of its ablation row (None: not switchable in
    this implementation; ``note`` says why and what is known of its effect).
    """

    key: str
    topic: str
    paper: str
    code: str
    ablation: dict | None = None
    ablation_means: str = ""
    note: str = ""
    options: dict = field(default_factory=dict)


DIFFERENCES: tuple[Difference, ...] = (
    Difference("no-eso", "Observers' contribution",
               "ESO estimates compensate the coupling", "same structure, gains 0.01-0.5 (bandwidth 0.015-0.9 s⁻¹)",
               {"eso_compensation": False}, "estimates kept out of both laws"),
    Difference("paper-bandwidth", "Observer gains",
               "α_v/ε_v = 0.2, α_ω/ε_ω = 4 with w = 0.5, d = 5 (small-error bandwidth 0.067 / 1.33 s⁻¹)",
               "L2 = 0.008-0.01, L_ω = 0.2-0.5, ε = 1, c1 = 0.3, c2 = 0.5 (0.015-0.018 / 0.36-0.9 s⁻¹)",
               {"L2": [0.037, 0.037, 0.037], "L_w": [0.73, 0.73, 0.73]},
               "stage-2 and rate-ESO gains raised to the paper's small-error bandwidth"),
    Difference("fast-observers", "Observer bandwidth (beyond both)",
               "(the tuned preset, certified by the extended checker)", "as above",
               {"L1": [2.0, 2.0, 2.0], "L2": [2.0, 2.0, 2.0], "L_w": [5.0, 5.0, 5.0]},
               "all observer gains ×200 / ×25 (stage 1 then tracks the velocity)"),
    Difference("paper-gain-shape", "Gain function shape",
               "w = 0.5, d = 5", "c1 = 0.3, c2 = 0.5, error clamped at ±20",
               {"c1": 0.5, "c2": 5.0}, "c1, c2 set to the paper's w, d"),
    Difference("no-height-gate", "Observer height gate (v1.13 port)",
               "observers always on", "observers only above 1 m (p_z < −1 m)",
               {"eso_height_gate": False}, "gate removed (as the latest module did)"),
    Difference("preset-w1", "Preset start weight",
               "β(0) = ξ̃(0)", "β(0) = 0.1·ξ̃(0)",
               {"w_p": 1.0, "w_q": 1.0}, "w = 1 (c still abs(b)/2 + eps, abs(b)/0.1 + eps)"),
    Difference("preset-off", "Preset trajectory weight k",
               "k = 1 (β always used)", "k = 1 in the v1.13 port, k = 0 (off) in the latest module",
               {"k_p": 0.0, "k_q": 0.0}, "k = 0, as the latest module"),
    Difference("injection", "Protected injection",
               "Δ̂ injected as is", "clamp ±1.5/2 m/s², 1.5 Hz low-pass, 0.03 m/s² dead zone (latest)",
               {"injection_protection": True}, "the latest module's protection on"),
    Difference("com-ff", "Centre-of-mass feedforwards",
               "none (the coupling is left to the ESOs)", "Δv_c, Δω_c from the joint angles (latest)",
               {"com_feedforward": True}, "the latest module's CoM terms on"),
    Difference("accel-ff", "Trajectory acceleration feedforward",
               "T_vec includes −p_d''", "a_d not used",
               {"accel_feedforward": True}, "a_cmd += a_d"),
    Difference("paper-gains", "Loop gains",
               "K_p = Λ_p = 3; K_q = (12, 12, 10), Λ_q = (14, 14, 10)",
               "K_p = (3, 3, 6), Λ_p = (2, 2, 3); K_q = (18, 18, 14), Λ_q = (23, 23, 20) (v1.13 port)",
               {"K_p": [3.0, 3.0, 3.0], "Lambda_p": [3.0, 3.0, 3.0], "K_q": [12.0, 12.0, 10.0],
                "Lambda_q": [14.0, 14.0, 10.0]}, "the paper's gains"),
    Difference("vehicle-inertia", "Inertia in the attitude law",
               "the base's inertia I", "a static parameter (0.21, 0.21, 0.40) kg·m²",
               {"inertia": "vehicle"}, "the vehicle's base inertia"),
    Difference("fixed-hover", "Thrust magnitude",
               "T = ‖T_vec‖ with the mass m_B + m_R", "PX4 hover-thrust mapping (h from an estimator), tilt ≤ 45°",
               {"hover_thrust": "preset"}, "h fixed at the preset's THR_HOVER 0.65 (no estimator)"),
    Difference("one-step-delay", "Estimate timing",
               "Δ̂ of the current instant", "Δ̂ of the previous cycle (observer updated after the law)",
               None, note="not switchable here; at the code's observer bandwidths (< 1 s⁻¹) one 4-10 ms "
                          "cycle of delay changes Δ̂ by < 1 %"),
    Difference("tau-coe-vehicle", "Torque output",
               "τ allocated to the rotors", "τ / TAU_COE clipped to ±1, then PX4's mixer (airmode off); "
               "TAU_COE 38 (v1.13), 45 (latest) N·m, while a unit command gives 37.2 N·m on the paper's "
               "vehicle and 28.1 N·m on q940 (about hover, through its ESC curve)",
               {"tau_coe": "vehicle"}, "TAU_COE = the vehicle's unit torque (τ reaches the rotors unscaled)"),
)


def ablation_label(d: Difference) -> str:
    return f"{ABLATION_BASE}~{d.key}"


def claim_plant(out_dir: str | Path, plant: str) -> None:
    """As :func:`claim_vehicle`, for the plant profile (file ``plant.txt``; none: ``ideal``)."""
    out = Path(out_dir)
    marker = out / "plant.txt"
    stored = marker.read_text().strip() if marker.is_file() else ("ideal" if (out / "trials").is_dir() else None)
    if stored is not None and stored != plant:
        raise ConfigError(f"output directory {str(out)!r} holds trials flown on plant {stored!r}, not "
                          f"{plant!r}; use another output directory")
    if stored is None or not marker.is_file():
        out.mkdir(parents=True, exist_ok=True)
        marker.write_text(plant + "\n")


def claim_vehicle(out_dir: str | Path, vehicle: str) -> None:
    """Mark ``out_dir`` as holding trials of ``vehicle`` (file ``vehicle.txt``), or refuse.

    A sweep resumes stored trials by scenario, label and seed, not by vehicle: this keeps one output
    directory to one vehicle. A directory with trials but no mark holds the paper vehicle's.

    Raises
    ------
    ConfigError
        If ``out_dir`` already holds trials flown on another vehicle.
    """
    out = Path(out_dir)
    marker = out / "vehicle.txt"
    stored = marker.read_text().strip() if marker.is_file() else ("paper" if (out / "trials").is_dir() else None)
    if stored is not None and stored != vehicle:
        raise ConfigError(f"output directory {str(out)!r} holds trials flown on vehicle {stored!r}, not "
                          f"{vehicle!r}; use another output directory")
    if stored is None or not marker.is_file():
        out.mkdir(parents=True, exist_ok=True)
        marker.write_text(vehicle + "\n")


def trial_on_vehicle(vehicle: str, spec, plant: str | None = None):
    """A sweep trial function flying ``spec`` on ``vehicle`` (module level: picklable for processes),
    on the plant profile ``plant`` (None: the scenario's; :mod:`pregme.scenarios.plant_effects`)."""
    from pregme.sim.runner import run_trial

    return run_trial(spec.scenario, spec.controller, seed=spec.seed, duration_s=spec.duration_s,
                     vehicle=vehicle, controller_options=dict(spec.controller_options) or None,
                     plant_profile=plant)


def comparison_specs(n_trials: int, ablation_trials: int, *, scenarios: Sequence[str] | None = None,
                     duration_s: float | None = None) -> list:
    """Trials of the comparison (every controller) and of the ablations, for one vehicle."""
    from pregme.experiments.sweep import make_specs
    from pregme.scenarios import PAPER_SCENARIOS

    scen = list(scenarios) if scenarios else list(PAPER_SCENARIOS)
    specs = make_specs(scen, COMPARISON_CONTROLLERS, n_trials, duration_s=duration_s)
    if ablation_trials:
        abl = [(ablation_label(d), ABLATION_BASE, d.ablation) for d in DIFFERENCES if d.ablation is not None]
        specs += make_specs(scen, abl, ablation_trials, duration_s=duration_s)
    return specs


def run_comparison(out_dir: str | Path, *, n_trials: int = 3, ablation_trials: int = 2,
                   vehicles: Sequence[str] = VEHICLES, scenarios: Sequence[str] | None = None,
                   duration_s: float | None = None, workers: int | None = None,
                   progress: bool = True) -> dict[str, list[dict]]:
    """Fly (or resume) the comparison; returns the stored records per vehicle."""
    from pregme.experiments.sweep import run_sweep

    for name, n in (("n_trials", n_trials), ("ablation_trials", ablation_trials)):
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise ConfigError(f"{name}={n!r} must be an integer >= 0")
    out = {}
    for v in vehicles:
        specs = comparison_specs(n_trials, ablation_trials, scenarios=scenarios, duration_s=duration_s)
        claim_vehicle(Path(out_dir) / v.replace(":", "_"), v)
        out[v] = run_sweep(specs, Path(out_dir) / v.replace(":", "_"),
                           trial_fn=functools.partial(trial_on_vehicle, v), workers=workers,
                           progress=progress, desc=f"compare-flight {v}")
    return out


def load_comparison(out_dir: str | Path, vehicles: Sequence[str] = VEHICLES) -> dict[str, list[dict]]:
    from pregme.experiments.sweep import load_sweep

    return {v: load_sweep(Path(out_dir) / v.replace(":", "_")) for v in vehicles
            if (Path(out_dir) / v.replace(":", "_")).is_dir()}


def comparison_rows(records_by_vehicle: dict[str, list[dict]], *, ablations: bool = False) -> list[dict]:
    """Table I-style rows (``build_table1``'s columns plus ``vehicle``), every scenario present."""
    from pregme.experiments.table import build_table1, group

    rows = []
    for v, records in records_by_vehicle.items():
        recs = [r for r in records if ablations or "~" not in r["spec"]["label"]]
        scenarios = list(dict.fromkeys(s for (s, _) in group(recs)))
        order = list(COMPARISON_CONTROLLERS) + [ablation_label(d) for d in DIFFERENCES]
        rows += [{"vehicle": v, **row} for row in build_table1(recs, scenarios=scenarios, order=order)]
    return rows


def _fmt(x, digits=2) -> str:
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}f}"


def comparison_markdown(rows: Sequence[dict]) -> str:
    """Rows of :func:`comparison_rows` as a Markdown table (compared error, SD, max, failures)."""
    lines = ["| vehicle | scenario | controller | trials | failed | compared (cm) | mean ± SD (cm) | max (cm) | "
             "ratio to px4 | paper ratio | ESO RMSE v (m/s²) | ESO RMSE ω (rad/s²) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        comp = r["steady_mean_cm"] if r["compared"] == "steady_mean_cm" else r["mean_cm"]
        lines.append(f"| {r['vehicle']} | {r['scenario']} | {r['controller']} | {r['trials']} | {r['failed']} | "
                     f"{_fmt(comp)} | {_fmt(r['mean_cm'])} ± {_fmt(r['sd_cm'])} | {_fmt(r['max_cm'])} | "
                     f"{_fmt(r['ratio_to_px4'])} | {_fmt(r['paper_ratio_to_px4'])} | "
                     f"{_fmt(r.get('eso_rmse_v', math.nan))} | {_fmt(r.get('eso_rmse_w', math.nan))} |")
    return ("\n".join(lines) + "\n\nESO RMSE: against the simulator's coupling in the paper's definition "
            "(Δ_v = v' − (g n − T R n/m), Δ_ω = ω' − I⁻¹(τ − ω×Iω)). pregme-flight's estimates target a "
            "different quantity (v' − a_cmd with the commanded, unsaturated acceleration; ω' − I_p⁻¹(τ − ω×I_pω) "
            "with the preset's static inertia I_p), so its RMSE also contains that definitional gap.\n")


def _compared(row: dict) -> float:
    return row["steady_mean_cm"] if row["compared"] == "steady_mean_cm" else row["mean_cm"]


def ablation_effects(rows: Sequence[dict]) -> dict[tuple[str, str], dict]:
    """``{(difference key, vehicle): {"ratio", "scenarios", "failed", "trials"}}`` (see the module docstring)."""
    by = {(r["vehicle"], r["scenario"], r["controller"]): r for r in rows}
    vehicles = list(dict.fromkeys(r["vehicle"] for r in rows))
    out = {}
    for d in DIFFERENCES:
        if d.ablation is None:
            continue
        for v in vehicles:
            ratios, failed, trials = [], 0, 0
            for (vv, s, c), r in by.items():
                if vv != v or c != ablation_label(d):
                    continue
                failed += r["failed"]
                trials += r["trials"]
                base = by.get((v, s, ABLATION_BASE))
                if base is not None and math.isfinite(_compared(r)) and math.isfinite(_compared(base)) \
                        and _compared(base) > 0:
                    ratios.append(_compared(r) / _compared(base))
            if trials:
                out[(d.key, v)] = {"ratio": float(np.exp(np.mean(np.log(ratios)))) if ratios else math.nan,
                                   "scenarios": len(ratios), "failed": failed, "trials": trials}
    return out


def table1_ordering(rows: Sequence[dict], readings: Sequence[str] = READINGS) -> dict[tuple[str, str], dict]:
    """For each (vehicle, reading): its ratio to px4 on setpoint, circle, figure8 and whether it is below 1 on all."""
    by = {(r["vehicle"], r["scenario"], r["controller"]): r for r in rows}
    vehicles = list(dict.fromkeys(r["vehicle"] for r in rows))
    out = {}
    for v in vehicles:
        for reading in readings:
            ratios = {}
            for s in _PAPER_RATIO:
                r = by.get((v, s, reading))
                ratios[s] = r["ratio_to_px4"] if r is not None and not r["failed"] else math.nan
            if any(math.isfinite(x) for x in ratios.values()):
                out[(v, reading)] = {"ratios": ratios,
                                     "reproduces": all(math.isfinite(x) and x < 1.0 for x in ratios.values())}
    return out


def paper_vs_code_markdown(rows: Sequence[dict]) -> str:
    """The report section "Paper vs public code" from :func:`comparison_rows` (with ablations)."""
    effects = ablation_effects(rows)
    vehicles = list(dict.fromkeys(r["vehicle"] for r in rows))
    out = ["## Paper vs public code", "",
           "Two readings of PreGME: `pregme` (the paper's equations and parameters) and `pregme-flight` "
           "(the public PX4 implementation, its v1.13 port's parameter dump; `pregme-flight-latest`: the "
           "module's newest defaults), specified in `reference/pregme-public-flight-code.md`. Each row is a "
           "difference; the ablation flies `pregme-flight` with that one difference moved to the paper's "
           "version (or the code's later version); the effect is the geometric mean over scenarios of its "
           "compared error divided by `pregme-flight`'s (< 1: better), with its failed trials.", "",
           "| difference | paper | public code | ablation | " + " | ".join(f"effect, {v}" for v in vehicles) + " |",
           "|---|---|---|---|" + "---|" * len(vehicles)]
    for d in DIFFERENCES:
        cells = []
        for v in vehicles:
            e = effects.get((d.key, v))
            if d.ablation is None:
                cells.append(d.note)
            elif e is None:
                cells.append("not flown")
            else:
                cells.append(f"{_fmt(e['ratio'])}× ({e['scenarios']} scenarios; {e['failed']}/{e['trials']} failed)")
        out.append(f"| {d.topic} | {d.paper} | {d.code} | {d.ablation_means or '–'} | " + " | ".join(cells) + " |")
    out += ["", "Table I ordering (the paper: PreGME below Baseline I = PX4 on all three tasks, ratios "
                "0.42, 0.45, 0.46). Ratio of each reading's compared error to px4's (then each ablation of "
                "pregme-flight, to see which single difference restores the ordering):", "",
            "| vehicle | reading | setpoint | circle | figure8 | reproduces the ordering |", "|---|---|---|---|---|---|"]
    readings = list(READINGS) + [ablation_label(d) for d in DIFFERENCES if d.ablation is not None]
    for (v, reading), o in table1_ordering(rows, readings).items():
        r = o["ratios"]
        out.append(f"| {v} | {reading} | {_fmt(r['setpoint'])} | {_fmt(r['circle'])} | {_fmt(r['figure8'])} | "
                   f"{'yes' if o['reproduces'] else 'no'} |")
    return "\n".join(out) + "\n"


def failed_trials_markdown(records_by_vehicle: dict[str, list[dict]]) -> str:
    """Every failed trial of the compared controllers (not the ablations), with the runner's reason:
    a failure is a result of the comparison, so the section says which and why."""
    from pregme.experiments.sweep import STATUS_OK

    lines = []
    for v, records in records_by_vehicle.items():
        for r in records:
            label = r["spec"]["label"]
            if "~" in label or r["status"] == STATUS_OK:
                continue
            lines.append(f"| {v} | {r['spec']['scenario']} | {label} | {r['spec']['seed']} | {r['status'].lower()} | "
                         f"{r.get('message') or '–'} |")
    if not lines:
        return "No trial of the compared controllers failed.\n"
    return ("Failed trials of the compared controllers (the runner's reason):\n\n"
            "| vehicle | scenario | controller | seed | status | reason |\n|---|---|---|---|---|---|\n"
            + "\n".join(lines) + "\n")


def report_section_text(records_by_vehicle: dict[str, list[dict]]) -> str:
    """Body of the report section "Paper vs public code" (no heading): Table I with every reading on
    both vehicles, then the differences with their measured effects and the ordering."""
    table = comparison_markdown(comparison_rows(records_by_vehicle))
    section = paper_vs_code_markdown(comparison_rows(records_by_vehicle, ablations=True))
    body = section.split("\n", 2)[2]  # drop the "## Paper vs public code" heading line and the blank
    failed = failed_trials_markdown(records_by_vehicle)
    return ("Table I layout, every scenario, on the paper's vehicle and on q940 (`compared` is Table I's "
            "number: steady-state mean for setpoint, mean otherwise):\n\n" + table + "\n" + failed + "\n" + body)

"""``pregme reproduce`` and ``pregme table``: the paper's experiments, figures, tables, one report.

Layout of an output directory (nothing is written anywhere else)::

    <out>/trials/<scenario>/<controller>/seed-NNNNNN/   one stored trial (see sweep.py)
    <out>/figures/<scenario>-<kind>.png                 every figure
    <out>/table1.{md,csv,json}                          Table I beside the paper's
    <out>/experiments.{md,csv,json}                     staff, mixology, cart beside the paper's
    <out>/videos/<scenario>.mp4                         with ``--videos``: one replayed flight each
    <out>/report.html                                   all of the above on one page

Rerunning with the same options resumes: stored trials are reused, only missing ones run.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pregme.errors import ConfigError
from pregme.experiments import table as tables
from pregme.experiments.sweep import TrialSpec, load_series, make_specs, run_sweep
from pregme.plotting import figures
from pregme.report.html import FigureRef, Section, write_report

#: Controllers of each experiment, as the paper compares them (Table I: four; the flights: three).
PAPER_CONTROLLERS = {
    "setpoint": ("px4", "baseline-2", "baseline-3", "pregme"),
    "circle": ("px4", "baseline-2", "baseline-3", "pregme"),
    "figure8": ("px4", "baseline-2", "baseline-3", "pregme"),
    "staff": ("px4", "baseline-2", "pregme"),
    "mixology": ("px4", "baseline-2", "pregme"),
    "cart": ("pregme",),
}
SCENARIOS = tuple(PAPER_CONTROLLERS)
#: Ablation rows of our departures from the paper's literal reading, flown by ``pregme reproduce`` in
#: the scenario where they matter (the setpoint step: the only manoeuvre restart at the actuator limits).
ABLATIONS: dict[str, tuple[tuple[str, str, dict], ...]] = {
    "setpoint": (
        ("pregme~commanded-input", "pregme", {"motor_model": False}),
        ("pregme~fixed-c", "pregme", {"feasible_preset": False}),
    ),
}
#: The arm joints the paper plots per experiment (0-based).
PAPER_JOINTS = {"staff": (0, 3, 5), "mixology": (0, 1, 5)}
#: ``--quick``: trials per pair, and seconds of each scenario's scored window that are flown.
QUICK_TRIALS = 2
QUICK_SCORED_S = 6.0

Controller = str | tuple[str, str, dict]  # a name, or (label, registered controller, options)


@dataclass(frozen=True)
class Plan:
    """What a reproduce run flies."""

    scenarios: tuple[str, ...]
    controllers: dict[str, tuple[Controller, ...]]
    n_trials: int
    quick: bool

    def specs(self) -> list[TrialSpec]:
        out: list[TrialSpec] = []
        for scenario in self.scenarios:
            out += make_specs([scenario], self.controllers[scenario], self.n_trials,
                              duration_s=_duration(scenario, self.quick))
        return out


def _duration(scenario: str, quick: bool) -> float | None:
    """The flight length: the scenario's own (None); with ``quick``, cut to
    :data:`QUICK_SCORED_S` s of its scored window (but never longer than the scenario)."""
    if not quick:
        return None
    own = _scenario_attr(scenario, "duration_s")
    window = _scenario_attr(scenario, "metrics_window_s")
    cut = (float(window[0]) if window is not None else 0.0) + QUICK_SCORED_S
    return min(cut, float(own)) if own else cut


def _scenario_attr(scenario: str, name: str) -> Any:
    """An attribute of the shipped scenario, or None while the scenarios are not available."""
    try:
        from pregme.scenarios import load_scenario

        return getattr(load_scenario(scenario), name, None)
    except (ImportError, ConfigError, FileNotFoundError):
        return None


def make_plan(n_trials: int, *, quick: bool = False, scenarios: Sequence[str] = SCENARIOS,
              extra: Sequence[Controller] = (), ablations: bool = False) -> Plan:
    """The paper's experiments with ``n_trials`` each (``quick``: shortened flights; ``ablations``:
    also the rows of :data:`ABLATIONS`)."""
    unknown = [s for s in scenarios if s not in PAPER_CONTROLLERS]
    if unknown:
        raise ConfigError(f"scenario={unknown[0]!r} is not an experiment of the paper; "
                          f"valid: {', '.join(SCENARIOS)}")
    controllers = {}
    for s in scenarios:
        paper = tuple(PAPER_CONTROLLERS[s])
        controllers[s] = paper + tuple(c for c in extra if _label(c) not in paper)  # no row twice
        if ablations:
            controllers[s] += ABLATIONS.get(s, ())
    return Plan(tuple(scenarios), controllers, n_trials, quick)


def _label(c: Controller) -> str:
    return c if isinstance(c, str) else c[0]


def available_extras(names: Sequence[str], tuned_path: str | Path | None = None) -> list[Controller]:
    """The named extra controllers: registered names, and ``pregme-search`` (a ``pregme tune``
    result: ``tuned_path``, else the one shipped with the package, else left out)."""
    from pregme.controllers.registry import CONTROLLERS
    from pregme.experiments.tune import SEARCH_LABEL, tuned_controller

    out: list[Controller] = []
    for name in names:
        if name in CONTROLLERS:
            out.append(name)
        elif name == SEARCH_LABEL:
            entry = tuned_controller(tuned_path)
            if entry is not None:
                out.append(entry)
        else:
            raise ConfigError(f"controller={name!r} is not known; valid: "
                              f"{', '.join(sorted(set(CONTROLLERS) | {SEARCH_LABEL}))}")
    return out


# ----------------------------------------------------------------------------------------------
# Figures per scenario


def _window(scenario: str) -> tuple[float, float] | None:
    w = _scenario_attr(scenario, "metrics_window_s")
    return (float(w[0]), float(w[1])) if w is not None else None


def _error_samples_cm(series: dict, window: tuple[float, float] | None) -> np.ndarray:
    e = 100.0 * np.linalg.norm(np.asarray(series["err"], dtype=float), axis=1)
    if window is not None:
        t = np.asarray(series["t"])
        e = e[(t >= window[0]) & (t <= window[1])]
    return e[np.isfinite(e)]


def scenario_figures(scenario: str, runs: dict[str, list[dict]], fig_dir: Path,
                     rng: np.random.Generator) -> list[FigureRef]:
    """Every figure of one scenario from its trials' series (label -> OK trials, seed order)."""
    runs = {k: v for k, v in runs.items() if v}
    if not runs:
        return []
    first = {k: v[0] for k, v in runs.items()}
    main = "pregme" if "pregme" in runs else next(iter(runs))
    window = _window(scenario)
    out = [
        FigureRef(figures.trajectory_top(first, fig_dir / f"{scenario}-top.png", f"{scenario}: top view"),
                  f"{scenario}: flown paths (first trial of each controller) and the reference, top view."),
        FigureRef(figures.trajectory_3d(first, fig_dir / f"{scenario}-3d.png", f"{scenario}: 3-D"),
                  f"{scenario}: flown paths in 3-D."),
        FigureRef(figures.error_band(runs, fig_dir / f"{scenario}-error.png", f"{scenario}: position error",
                                     envelope_from=main, window=window),
                  f"{scenario}: position error per axis, mean ± SD over trials, and the envelope ±ρ(t) "
                  f"of {main}."),
        FigureRef(figures.joint_tracking(first[main], fig_dir / f"{scenario}-joints.png",
                                         PAPER_JOINTS.get(scenario, (0, 3, 5)),
                                         f"{scenario}: arm joints ({main}, first trial)"),
                  f"{scenario}: desired and measured arm joint angles."),
        FigureRef(figures.raincloud({k: np.concatenate([_error_samples_cm(s, window) for s in v])
                                     for k, v in runs.items()},
                                    fig_dir / f"{scenario}-raincloud.png", rng,
                                    f"{scenario}: error distribution"),
                  f"{scenario}: distribution of ‖e‖ over all samples of all trials"
                  + (f" in the scored phase {window[0]:g}–{window[1]:g} s." if window else ".")),
    ]
    with_eso = [k for k in runs if np.isfinite(np.asarray(first[k].get("delta_hat_v", np.nan), float)).any()]
    eso_label = main if main in with_eso else (with_eso[0] if with_eso else None)
    if eso_label is not None:
        out.append(FigureRef(
            figures.eso_estimates(first[eso_label], fig_dir / f"{scenario}-eso.png",
                                  f"{scenario}: {eso_label} observers against the simulator's truth"),
            f"{scenario}: position and attitude ESO estimates (Δ̂_v, Δ̂_ω) against the ground-truth "
            f"coupling from the simulator ({eso_label}, first trial)."))
    return out


def _runs_of(records: Sequence[dict], scenario: str) -> dict[str, list[dict]]:
    """Series of the trials of ``scenario`` that flew to the end: label -> list in seed order.
    (One scenario at a time: the series of a whole sweep need not fit in memory together.)"""
    out: dict[str, list[dict]] = {}
    for (name, label), recs in tables.group(records).items():
        if name == scenario:
            ok = sorted((r for r in recs if r["status"] == "OK"), key=lambda r: r["spec"]["seed"])
            out[label] = [s for s in (load_series(r) for r in ok) if s]
    return out


def _scenario_video(records: Sequence[dict], scenario: str, video_dir: Path) -> list[FigureRef]:
    """Video of the first flight of PreGME (else of the first controller) that flew to the end."""
    from pregme.experiments.video import render_video

    groups = tables.group(records)
    labels = [lbl for (s, lbl) in groups if s == scenario]
    for label in (["pregme"] if "pregme" in labels else []) + labels:
        ok = sorted((r for r in groups[(scenario, label)] if r["status"] == "OK" and r["has_series"]),
                    key=lambda r: r["spec"]["seed"])
        if ok:
            path = render_video(ok[0]["dir"], video_dir / f"{scenario}.mp4", fps=15, width=384, height=288)
            return [FigureRef(path, f"{scenario}: {label}, seed {ok[0]['spec']['seed']}, replayed in MuJoCo "
                                    "(camera following the base).")]
    return []


# ----------------------------------------------------------------------------------------------
# Where we differ from the paper


def same_order(ours: dict, paper: dict, names: Sequence[str], tie: float = 0.01) -> bool:
    """Whether ``ours`` ranks ``names`` as ``paper`` does, counting values within ``tie`` (relative)
    of each other as equal: no pair the paper orders is reversed by more than a tie."""
    for a in names:
        for b in names:
            if paper[a] < paper[b] and ours[a] > ours[b] * (1.0 + tie):
                return False
    return True


def differences(table1_rows: Sequence[dict], records: Sequence[dict], *, quick: bool,
                n_trials: int, experiment_rows: Sequence[dict] = ()) -> list[str]:
    """Bullet points (Markdown) on where and why our numbers differ from the paper's."""
    notes = []
    if quick:
        notes.append(f"**Quick run**: {n_trials} trials per pair and flights cut to the first "
                     f"{QUICK_SCORED_S:g} s of each scored window; the statistics are not comparable to the paper's ten full "
                     "trials. Run `pregme reproduce` without `--quick` for that.")
    versions = sorted({(c.get("commit") or c.get("version") or "?") + ("+changes" if c.get("dirty") else "")
                       for c in (r.get("code") or {} for r in records)})
    if len(versions) > 1:
        notes.append(f"**Trials from {len(versions)} code versions** ({', '.join(versions[:6])}"
                     f"{', ...' if len(versions) > 6 else ''}): stored trials were reused across code changes; "
                     "rerun into a fresh `--out` for numbers from one version.")
    elif versions and versions[0].endswith("+changes"):
        notes.append(f"**Uncommitted changes**: the trials ran on {versions[0]} (a work tree with changes "
                     "to src/ or cpp/).")
    failed = [r for r in records if r["status"] != "OK"]
    if failed:
        by = {}
        for r in failed:
            by.setdefault((r["spec"]["scenario"], r["spec"]["label"], r["status"]), []).append(r["spec"]["seed"])
        notes.append("**Trials that did not fly to the end** (kept out of the statistics): " + "; ".join(
            f"{s} / {lbl}: {st} (seeds {', '.join(map(str, seeds))})" for (s, lbl, st), seeds in sorted(by.items())))
    for scenario in tables.TABLE1_SCENARIOS:
        rows = [r for r in table1_rows if r["scenario"] == scenario]
        ours = {r["controller"]: r[r["compared"]] for r in rows if math.isfinite(r[r["compared"]])}
        paper = {r["controller"]: r["paper_mean_cm"] for r in rows if math.isfinite(r["paper_mean_cm"])}
        common = [c for c in tables.TABLE1_CONTROLLERS if c in ours and c in paper]
        if len(common) < 2:
            continue
        rank_ours = sorted(common, key=ours.get)
        rank_paper = sorted(common, key=paper.get)
        verdict = ("the same order as the paper" if same_order(ours, paper, common)
                   else "a different order from the paper")
        scale = ", ".join(f"{c} {ours[c] / paper[c]:.2f}×" for c in common)
        notes.append(f"**{scenario}**: best to worst {' < '.join(rank_ours)} — {verdict} "
                     f"({' < '.join(rank_paper)}; values within 1 % count as tied). "
                     f"Our error relative to the paper's: {scale}.")
        if "pregme" in ours and "baseline-3" in ours and \
                abs(ours["pregme"] - ours["baseline-3"]) <= 0.01 * max(ours["pregme"], 1e-9):
            notes.append(f"**{scenario}: PreGME and Baseline III agree within 1 %** "
                         f"({ours['pregme']:.3g} and {ours['baseline-3']:.3g} cm). They differ only by the "
                         "preset trajectory β, which starts at the initial error and decays with the rates "
                         "l and c: a flight that starts on its reference has β ≈ 0, and any β has died out "
                         "before a scored window that starts seconds later.")
    for scenario in tables.PAPER_EXPERIMENTS.values():
        rows = [r for r in experiment_rows if r["scenario"] == scenario]
        ours = {r["controller"]: r["mean_cm"] for r in rows if math.isfinite(r["mean_cm"])}
        paper = {r["controller"]: r["paper_mean_cm"] for r in rows if math.isfinite(r["paper_mean_cm"])}
        common = [c for c in tables.TABLE1_CONTROLLERS if c in ours and c in paper]
        if len(common) >= 2:
            rank_ours, rank_paper = sorted(common, key=ours.get), sorted(common, key=paper.get)
            verdict = "the same order as" if same_order(ours, paper, common) else "a different order from"
            notes.append(f"**{scenario}** (real flight in the paper): mean ‖e‖ best to worst "
                         f"{' < '.join(f'{c} {ours[c]:.2f} cm' for c in rank_ours)} — {verdict} the paper's "
                         f"({' < '.join(f'{c} {paper[c]:g} cm' for c in rank_paper)}).")
    observers = {}
    for (scenario, label), recs in tables.group(records).items():
        stats = tables.aggregate(recs)
        if math.isfinite(stats["eso_rmse_v"]):
            observers.setdefault(label, []).append((stats["eso_rmse_v"], stats["eso_rmse_w"]))
    if observers:
        parts = [f"{lbl} {np.mean([v for v, _ in vals]):.3g} m/s² / {np.mean([w for _, w in vals]):.3g} rad/s²"
                 for lbl, vals in sorted(observers.items(), key=lambda kv: np.mean([v for v, _ in kv[1]]))]
        notes.append("**Observer accuracy** (RMSE of Δ̂_v / Δ̂_ω against the simulator's ground truth, mean "
                     "over scenarios): " + "; ".join(parts) + ". Baseline II runs the observers without "
                     "feeding them back.")
    notes += ablation_notes(records)
    notes += [
        "**Simulation against real flight**: staff, mixology and cart were real flights in the paper; here "
        "they are MuJoCo flights of a modelled vehicle (DESIGN.md, models/README), with modelled sensors. "
        "Table I was itself a simulation in the paper, but of a different simulator and vehicle model.",
        "**The paper preset's observers are slow**: read literally in SI units, its ESO parameters give a "
        "small-error bandwidth α/(ε(w+d/2)) of about 0.07 rad/s (position) and 1.3 rad/s (attitude), far "
        "below the 0.5–2 Hz coupling of the swinging arm; `pregme` flies them as printed. `pregme-tuned` "
        "(faster observers chosen by hand to pass the theorem's conditions, `pregme.control.config`) and "
        "`pregme-search` (our CMA-ES search, `pregme tune`) are ours, not the paper's.",
        "**Setpoint column**: the paper's Table I prints the steady-state mean for setpoint; we compare "
        "that with our steady-state mean (after the error first enters the ρ∞ band).",
        "**Real-flight numbers**: the paper's per-axis errors are PreGME's only, and its Baseline I/II "
        "overall means are read off raincloud plots (rounded to the cm).",
    ]
    return notes


def ablation_notes(records: Sequence[dict]) -> list[str]:
    """The departures from the paper's literal reading that are defaults of every PreGME-family
    controller, each with its ablation row's measured effect where it was flown."""
    groups = tables.group(records)

    def effect(scenario: str, label: str) -> str:
        if (scenario, label) not in groups or (scenario, "pregme") not in groups:
            return ""
        parts = []
        for lbl in ("pregme", label):
            st = tables.aggregate(groups[(scenario, lbl)])
            viol = st["envelope_violation_frac"]
            parts.append(f"{lbl}: {st['failed']}/{st['trials']} failed, envelope violations "
                         f"{100 * viol:.2f} %" if math.isfinite(viol) else f"{lbl}: {st['failed']}/{st['trials']} failed")
        return f" Measured on {scenario}: " + "; ".join(parts) + "."

    return [
        "**Observer input** (not the paper's literal reading): every PreGME-family controller feeds its ESOs the "
        "allocated, saturated rotor thrusts passed through the vehicle's first-order motor lag, the input that "
        "actually acts (DESIGN.md); the paper's u read literally is the commanded input without lag, flown as the "
        "row `pregme~commanded-input` (`motor_model=False`)." + effect("setpoint", "pregme~commanded-input"),
        "**Preset rate c chosen per manoeuvre** (beyond the paper, whose c is fixed): at each (re)start c is the "
        "largest value up to the configured one whose preset fits the tilt limit (45°), the thrust limits, the "
        "motor lag and the restarted attitude envelope, and at least the Lemma's bound (`limits.hpp`); the "
        "attitude envelope restarts with the position manoeuvre and the position law's thrust vector is "
        "tilt- and thrust-limited. The paper's fixed c is the row `pregme~fixed-c` (`feasible_preset=False`)."
        + effect("setpoint", "pregme~fixed-c"),
    ]


# ----------------------------------------------------------------------------------------------


def reproduce(out_dir: str | Path, *, n_trials: int = 10, quick: bool = False,
              scenarios: Sequence[str] = SCENARIOS, extra: Sequence[Controller] = (),
              backend: str = "process", workers: int | None = None, address: str | None = None,
              trial_fn: Callable[[TrialSpec], Any] | None = None, progress: bool = True,
              videos: bool = False, flight_comparison: bool = False) -> Path:
    """Fly the paper's experiments, draw every figure, write the tables and the report.

    Parameters
    ----------
    out_dir : path
        Output directory (layout in the module docstring).
    n_trials : int
        Trials per (scenario, controller), evaluation seeds ``0 .. n_trials-1``.
    quick : bool
        Fly only the first :data:`QUICK_SCORED_S` s of each scenario's scored window.
    extra : sequence
        Controllers flown in every scenario beyond the paper's (names or (label, name, options)).
    backend, workers, address, trial_fn, progress
        As :func:`pregme.experiments.sweep.run_sweep`.
    flight_comparison : bool
        Also fly :mod:`pregme.experiments.flight_comparison` (every reading on the paper's vehicle and
        on q940, one ablation per difference; stored under ``flight-comparison/``) and add the section
        "Paper vs public code".
    videos : bool
        Also render each scenario's first PreGME flight to ``videos/<scenario>.mp4``
        (:func:`pregme.experiments.video.render_video`; needs EGL or OSMesa and the extra ``video``).

    Returns
    -------
    Path
        The report, ``<out_dir>/report.html``.
    """
    out_dir = Path(out_dir).resolve()  # figure links are made relative to the report's folder
    plan = make_plan(n_trials, quick=quick, scenarios=scenarios, extra=extra, ablations=True)
    start = time.perf_counter()
    records = run_sweep(plan.specs(), out_dir, trial_fn=trial_fn, backend=backend, workers=workers,
                        address=address, progress=progress, desc="reproduce")
    sweep_s = time.perf_counter() - start
    t1_rows = tables.build_table1(records, scenarios=[s for s in tables.TABLE1_SCENARIOS if s in scenarios])
    ex_rows = tables.build_experiments_table(records)
    t1_md, ex_md = tables.table1_markdown(t1_rows), tables.experiments_markdown(ex_rows)
    if t1_rows:
        tables.write_table(t1_rows, out_dir, "table1", t1_md)
    if ex_rows:
        tables.write_table(ex_rows, out_dir, "experiments", ex_md)

    rng = np.random.default_rng(0)  # jitter of the raincloud points only
    sections = []
    if t1_rows:
        sections.append(Section("Table I", t1_md + "\nFiles: `table1.md`, `table1.csv`, `table1.json`."))
    if ex_rows:
        sections.append(Section("Real-flight experiments", ex_md))
    for scenario in plan.scenarios:
        runs = _runs_of(records, scenario)
        figs = scenario_figures(scenario, runs, out_dir / "figures", rng)
        n_ok = sum(len(v) for v in runs.values())
        text = (f"Controllers: {', '.join(_label(c) for c in plan.controllers[scenario])}; "
                f"{n_ok} trials flew to the end.")
        vids = _scenario_video(records, scenario, out_dir / "videos") if videos else []
        sections.append(Section(f"Scenario: {scenario}", text if figs else text + " No figures: no trial flew "
                                "to the end.", figs, vids))
    configured = [c for c in extra if not isinstance(c, str)]
    if configured:
        sections.append(Section("Controllers with options", "\n".join(
            f"- **{label}**: `{name}` with `{json.dumps(opts, sort_keys=True)}`" for label, name, opts in configured)
            + "\n\n`pregme-search` is the result of `pregme tune` (CMA-ES on training seeds, see "
              "`pregme.experiments.tune`), not a preset of the paper."))
    if flight_comparison:
        from pregme.experiments import flight_comparison as fc

        fc_records = fc.run_comparison(out_dir / "flight-comparison", n_trials=n_trials,
                                       ablation_trials=max(1, n_trials // 2), scenarios=list(plan.scenarios),
                                       workers=workers, progress=progress)
        sections.append(Section("Paper vs public code", fc.report_section_text(fc_records)))
    sections.append(Section("Where our results differ from the paper, and why",
                            "\n".join(f"- {d}" for d in differences(t1_rows, records, quick=quick,
                                                                     n_trials=n_trials,
                                                                     experiment_rows=ex_rows))))
    n_trials_run = len(records)
    intro = (f"{n_trials_run} trials ({n_trials} per scenario and controller, evaluation seeds 0–{n_trials - 1}"
             f"{', flights cut to %g s of each scored window' % QUICK_SCORED_S if quick else ''}); sweep wall time "
             f"{sweep_s:.0f} s (reused stored trials take none). Reproduce: `pregme reproduce --trials "
             f"{n_trials}{' --quick' if quick else ''} --out {out_dir}`.")
    return write_report(out_dir / "report.html", "PreGME: the paper's experiments reproduced", sections, intro)


def table(out_dir: str | Path, *, n_trials: int = 10, extra: Sequence[Controller] = (),
          backend: str = "process", workers: int | None = None, address: str | None = None,
          trial_fn: Callable[[TrialSpec], Any] | None = None, progress: bool = True,
          duration_s: float | None = None) -> list[dict]:
    """Fly Table I's scenarios and write ``table1.{md,csv,json}`` to ``out_dir``; returns the rows."""
    plan = make_plan(n_trials, scenarios=tables.TABLE1_SCENARIOS, extra=extra)
    specs = [s if duration_s is None else dataclasses.replace(s, duration_s=duration_s) for s in plan.specs()]
    records = run_sweep(specs, out_dir, trial_fn=trial_fn, backend=backend, workers=workers,
                        address=address, progress=progress, desc="table")
    rows = tables.build_table1(records)
    tables.write_table(rows, out_dir, "table1")
    return rows

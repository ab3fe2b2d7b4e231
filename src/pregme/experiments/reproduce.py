"""``pregme reproduce`` and ``pregme table``: the paper's experiments, figures, tables, one report.

Layout of an output directory (nothing is written anywhere else)::

    <out>/trials/<scenario>/<controller>/seed-NNNNNN/   one stored trial (see sweep.py)
    <out>/figures/<scenario>-<kind>[-more].png          every figure (-more: controllers beyond the paper)
    <out>/table1.{md,csv,json}                          Table I beside the paper's
    <out>/experiments.{md,csv,json}                     staff, mixology, cart beside the paper's
    <out>/videos/<scenario>.mp4                         with ``--videos``: one replayed flight each
    <out>/report.html                                   all of the above on one page, figures embedded

The report's first screen says what ran (:func:`run_line`) and what it found: :func:`build_result`
computes one :class:`pregme.report.summary.ReproduceResult` (also written as ``result.json``) and
:func:`pregme.report.summary.summary_markdown` says it. Every caption names the window this run
scored (:func:`pregme.experiments.table.scored_window`).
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
from pregme.experiments import stats
from pregme.experiments import table as tables
from pregme.experiments.sweep import (TrialSpec, load_record, load_series, locks_output, make_specs, run_sweep,
                                     shared_flights, trial_dir)
from pregme.plotting import figures
from pregme.report.html import SIZE_TOKEN, FigureRef, Section, anchor, write_report
from pregme.report.text import (DEPARTURES, TERMS, options_markdown, reproduction_markdown,
                                standing_differences)
from pregme.report.summary import (AblationFinding, MismatchLimit, Outcome, PartCount, Ratio, ReproduceResult,
                                  summary_markdown)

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
        ("pregme~no-envelope", "pregme", {"envelope_shaping": False}),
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
    :data:`QUICK_SCORED_S` s of its scored window, or of its settled window where it has one (so a
    quick setpoint flies the same fixed window for every controller), never longer than the scenario."""
    if not quick:
        return None
    own = _scenario_attr(scenario, "duration_s")
    window = _scenario_attr(scenario, "metrics_window_s")
    settled = _scenario_attr(scenario, "settled_from_s")
    start = settled if settled is not None else (window[0] if window is not None else 0.0)
    cut = float(start) + QUICK_SCORED_S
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


def available_extras(names: Sequence[str], tuned_paths: Sequence[str | Path] = ()) -> list[Controller]:
    """The named extra controllers: registered names and tuned rows (``"px4 (tuned)"``: the preset
    shipped in ``presets/tuned/``, :func:`~pregme.experiments.tune_controller.shipped_presets`),
    then the ``pregme tune`` results in ``tuned_paths`` (each replacing a row of its name)."""
    from pregme.controllers.registry import CONTROLLERS
    from pregme.experiments.tune_controller import load_preset, shipped_presets

    shipped = {label: entry for entry in shipped_presets() for label in [entry[0]]}
    given = [load_preset(path) for path in tuned_paths]
    out: list[Controller] = []
    for name in names:
        if name in CONTROLLERS:
            out.append(name)
        elif name in shipped:
            out.append(shipped[name])
        else:
            raise ConfigError(f"controller={name!r} is not known; valid: "
                              f"{', '.join(sorted(CONTROLLERS) + sorted(shipped))}")
    given_labels = {g[0] for g in given}
    return [c for c in out if _label(c) not in given_labels] + given


# ----------------------------------------------------------------------------------------------
# Figures per scenario


@dataclass
class Trial:
    """One stored trial of a scenario, with its series (empty when none was stored)."""

    record: dict
    series: dict

    @property
    def ok(self) -> bool:
        return self.record["status"] == "OK"

    @property
    def seed(self) -> int:
        return int(self.record["spec"]["seed"])

    def ending(self) -> str:
        """How a failed trial ended, its measured cause, for legends ("tilt limit at 3.2 s, seed 1")."""
        from pregme.experiments.compare import failure_cause

        cause = failure_cause(self.record)
        t = self.series.get("t")
        if " at " not in cause and t is not None and len(t):
            cause += f" at {float(t[-1]):.1f} s"
        return f"{cause}, seed {self.seed}"


def _groups_of_six(labels: Sequence[str], paper: Sequence[str]) -> list[tuple[str, list[str]]]:
    """The paper's controllers in one group, the others in groups of at most six (suffix, labels)."""
    ours = [lbl for lbl in labels if lbl in paper]
    rest = [lbl for lbl in labels if lbl not in paper]
    groups = [("", ours)] if ours else []
    for i in range(0, len(rest), 6):
        groups.append(("-more" if i == 0 else f"-more{i // 6 + 1}", rest[i:i + 6]))
    return groups


def _error_samples_cm(trial: Trial, window: tuple[float, float] | None, steady: bool) -> np.ndarray:
    """The samples Table I's statistic uses: steady state (setpoint) or the scored window."""
    if steady:
        samples = tables.steady_state_samples(trial.record, trial.series)
        return samples if samples is not None else np.zeros(0)
    e = 100.0 * np.linalg.norm(np.asarray(trial.series["err"], dtype=float), axis=1)
    if window is not None:
        t = np.asarray(trial.series["t"])
        e = e[(t >= window[0]) & (t <= window[1])]
    return e[np.isfinite(e)]


def scenario_figures(scenario: str, trials: dict[str, list[Trial]], fig_dir: Path, rng: np.random.Generator,
                     *, window: tuple[float, float] | None, quick: bool) -> list[FigureRef]:
    """Every figure of one scenario from its stored trials (label -> trials in seed order)."""
    trials = {k: [t for t in v if t.series] for k, v in trials.items()}
    trials = {k: v for k, v in trials.items() if v}
    ok = {k: [t.series for t in v if t.ok] for k, v in trials.items()}
    ok = {k: v for k, v in ok.items() if v}
    if not trials:
        return []
    paper = PAPER_CONTROLLERS.get(scenario, ())
    first = {k: v[0] for k, v in trials.items()}  # the first trial (lowest seed) of each, whatever its end
    ended = {k: t.ending() for k, t in first.items() if not t.ok}
    main = "pregme" if "pregme" in ok else next(iter(ok), None)
    own = _scenario_attr(scenario, "duration_s")
    flown = max(float(t.series["t"][-1]) for v in trials.values() for t in v)
    cut = (f" **Flight cut** at {flown:.0f} s of the scenario's {float(own):g} s (quick run): only that part of "
           "the path is flown." if quick and own and flown < float(own) - 0.5 else "")
    title_cut = f" (cut: {flown:.0f} of {float(own):g} s)" if cut else ""
    def fail_note(labels) -> str:  # only the failures of the controllers drawn
        mine = [f"{k} {t.ending()}" for k in labels for t in trials.get(k, []) if not t.ok]
        return " Failed trials (not in the statistics): " + "; ".join(mine) + "." if mine else ""

    steady = scenario in tables.STEADY_STATE_SCENARIOS
    out: list[FigureRef] = []
    for suffix, labels in _groups_of_six(list(trials), paper):
        who = "the paper's controllers" if not suffix else "controllers beyond the paper"
        short = "paper's" if not suffix else "beyond the paper"
        sub = {k: first[k].series for k in labels}
        note = {k: ended[k] for k in labels if k in ended}
        marks = " A × marks where a failed flight ended." if note else ""
        out.append(FigureRef(figures.save(
            figures.trajectory_top(sub, f"{scenario}, {short}: top view{title_cut}", note),
            fig_dir / f"{scenario}-top{suffix}.png"),
            f"{scenario}: flown paths of {who} (first trial, seed {min(t.seed for k in labels for t in trials[k])}, "
            f"of each) and the reference, top view at equal scale.{cut}{marks}"))
        if not suffix:
            out.append(FigureRef(figures.save(
                figures.trajectory_3d(sub, f"{scenario}, {short}: 3-D{title_cut}", note),
                fig_dir / f"{scenario}-3d.png"),
                f"{scenario}: the same flights in 3-D, equal scale on every axis (up = −z).{cut}{marks}"))
        group_ok = {k: ok[k] for k in labels if k in ok}
        if group_ok:
            n = min(len(v) for v in group_ok.values())
            drawn = ("mean ± SD over trials" if n >= figures.MIN_BAND_TRIALS else
                     f"each trial as its own line (bands need ≥ {figures.MIN_BAND_TRIALS} trials)")
            env = main if main in group_ok else next(iter(group_ok))
            out.append(FigureRef(figures.save(
                figures.error_band(group_ok, f"{scenario}, {short}: position error p − p_d{title_cut}",
                                   envelope_from=env, window=window),
                fig_dir / f"{scenario}-error{suffix}.png"),
                f"{scenario}: position error per axis of {who}, {drawn}, and the envelope ±ρ(t) of {env}; " +
                (f"grey: outside the {tables.window_text(window)}." if window else "") + fail_note(labels)))
    if main is not None and figures.moving_joints(ok[main][0]):  # no empty panel where no joint moves
        out.append(FigureRef(figures.save(
            figures.joint_tracking(ok[main][0], PAPER_JOINTS.get(scenario),
                                   f"{scenario}: arm joints ({main}, first trial that flew to the end)"),
            fig_dir / f"{scenario}-joints.png"),
            f"{scenario}: desired angle and tracking error (desired − measured) of the arm joints "
            f"{'the paper plots that move' if scenario in PAPER_JOINTS else 'that move'}, whole flight."))
    samples = {k: np.concatenate([_error_samples_cm(r, window, steady) for r in trials[k] if r.ok]) for k in ok}
    what = (f"steady-state samples (after the error first enters the 5 cm band) within the {tables.window_text(window)}"
            if steady else f"samples of the {tables.window_text(window)}")
    out.append(FigureRef(figures.save(
        figures.raincloud(samples, rng, f"{scenario}: ‖e‖ over "
                                        f"{'the steady state' if steady else tables.window_text(window)}"),
        fig_dir / f"{scenario}-raincloud.png"),
        f"{scenario}: distribution of ‖e‖ over the {what}, all trials that flew to the end (the samples of "
        f"the tables' {'steady-state ' if steady else ''}statistic).{fail_note(list(ok))}"))
    with_eso = [k for k in ok if np.isfinite(np.asarray(ok[k][0].get("delta_hat_v", np.nan), float)).any()]
    eso_label = main if main in with_eso else (with_eso[0] if with_eso else None)
    if eso_label is not None:
        out.append(FigureRef(
            figures.save(figures.eso_estimates(ok[eso_label][0],
                                               f"{scenario}: {eso_label} observers against the simulator's truth"),
                         fig_dir / f"{scenario}-eso.png"),
            f"{scenario}: position and attitude ESO estimates (Δ̂_v, Δ̂_ω) against the ground-truth "
            f"coupling from the simulator ({eso_label}, first trial that flew to the end); each panel's RMSE is "
            "over the whole flight drawn (the tables' over the scored window).", wide=True))
    return out


def _trials_of(records: Sequence[dict], scenario: str) -> dict[str, list[Trial]]:
    """The stored trials of ``scenario`` with their series: label -> list in seed order.
    (One scenario at a time: the series of a whole sweep need not fit in memory together.)"""
    out: dict[str, list[Trial]] = {}
    for (name, label), recs in tables.group(records).items():
        if name == scenario:
            out[label] = [Trial(r, load_series(r)) for r in sorted(recs, key=lambda r: r["spec"]["seed"])]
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


def ranking_text(values: dict[str, float], tie: float = 0.01) -> str:
    """Best to worst, ties written as ties: ``"baseline-3 ≈ pregme < baseline-2 < px4"``; a value
    within ``tie`` (relative) of the first of its group joins that group."""
    order = sorted(values, key=values.get)
    groups: list[list[str]] = []
    for name in order:
        if groups and values[name] <= values[groups[-1][0]] * (1.0 + tie):
            groups[-1].append(name)
        else:
            groups.append([name])
    return " < ".join(" ≈ ".join(g) for g in groups)


def _ties_across(values: dict[str, float], paper: dict[str, float], names: Sequence[str], tie: float) -> list[str]:
    """Pairs the paper orders that tie here, in words."""
    out = []
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            lo, hi = sorted((values[a], values[b]))
            if hi <= lo * (1.0 + tie) and paper[a] != paper[b]:
                first, second = sorted((a, b), key=paper.get)
                out.append(f"{first} and {second} (the paper: {first} < {second})")
    return out


def differences(table1_rows: Sequence[dict], records: Sequence[dict], *, quick: bool,
                n_trials: int, experiment_rows: Sequence[dict] = ()) -> list[str]:
    """Bullet points (Markdown) on where and why our numbers differ from the paper's."""
    notes = []
    if quick:
        notes.append(f"**Quick run**: {n_trials} trials per pair and flights cut to the first "
                     f"{QUICK_SCORED_S:g} s of each scored window; the statistics are not comparable to the paper's ten full "
                     "trials. Run `pregme reproduce` without `--quick` for that.")
    versions = sorted({(c.get("commit") or c.get("source_sha256") or c.get("version") or "?") + ("+changes" if c.get("dirty") else "")
                       for c in (r.get("code") or {} for r in records)})
    if len(versions) > 1:
        notes.append(f"**Trials from {len(versions)} code versions** ({', '.join(versions[:6])}"
                     f"{', ...' if len(versions) > 6 else ''}): stored trials were reused across code changes; "
                     "rerun into a fresh `--out` for numbers from one version.")
    elif versions and versions[0].endswith("+changes"):
        notes.append(f"**Uncommitted changes**: the trials ran on {versions[0]} (a work tree with changes "
                     "to src/ or cpp/).")
    from pregme.experiments.compare import causes_text

    failed = [r for r in records if r["status"] != "OK"]
    if failed:
        by: dict[tuple[str, str], list[dict]] = {}
        for r in failed:
            by.setdefault((r["spec"]["scenario"], r["spec"]["label"]), []).append(r)
        notes.append("**Trials that did not fly to the end** (kept out of the statistics; the cause each trial "
                     "measured): " + "; ".join(f"{s} / {lbl}: {causes_text(rs)}" for (s, lbl), rs in sorted(by.items())))
    for scenario in tables.TABLE1_SCENARIOS:
        rows = [r for r in table1_rows if r["scenario"] == scenario]
        ours = {r["controller"]: r["table_mean_cm"] for r in rows if math.isfinite(r["table_mean_cm"])}
        paper = {r["controller"]: r["paper_mean_cm"] for r in rows if math.isfinite(r["paper_mean_cm"])}
        common = [c for c in tables.TABLE1_CONTROLLERS if c in ours and c in paper]
        missing = [f"{r['controller']} ({tables.no_value_text(r)})" for r in rows
                   if r["controller"] in tables.TABLE1_CONTROLLERS and r["controller"] not in ours]
        if len(common) < 2:
            continue
        agrees = same_order(ours, paper, common)
        tied = _ties_across(ours, paper, common, 0.01)
        verdict = ("agrees with the paper's order" if agrees and not tied else
                   f"agrees with the paper's order, except that {'; '.join(tied)} tie here"
                   if agrees else "orders them differently from the paper")
        scale = ", ".join(f"{c} {ours[c] / paper[c]:.2f}×" for c in common)
        notes.append(f"**{scenario}** (Table I's statistic, best to worst; ≈: within 1 %, a tie): here "
                     f"{ranking_text({c: ours[c] for c in common})}; the paper "
                     f"{ranking_text({c: paper[c] for c in common})}. This {verdict}. "
                     f"Our error relative to the paper's: {scale}. "
                     + (f"Not in this order, no number here: {', '.join(missing)}. " if missing else "")
                     + _ranking_tests(records, scenario, sorted(common, key=ours.get)))
        if "pregme" in ours and "baseline-3" in ours and \
                abs(ours["pregme"] - ours["baseline-3"]) <= 0.01 * max(ours["pregme"], 1e-9):
            notes.append(f"**{scenario}: pregme and baseline-3 tie (within 1 %)** "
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
            verdict = "agrees with" if same_order(ours, paper, common) else "differs from"
            notes.append(f"**{scenario}** (a real flight in the paper): mean ‖e‖ best to worst here "
                         f"{ranking_text({c: ours[c] for c in common})} "
                         f"({', '.join(f'{c} {ours[c]:.2f} cm' for c in common)}); the paper "
                         f"{ranking_text({c: paper[c] for c in common})} "
                         f"({', '.join(f'{c} {paper[c]:g} cm' for c in common)}). This {verdict} the paper's order. "
                         + _ranking_tests(records, scenario, sorted(common, key=ours.get)))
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
    notes += standing_differences(findings())  # report.text: the differences that hold for every run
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

    return [text + effect("setpoint", label) for label, text in DEPARTURES.items()]  # report.text


# ----------------------------------------------------------------------------------------------


TABLE1_TITLE = "Table I (the paper's simulation)"
EXPERIMENTS_TITLE = "Staff, mixology, cart (simulated here; real flights in the paper)"
GLOSSARY_TITLE = "Glossary: controllers and terms"
DIFFERENCES_TITLE = "Where our results differ from the paper, and why"


def glossary_markdown(labels: Sequence[str], extra: Sequence[Controller] = ()) -> str:
    """One line per controller: every registered one and any other label flown (tuned rows among
    them); what it is, where it comes from, and the paper's name where it has one."""
    from pregme.controllers.registry import CONTROLLERS
    from pregme.experiments.tune_controller import CERTIFIED_FAMILY, row_of_label

    configured = {c[0]: c for c in extra if not isinstance(c, str)}
    names = list(CONTROLLERS) + [lbl for lbl in labels if lbl not in CONTROLLERS]
    lines = ["**Terms**:", ""] + [f"- **{term}** — {text}." for term, text in TERMS.items()]  # report.text
    lines += ["", "**Controllers**: every table and figure names them by these labels; **flown in this run** marks "
              "those flown here.", ""]
    for name in dict.fromkeys(names):
        flown = " **Flown in this run.**" if name in labels else ""
        paper = f" The paper's **{tables.PAPER_NAMES[name]}**." if name in tables.PAPER_NAMES else ""
        if name in CONTROLLERS:
            spec = CONTROLLERS[name]
            lines.append(f"- **{name}** — {spec.description}.{paper} Source: {spec.reference}.{flown}")
        elif row_of_label(name) is not None and row_of_label(name)[0] in CONTROLLERS:
            base, row = row_of_label(name)
            gate = (" Every candidate had to pass the discrete-time loop margins (6 dB, 30°, 10 ms) before it "
                    "flew, the same gate for every controller." if row == "robust" else
                    " Ungated by this version's tuner (only the flights count)."
                    + (" The shipped preset predates the two rows and was tuned behind the extended checker (its "
                       "provenance says so), a restriction the peers did not have." if base in CERTIFIED_FAMILY
                       else ""))
            preset = f"{base}.json" if row == "tuned" else f"{base}-robust.json"
            lines.append(f"- **{name}** — `{base}` with the parameters our tuner found (`pregme tune --controller "
                         f"{base} --row {row}`: the same CMA-ES, objective and budget for every controller, training "
                         f"seeds from 1,000,000 up, never the evaluation seeds, never worse than its start); ours, "
                         f"not the paper's.{gate} Source: `presets/tuned/{preset}` (its provenance) or "
                         f"`--tuned`.{flown}")
        elif name in configured:
            lines.append(f"- **{name}** — `{configured[name][1]}` with options (section *Controllers with "
                         f"options*).{flown}")
        else:
            lines.append(f"- **{name}** — a label of stored trials with no registered controller of that "
                         f"name.{flown}")
    return "\n".join(lines) + "\n"


def _vehicles(records: Sequence[dict]) -> list[str]:
    return sorted({((r.get("summary") or {}).get("info") or {}).get("vehicle") or "not recorded" for r in records})


def run_line(plan: Plan, records: Sequence[dict], sweep_s: float, out_dir: Path, *, embed: bool) -> str:
    """What was run, in one paragraph (Markdown): scenarios, controllers, trials, seeds, vehicle,
    flight length, the code, the report's own size, and the command that repeats it."""
    paper = [c for c in tables.TABLE1_CONTROLLERS if any(c == _label(x) for v in plan.controllers.values() for x in v)]
    others = list(dict.fromkeys(_label(x) for v in plan.controllers.values() for x in v if _label(x) not in paper))
    versions = sorted({(c.get("commit") or c.get("source_sha256") or c.get("version") or "?")[:12] + ("+changes" if c.get("dirty") else "")
                       for c in (r.get("code") or {} for r in records)})
    flights = (f"flights cut to the first {QUICK_SCORED_S:g} s of each scored window (quick)" if plan.quick
               else "full flights")
    size = (f"This file: {SIZE_TOKEN}, figures embedded (PNGs also in `figures/`)." if embed
            else f"This file: {SIZE_TOKEN}; figures linked from `figures/`.")
    cmd = f"pregme reproduce --trials {plan.n_trials}{' --quick' if plan.quick else ''} --out {out_dir}"
    n_sc = len(plan.scenarios)
    seeds = "seed 0" if plan.n_trials == 1 else f"seeds 0–{plan.n_trials - 1}"
    return (f"**Run**: {n_sc} scenario{'s' if n_sc > 1 else ''} ({', '.join(plan.scenarios)}) × the paper's "
            f"controllers "
            f"({', '.join(paper) or 'none'})" + (f" and {len(others)} beyond the paper ({', '.join(others)})"
                                                  if others else "")
            + f"; {plan.n_trials} trial{'s' if plan.n_trials > 1 else ''} per pair, evaluation {seeds}; vehicle "
            f"{', '.join(_vehicles(records))}; {flights}; "
            f"experiments' sweep {sweep_s:.0f} s (stored trials reused take none); code {', '.join(versions) or '?'}. {size} "
            f"Repeat: `{cmd}`.")


# ----------------------------------------------------------------------------------------------
# What each part buys (ablation) and model error (mismatch), each in its own sub-folder

ABLATION_TITLE = "What each part of PreGME buys (ablation)"
MISMATCH_TITLE = "Model error: a plant that differs from what the controller is told"
#: Model-error sizes: ``--quick`` one seed of circle at the nominal and the largest size of each
#: mismatch, cut as the other quick flights; else circle at every size, full flights, at most
#: :data:`MISMATCH_MAX_TRIALS` seeds (a Wilcoxon test needs 6 for p < 0.05).
#: The ablation flies :data:`ABLATION_QUICK_TRIALS` seed(s) with ``--quick``, else the run's trials.
MISMATCH_SCENARIOS = ("circle",)
MISMATCH_QUICK_TRIALS = 1
MISMATCH_MAX_TRIALS = 6
ABLATION_QUICK_TRIALS = 1


def _seeds(n: int) -> str:
    return "seed 0" if n == 1 else f"seeds 0–{n - 1}"


def ablation_scenarios(scenarios: Sequence[str]) -> list[str]:
    """The flown experiments, and the added cases (off-reference starts, the grab) built on one of them."""
    from pregme.experiments.ablation import PARENT

    return list(scenarios) + [s for s, parent in PARENT.items() if parent in scenarios]


def ablation_section(out_dir: Path, scenarios: Sequence[str], n_trials: int, *, quick: bool, presets=None,
                     trial_fn=None, backend: str = "process", workers=None,
                     progress: bool = True) -> tuple[Section, list[dict], dict]:
    """Fly the one-switch ablations of :mod:`pregme.experiments.ablation` (under ``out_dir/ablation``)
    and draw their table and figure; returns the section, its trials' records and the ablation's result."""
    from pregme.experiments import ablation as ab

    flown = ablation_scenarios(scenarios)
    start = time.perf_counter()
    result, base, rows = ab.run_ablation(out_dir / "ablation", n_trials=n_trials, scenarios=flown, presets=presets,
                                         duration_s=lambda sc: _duration(sc, quick), trial_fn=trial_fn,
                                         workers=workers, backend=backend, progress=progress)
    took = time.perf_counter() - start
    n_flights = len(rows) * len(flown) * n_trials
    fig = figures.save(figures.ablation_effects(result["cells"], result["overall"],
                                                title="Each part of PreGME taken away, one at a time"),
                       out_dir / "figures" / "ablation.png")
    own = [e for e in rows if e.part.endswith(ab.OWN_TUNED_PART)]
    text = "\n\n".join([
        f"Each row is the full controller (`{base.label}`: `pregme` at {base.source}) with one part taken away and "
        "every other "
        f"value kept; {len(flown)} scenarios ({', '.join(flown)}) × evaluation {_seeds(n_trials)}"
        + (", flights cut as the quick run's" if quick else ", full flights")
        + f"; {n_flights} flights, {took:.0f} s (stored ones reused take none). "
        + ("Rows at their own tuned preset: " + ", ".join(f"`{e.label}`" for e in own) + "." if own else
           "No variant ships its own tuned preset, so every row uses the full controller's values."),
        "How to read this table: the change is the median over every (scenario, seed) pair of the variant's error "
        "divided by the full controller's on the same seed, minus one (positive: worse without the part); p is the "
        "Wilcoxon signed-rank test of the log ratio, Holm-adjusted over the rows. Failed flights are counted and "
        "left out of the pairs. `pregme~no-envelope`: the laws never read ρ(t) (PreGME has no error transformation), "
        "ρ only bounds the preset rate c (`envelope_shaping` in `PreGMEConfig`), so where that bound never binds "
        "the flights are identical.",
        ab.overall_markdown(result),
        "\n".join(f"- {line}" for line in ab.summary_sentences(result, base)),
        "+++ Every scenario and row (the cells behind the pooled rows)",
        ab.cells_markdown(result),
        "+++",
        "Files: `ablation/ablation.md`, `ablation/ablation.json`.",
    ])
    caption = ("Mean error of each variant over the full controller's, per scenario, and the pooled median (bottom); "
               "filled: Holm-adjusted p < 0.05, hollow: not significant; × n failed: flights the variant lost there.")
    specs = ab.ablation_specs(rows, flown, n_trials, lambda sc: _duration(sc, quick))
    return (Section(ABLATION_TITLE, text, [FigureRef(fig, caption, wide=True)]),
            _stored(out_dir / "ablation", specs), result)


def mismatch_section(out_dir: Path, scenarios: Sequence[str], n_trials: int, *, quick: bool, presets=None,
                     trial_fn=None, backend: str = "process", workers=None,
                     progress: bool = True) -> tuple[Section, list[dict], list[dict]]:
    """Fly :mod:`pregme.experiments.mismatch` for every controller at its defaults and, where shipped, its
    tuned preset (under ``out_dir/mismatch``), and draw its table and figure; returns the section, its
    trials' records and its rows."""
    from pregme.experiments import mismatch as mm

    n = MISMATCH_QUICK_TRIALS if quick else min(n_trials, MISMATCH_MAX_TRIALS)
    levels = {s: (lv[0], lv[-1]) for s, lv in mm.LEVELS.items()} if quick else mm.LEVELS
    controllers = mm.default_controllers(presets)
    flown = [s for s in MISMATCH_SCENARIOS if s in scenarios] or list(scenarios[:1])
    start = time.perf_counter()
    rows = mm.run_mismatch(out_dir / "mismatch", controllers=controllers, scenarios=flown, n_trials=n,
                           duration_s=_duration(flown[0], quick), workers=workers, backend=backend,
                           progress=progress, trial_fn=trial_fn, levels=levels)
    took = time.perf_counter() - start
    n_flights = len(controllers) * len(flown) * n * (1 + sum(len(lv) - 1 for lv in levels.values()))
    figs = [FigureRef(figures.save(figures.mismatch_curves(rows, sc, "Error against the size of the model error"),
                                   out_dir / "figures" / f"mismatch-{sc}.png"),
                      f"{sc}: mean error of every controller against the size of each mismatch"
                      + (" (band: 95 % BCa interval)" if n >= 5 else f" (n = {n}: no interval)")
                      + "; the first point of each panel is the nominal plant; × n/m: flights lost; at most six "
                      "controllers per row; solid: defaults, dashed: tuned (same hue as its controller).", wide=True)
            for sc in flown]
    sizes = "; ".join(f"{s} {', '.join(f'{v:g}' for v in lv)} {mm.UNITS[s]}".replace(" x", " × nominal")
                      for s, lv in levels.items())
    labels = [c if isinstance(c, str) else c[0] for c in controllers]
    text = "\n\n".join([
        f"Every controller is told the nominal vehicle's numbers while the simulated plant changes: {sizes} "
        "(`com`: the base's centre of mass moved forward). "
        f"Controllers: {', '.join(labels)}; {', '.join(flown)}; evaluation {_seeds(n)}"
        + (" (quick: one seed, the largest sizes only, flights cut; indicative only; every size without "
           "`--quick`)" if quick else ", full flights")
        + f"; {n_flights} flights, {took:.0f} s (stored ones reused take none). "
        "Same command on its own: `pregme mismatch`.",
        "How to read this table: each cell is the mean error at the largest size of that mismatch, in brackets its "
        "median paired change against the nominal plant on the same seeds (cm)"
        + (f"; {stats.too_few_text(n)}" if n < stats.MIN_N else " and the Wilcoxon p (not adjusted)")
        + "; flights without a value (failed, did not settle) are counted, never averaged.",
        mm.report_markdown(rows) + "\nEvery level: `mismatch/mismatch.md` and `mismatch/mismatch.json`.",
    ])
    specs = mm.mismatch_specs(controllers, flown, n, duration_s=_duration(flown[0], quick), levels=levels)
    return Section(MISMATCH_TITLE, text, figs), _stored(out_dir / "mismatch", specs), rows


@locks_output  # one run per folder; SIGTERM/SIGINT stop it cleanly (experiments.sweep)
@shared_flights()  # a flight several sections need is flown once (sweep.shared_flights)
def reproduce(out_dir: str | Path, *, n_trials: int = 10, quick: bool = False,
              scenarios: Sequence[str] = SCENARIOS, extra: Sequence[Controller] = (),
              backend: str = "process", workers: int | None = None, address: str | None = None,
              trial_fn: Callable[[TrialSpec], Any] | None = None, progress: bool = True,
              videos: bool = False, flight_comparison: bool = False, single_file: bool = True,
              ablation: bool = True, mismatch: bool = True, presets=None, px4_sitl_instance: int | None = None) -> Path:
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
    single_file : bool
        Embed the figures in ``report.html`` (default), so the file alone shows everything; else link
        them. The PNGs are written to ``figures/`` either way.
    ablation, mismatch : bool
        Also fly the one-switch ablations (:func:`ablation_section`) and the model-error sweep
        (:func:`mismatch_section`), each into its own sub-folder, and add their sections.
    presets : list or None
        Tuned presets ``(label, controller, options)`` for those two sections (default: the shipped
        ones, :func:`pregme.experiments.tune_controller.shipped_presets`).
    px4_sitl_instance : int or None
        Also fly the row ``px4-sitl`` of Table I's scenarios with PX4 SITL on this instance
        (:mod:`pregme.experiments.px4_row`; a freshly started PX4 per trial).
    videos : bool
        Also render each scenario's first PreGME flight to ``videos/<scenario>.mp4``
        (:func:`pregme.experiments.video.render_video`; needs EGL or OSMesa and the extra ``video``).

    Returns
    -------
    Path
        The report, ``<out_dir>/report.html``.
    """
    out_dir = Path(out_dir).resolve()
    plan = make_plan(n_trials, quick=quick, scenarios=scenarios, extra=extra, ablations=True)
    start = time.perf_counter()
    records = run_sweep(plan.specs(), out_dir, trial_fn=trial_fn, backend=backend, workers=workers,
                        address=address, progress=progress, desc="reproduce")
    if px4_sitl_instance is not None:
        from pregme.experiments.px4_row import fly_px4_sitl_row

        records += fly_px4_sitl_row(out_dir, [s for s in tables.TABLE1_SCENARIOS if s in scenarios], n_trials,
                                    instance=px4_sitl_instance, progress=progress)
    sweep_s = time.perf_counter() - start
    t1_rows = tables.build_table1(records, scenarios=[s for s in tables.TABLE1_SCENARIOS if s in scenarios])
    ex_rows = tables.build_experiments_table(records)
    t1_md, ex_md = tables.table1_markdown(t1_rows), tables.experiments_markdown(ex_rows)
    if t1_rows:
        tables.write_table(t1_rows, out_dir, "table1", t1_md)
    if ex_rows:
        tables.write_table(ex_rows, out_dir, "experiments", ex_md)

    rng = np.random.default_rng(0)  # jitter of the raincloud points only
    fair, fair_records = fair_benchmark_section(out_dir, plan, extra, backend=backend, workers=workers,
                                                address=address, trial_fn=trial_fn, progress=progress)
    sections = []
    if t1_rows:
        text = t1_md + "\nFiles: `table1.md`, `table1.csv`, `table1.json`."
        text = _fold(_fold(text, tables.BEYOND_HEADING, "The other controllers, the same statistics"),
                     "More statistics", "More statistics of the same trials (whole window, envelope, observers)")
        sections.append(Section(TABLE1_TITLE, text))
    if ex_rows:
        sections.append(Section(EXPERIMENTS_TITLE, ex_md + "\nFiles: `experiments.md`, `.csv`, `.json`."))
    sections.append(real_flights_section())
    labels = list(dict.fromkeys(r["spec"]["label"] for r in records + fair_records))
    sections.append(Section(GLOSSARY_TITLE, glossary_markdown(labels, extra), folded=True))
    by_scenario = tables.group(records)
    for scenario in plan.scenarios:
        recs = [r for (s, _), rs in by_scenario.items() if s == scenario for r in rs]
        window = tables.scored_window(recs)
        figs = scenario_figures(scenario, _trials_of(records, scenario), out_dir / "figures", rng,
                                window=window, quick=quick)
        n_ok = sum(r["status"] == "OK" for r in recs)
        text = (f"Controllers: {', '.join(_label(c) for c in plan.controllers[scenario])}; "
                f"{n_ok} of {len(recs)} trials flew to the end; scored over the {tables.window_text(window)}."
                + _elsewhere(scenario, recs, fair_records))
        vids = _scenario_video(records, scenario, out_dir / "videos") if videos else []
        sections.append(Section(f"Scenario: {scenario}", text if figs else text + " No figures: no trial flew "
                                "to the end.", figs, vids, folded=True))
    configured = [c for c in extra if not isinstance(c, str)]
    if configured:
        sections.append(Section(OPTIONS_TITLE, options_markdown(configured), folded=True))
    if fair is not None:
        sections.append(fair)
    if flight_comparison:
        from pregme.experiments import flight_comparison as fc

        fc_records = fc.run_comparison(out_dir / "flight-comparison", n_trials=n_trials,
                                       ablation_trials=max(1, n_trials // 2), scenarios=list(plan.scenarios),
                                       workers=workers, progress=progress)
        sections.append(Section("Paper vs public code", fc.report_section_text(fc_records)))
    part_kw = dict(presets=presets, trial_fn=trial_fn, backend=backend, workers=workers, progress=progress)
    parts = [("experiments", records), ("fair benchmark", fair_records)]
    ab_result, mm_rows = None, None
    if ablation:
        section, ab_records, ab_result = ablation_section(out_dir, plan.scenarios, ABLATION_QUICK_TRIALS if quick
                                                          else n_trials, quick=quick, **part_kw)
        sections.append(section)
        parts.append(("ablation", ab_records))
    if mismatch:
        section, mm_records, mm_rows = mismatch_section(out_dir, plan.scenarios, n_trials, quick=quick, **part_kw)
        sections.append(section)
        parts.append(("model error", mm_records))
    sections.append(Section(DIFFERENCES_TITLE,
                            "\n".join(f"- {d}" for d in differences(t1_rows, records, quick=quick,
                                                                     n_trials=n_trials,
                                                                     experiment_rows=ex_rows))))
    sections.append(Section(REPRODUCE_TITLE, reproduction_markdown(plan.n_trials, plan.quick, out_dir)))
    result = build_result(plan, out_dir, parts, t1_rows, ab_result, mm_rows)
    (out_dir / "result.json").write_text(json.dumps(result.to_json(), indent=1))
    intro = run_line(plan, records, sweep_s, out_dir, embed=single_file)
    summary = summary_markdown(result, _links(sections))
    return write_report(out_dir / "report.html", "PreGME: the paper's experiments reproduced", sections, intro,
                        summary, embed=single_file)


def _fold(text: str, heading: str, summary: str) -> str:
    """``text`` with its sub-section ``### <heading>...`` (to the next ``### `` or the end) folded
    under ``summary`` (report.html's ``+++``: a closed <details>); unchanged when it has none."""
    lines = text.split("\n")
    start = next((i for i, ln in enumerate(lines) if ln.startswith(f"### {heading}")), None)
    if start is None:
        return text
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith(("### ", "Files:"))), len(lines))
    return "\n".join(lines[:start] + [f"+++ {summary}"] + lines[start:end] + ["+++"] + lines[end:])


def _elsewhere(scenario: str, recs: Sequence[dict], fair_records: Sequence[dict]) -> str:
    """The other controllers flown on ``scenario`` (in the fair benchmark), with their failures, so that
    a failure counted in the summary is never missing from its scenario's section."""
    from pregme.experiments.compare import causes_text

    seen = {r["dir"] for r in recs}
    others = tables.group(r for r in fair_records if r["dir"] not in seen)
    parts = []
    for (sc, label), rs in others.items():
        if sc != scenario:
            continue
        lost = [r for r in rs if r["status"] != "OK"]
        parts.append(f"{label}" + (f" ({len(lost)} of {len(rs)} failed: {causes_text(lost)})" if lost else ""))
    return (f" Also flown here in the [fair benchmark](#{anchor(FAIR_TITLE)}): " + ", ".join(parts) + "."
            if parts else "")


def build_result(plan: Plan, out_dir: Path, parts: Sequence[tuple[str, Sequence[dict]]],
                 t1_rows: Sequence[dict], ablation_result: dict | None, mismatch_rows) -> ReproduceResult:
    """The one result object of a reproduce run (:class:`pregme.report.summary.ReproduceResult`):
    every trial counted once (a trial two parts share is counted by the first), each failure with
    its measured cause, the flights that did not settle, the headline ratios, the ablation's pooled
    rows and the model-error sizes where flights were lost."""
    from pregme.experiments import mismatch as mm
    from pregme.experiments.compare import DID_NOT_SETTLE, failure_cause, outcome

    cmd = f"pregme reproduce --trials {plan.n_trials}{' --quick' if plan.quick else ''} --out {out_dir}"
    result = ReproduceResult(command=cmd, quick=plan.quick, n_trials=plan.n_trials)
    seen: set[str] = set()
    for part, recs in parts:
        shared = sum(r["dir"] in seen for r in recs)
        result.parts.append(PartCount(part, len(recs), shared))
        for r in recs:
            if r["dir"] in seen:
                continue
            seen.add(r["dir"])
            spec = r["spec"]
            where = (part, Path(spec["scenario"]).stem, spec["label"], int(spec["seed"]))
            if r["status"] != "OK":
                result.failures.append(Outcome(*where, failure_cause(r)))
            elif outcome(r) == DID_NOT_SETTLE:
                result.unsettled.append(Outcome(*where, DID_NOT_SETTLE))
    by = {(r["scenario"], r["controller"]): r for r in t1_rows}
    for sc in tables.TABLE1_SCENARIOS:
        if (sc, "pregme") in by and (sc, "px4") in by:
            result.ratios.append(Ratio(sc, by[(sc, "pregme")]["ratio_to_px4"], by[(sc, "pregme")]["paper_ratio_to_px4"]))
    if ablation_result is not None:
        from pregme.experiments.ablation import verdict

        for r in ablation_result["overall"]:
            result.ablation.append(AblationFinding(r["label"], r["part"], r["median_change_pct"], r["pairs"],
                                                   verdict(r)))
    for r in mismatch_rows or []:
        if r["failed"]:
            result.mismatch.append(MismatchLimit(r["controller"], r["setting"], mm.size_text(r["setting"], r["level"]),
                                                 r["failed"], r["n"]))
    result.findings = findings()
    return result


def findings() -> list[str]:
    """Measured facts about the paper's preset that every reader should see first, each computed here
    from the controller's own core (the observers' small-error bandwidth α/(ε(w + d/2)),
    :meth:`pregme.control.core.VariableGainESO.small_error_bandwidth`)."""
    from pregme.control import get_preset
    from pregme.control.core import VariableGainESO

    cfg = get_preset("paper")
    bw = {name: float(np.min(VariableGainESO(loop.alpha, loop.eps, cfg.w, cfg.d, cfg.observer_gain)
                             .small_error_bandwidth()))
          for name, loop in (("position", cfg.position), ("attitude", cfg.attitude))}
    return [f"Paper preset's observers: read literally in SI units, its ESO parameters give a small-error "
            f"bandwidth α/(ε(w+d/2)) of {bw['position']:.2g} rad/s (position) and {bw['attitude']:.2g} rad/s "
            "(attitude), far below the 0.5–2 Hz swing of the arm (`pregme check-params --preset paper`); "
            "`pregme` flies them as printed."]


def _links(sections: Sequence[Section]) -> str:
    titles = [sec.title for sec in sections]
    wanted = [(TABLE1_TITLE, "Table I"), (EXPERIMENTS_TITLE, "staff, mixology, cart"),
              (FAIR_TITLE, "fair benchmark"), (ABLATION_TITLE, "ablation"), (MISMATCH_TITLE, "model error"),
              (GLOSSARY_TITLE, "glossary"), (DIFFERENCES_TITLE, "**where we differ from the paper, and why**"),
              (REPRODUCE_TITLE, "commands")]
    return "**Details**: " + " · ".join(f"[{text}](#{anchor(title)})" for title, text in wanted if title in titles)


OPTIONS_TITLE = "Controllers with options"
REPRODUCE_TITLE = "How to reproduce this report"


def _ranking_tests(records: Sequence[dict], scenario: str, order: Sequence[str]) -> str:
    """The paired tests behind a ranking sentence (experiments.fair.ranking_tests_text)."""
    from pregme.experiments.fair import ranking_tests_text

    return ranking_tests_text(records, scenario, order)


# ----------------------------------------------------------------------------------------------
# The fair benchmark: every tunable controller at its defaults and tuned (issue 12; experiments.fair)

FAIR_TITLE = "Fair benchmark: every controller at its defaults and tuned"


REAL_FLIGHTS_TITLE = "Simulation against the real flights"


def real_flights_section() -> Section:
    """The shipped calibration and held-out prediction of the ``lab`` plant (docs/real-flights.md):
    flown by ``pregme calibrate`` and ``pregme real-flights``, not by this run, so the section says so."""
    from pregme.report.real_flights import shipped_section

    body = shipped_section().split("\n", 1)[1].lstrip("\n")  # the Section draws its own heading
    note = ("From the records shipped with the `lab` profile (`pregme calibrate`, then `pregme real-flights "
            "--plant ideal lab`, seeds 0-9), not from this run's trials.\n\n")
    return Section(REAL_FLIGHTS_TITLE, note + body, folded=True)


def fair_benchmark_section(out_dir: Path, plan: Plan, extra: Sequence[Controller], *, backend: str = "process",
                           workers: int | None = None, address: str | None = None,
                           trial_fn: Callable[[TrialSpec], Any] | None = None,
                           progress: bool = True) -> tuple[Section | None, list[dict]]:
    """Fly (or reuse) the fair benchmark's trials for the tuned rows among ``extra`` on the plan's
    scenarios, seeds and durations, write ``fair.{md,json}`` and return the report section (None
    when no tuned row is flown) and the trials' records."""
    from pregme.experiments import fair

    scenarios = [s for s in fair.SCENARIOS if s in plan.scenarios]
    specs = fair.fair_specs(extra, plan.n_trials, {s: _duration(s, plan.quick) for s in scenarios}, scenarios)
    if not specs:
        return None, []
    records = run_sweep(specs, out_dir, trial_fn=trial_fn, backend=backend, workers=workers, address=address,
                        progress=progress, desc="fair benchmark")
    results = fair.fair_results(records, extra, scenarios)
    text = fair.fair_markdown(results, n_trials=plan.n_trials, quick=plan.quick)
    (out_dir / "fair.md").write_text("\n".join(ln for ln in text.split("\n") if not ln.startswith("+++")))
    (out_dir / "fair.json").write_text(json.dumps(fair.results_json(results), indent=1))
    return Section(FAIR_TITLE, text + "\nFiles: `fair.md`, `fair.json`."), records


def _stored(out_dir: Path, specs: Sequence[TrialSpec]) -> list[dict]:
    """The stored records of ``specs`` (a sweep that has just run them all)."""
    return [load_record(trial_dir(out_dir, s)) for s in specs]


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

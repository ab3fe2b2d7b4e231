"""``pregme mismatch``: every controller on a plant that differs from what it is told, on
evaluation seeds, by the size of the mismatch.

Each setting of :mod:`pregme.sim.model_error` is swept over :data:`LEVELS` (the first level of each
is the nominal plant, flown once and shared); each (setting, level, controller, scenario, seed) is
one trial on the vehicle ``paper:<setting>=<level>``. The controllers are told the nominal
vehicle's numbers every time. Per row (setting, level, controller, scenario):

* ``mean_cm`` and its 95 % BCa bootstrap interval (:mod:`pregme.experiments.stats`) of Table I's
  compared error over the trials that ended OK (setpoint: steady-state mean; else mean ‖e‖, cm);
* ``failed`` of ``n``: trials that did not end OK (they are left out of the mean, never hidden);
* ``vs_nominal``: the Wilcoxon signed-rank test of this level against the nominal plant on the same
  seeds (its p-value and median paired difference, cm), the failed pairs left out.

Writes ``mismatch.json`` (the rows, for the report's figure: error and failures against the size
of the mismatch) and ``mismatch.md`` into ``--out``; trials are stored as they finish and a rerun
resumes.
"""

from __future__ import annotations

import functools

import json
import math
from pathlib import Path


from pregme.errors import ConfigError
from pregme.experiments.sweep import describes_flights, flight_description

#: Levels swept per setting (the first: the nominal plant). ``com`` moves the base's centre of mass
#: forward (FRD +x) by the level in m.
LEVELS = {
    "payload": (0.0, 0.25, 0.5, 1.0),
    "arm-mass": (1.0, 1.25, 1.5, 2.0),
    "base-inertia": (1.0, 1.5, 2.0, 3.0),
    "motor-tau": (1.0, 1.5, 2.0, 3.0),
    "com": (0.0, 0.01, 0.02, 0.04),
}
UNITS = {"payload": "kg", "arm-mass": "x", "base-inertia": "x", "motor-tau": "x", "com": "m"}
DEFAULT_CONTROLLERS = ("pregme", "pregme-checked", "gme-linear", "px4", "indi", "pregme-flight")
DEFAULT_SCENARIOS = ("circle", "setpoint")
SEP = "~"  # label = <controller label>~<setting>=<level> (or ~nominal)


def vehicle_suffix(setting: str, level: float) -> str:
    """The model-error part of the vehicle name, ``""`` at the nominal level."""
    if level == LEVELS[setting][0]:
        return ""
    value = f"{level:g},0,0" if setting == "com" else f"{level:g}"
    return f":{setting}={value}"


def trial_vehicle(spec, vehicle: str = "paper") -> str:
    """The simulated vehicle a mismatch trial's label names (on ``vehicle``, default the paper's)."""
    suffix = spec.label.split(SEP, 1)[1]
    return vehicle if suffix == "nominal" else f"{vehicle}:{suffix}"


@describes_flights(lambda spec: flight_description(spec, vehicle=trial_vehicle(spec)))
def mismatch_trial(spec, vehicle: str = "paper"):
    """One trial on the vehicle its label names (module level: picklable for worker processes). The
    nominal plant's flights are the other sections' (pregme.experiments.sweep.shared_flights); on
    another ``vehicle`` (a partial of this function) nothing is shared."""
    from pregme.sim.runner import run_trial

    return run_trial(spec.scenario, spec.controller, seed=spec.seed, duration_s=spec.duration_s,
                     vehicle=trial_vehicle(spec, vehicle), controller_options=dict(spec.controller_options) or None)


def mismatch_specs(controllers, scenarios, n_trials: int, settings=tuple(LEVELS), duration_s=None,
                   levels: dict | None = None) -> list:
    """Every trial of the sweep; the nominal plant once per (controller, scenario, seed). ``levels``:
    the sizes flown per setting (default :data:`LEVELS`; the nominal one is always flown)."""
    levels = levels or LEVELS
    from pregme.experiments.sweep import TrialSpec, evaluation_seeds

    entries = [(c, c, {}) if isinstance(c, str) else tuple(c) for c in controllers]
    suffixes = ["nominal"] + [vehicle_suffix(s, lv)[1:] for s in settings for lv in levels[s]
                              if lv != LEVELS[s][0]]
    return [TrialSpec(sc, ctrl, seed, label=f"{label}{SEP}{suffix}", duration_s=duration_s,
                      controller_options=dict(opts))
            for (label, ctrl, opts) in entries for sc in scenarios for suffix in suffixes
            for seed in evaluation_seeds(n_trials)]


def mismatch_rows(records: list[dict], settings=tuple(LEVELS)) -> list[dict]:
    """The table's rows (module docstring) from the sweep's records."""
    from pregme.experiments.compare import FAILED, compared_error, outcome_counts
    from pregme.experiments.stats import bootstrap_mean_ci, paired_test

    by: dict = {}
    for r in records:
        label, suffix = r["spec"]["label"].split(SEP, 1)
        by.setdefault((label, r["spec"]["scenario"], suffix), {})[r["spec"]["seed"]] = r
    rows = []
    groups = sorted({(label, sc) for (label, sc, _) in by})
    for setting in settings:
        for level in LEVELS[setting]:
            suffix = vehicle_suffix(setting, level)[1:] or "nominal"
            for label, sc in groups:
                trials = by.get((label, sc, suffix))
                if not trials:
                    continue
                seeds = sorted(trials)
                err = [compared_error(trials[s]) for s in seeds]
                ci = bootstrap_mean_ci(err)
                counts = outcome_counts([trials[s] for s in seeds])
                row = {"setting": setting, "level": level, "unit": UNITS[setting], "controller": label,
                       "scenario": sc, "n": len(seeds), "failed": counts.pop(FAILED), "no_value": counts,
                       "mean_cm": ci.mean, "ci_low_cm": ci.low, "ci_high_cm": ci.high,
                       "vs_nominal_p": None, "vs_nominal_median_diff_cm": None}
                nominal = by.get((label, sc, "nominal"), {})
                if suffix != "nominal" and nominal:
                    base = [compared_error(nominal[s]) if s in nominal else math.nan for s in seeds]
                    t = paired_test(err, base)
                    row["vs_nominal_p"] = t.p_value if math.isfinite(t.p_value) else None
                    row["vs_nominal_median_diff_cm"] = t.median_diff if math.isfinite(t.median_diff) else None
                rows.append(row)
    return rows


def _num(x, digits=2) -> str:
    return "–" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def _mean(r: dict) -> str:
    """A row's mean, with its interval where n allows, or why it has none ("did not settle (1 of 1)")."""
    from pregme.experiments.compare import no_value_text
    from pregme.experiments.stats import mean_text

    if r["mean_cm"] is None or not math.isfinite(r["mean_cm"]):
        return no_value_text({"failed": r["failed"], **r.get("no_value", {})}, r["n"])
    valued = r["n"] - r["failed"] - sum(r.get("no_value", {}).values())
    return mean_text(r["mean_cm"], r["ci_low_cm"], r["ci_high_cm"], valued)


def _vs(r: dict) -> str:
    from pregme.experiments.stats import p_text

    if r["vs_nominal_median_diff_cm"] is None:
        return ""
    p = p_text(r["vs_nominal_p"], r["n"])
    return f"{r['vs_nominal_median_diff_cm']:+.2f}" + ("" if p == "—" else f", p {p}")


def mismatch_markdown(rows: list[dict]) -> str:
    """The rows as a Markdown table."""
    lines = ["| setting | level | controller | scenario | mean cm [95 % CI] | failed | vs nominal: Δ cm, p |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['setting']} | {r['level']:g} {r['unit']} | {r['controller']} | {r['scenario']} | "
                     f"{_mean(r)} | {r['failed']} of {r['n']} | {_vs(r)} |")
    return "\n".join(lines) + "\n"


def default_controllers(presets=None) -> list:
    """:data:`DEFAULT_CONTROLLERS` at their defaults, and every shipped tuned preset
    (:func:`pregme.experiments.tune_controller.shipped_presets`) under a label distinct from the
    registered names (:func:`pregme.experiments.ablation.distinct_label`)."""
    from pregme.experiments.ablation import distinct_label

    if presets is None:
        from pregme.experiments.tune_controller import shipped_presets

        presets = shipped_presets()
    return list(DEFAULT_CONTROLLERS) + [(distinct_label(label), ctrl, dict(opts)) for label, ctrl, opts in presets]


def size_text(setting: str, level: float) -> str:
    """``"1 kg"``, ``"2×"`` (a factor on the nominal), ``"0.04 m"``."""
    return f"{level:g}×" if UNITS[setting] == "x" else f"{level:g} {UNITS[setting]}"


def report_markdown(rows: list[dict]) -> str:
    """The report's compact table per scenario: each controller on the nominal plant and at the
    largest level of each setting (mean cm, its change against the nominal plant on the same seeds
    with the Wilcoxon p, failures; where flights failed, the largest level flown without a failure).
    Every level is in the figure and in ``mismatch.md``."""
    out = []
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    settings = list(dict.fromkeys(r["setting"] for r in rows))
    top = {s: max(r["level"] for r in rows if r["setting"] == s) for s in settings}
    by = {(r["scenario"], r["controller"], r["setting"], r["level"]): r for r in rows}
    for sc in scenarios:
        labels = list(dict.fromkeys(r["controller"] for r in rows if r["scenario"] == sc))
        head = ["controller", "nominal plant: mean cm [95 % CI]"] + [
            f"{s} {size_text(s, top[s])}" for s in settings]
        lines = [f"### Model error, {sc}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for label in labels:
            nominal = next((r for r in rows if r["scenario"] == sc and r["controller"] == label
                            and r["level"] == LEVELS[r["setting"]][0]), None)
            cells = [label, "—" if nominal is None else _mean(nominal)
                     + (f", {nominal['failed']} of {nominal['n']} failed" if nominal["failed"] else "")]
            for s in settings:
                r = by.get((sc, label, s, top[s]))
                if r is None:
                    cells.append("—")
                    continue
                text = _mean(r)
                if _vs(r):
                    text += f" ({_vs(r)})"
                if r["failed"]:
                    text += f", **{r['failed']} of {r['n']} failed**"
                    clean = [q for q in rows if q["scenario"] == sc and q["controller"] == label
                             and q["setting"] == s and not q["failed"] and q["level"] < top[s]]
                    if clean:
                        best = max(clean, key=lambda q: q["level"])
                        text += f"; none failed at {size_text(s, best['level'])}: {_num(best['mean_cm'])}"
                cells.append(text)
            lines.append("| " + " | ".join(cells) + " |")
        out.append("\n".join(lines))
    return "\n\n".join(out) + "\n"


def run_mismatch(out_dir, *, controllers=DEFAULT_CONTROLLERS, scenarios=DEFAULT_SCENARIOS, n_trials: int = 5,
                 settings=tuple(LEVELS), duration_s=None, workers=None, backend="process", progress=True,
                 trial_fn=None, levels: dict | None = None, vehicle: str = "paper") -> list:
    """Fly the sweep (resuming stored trials), write ``mismatch.json`` and ``mismatch.md``, return the rows.
    ``trial_fn``: flies one spec (default :func:`mismatch_trial` on ``vehicle``; tests pass a synthetic
    one); ``levels``: the sizes per setting (default :data:`LEVELS`)."""
    from pregme.experiments.sweep import run_sweep

    bad = [s for s in settings if s not in LEVELS]
    if bad:
        raise ConfigError(f"setting={bad[0]!r} is not valid; valid: {', '.join(LEVELS)}")
    specs = mismatch_specs(controllers, scenarios, n_trials, settings, duration_s, levels)
    out_dir = Path(out_dir)
    if trial_fn is None:
        trial_fn = mismatch_trial if vehicle == "paper" else functools.partial(mismatch_trial, vehicle=vehicle)
    records = run_sweep(specs, out_dir, trial_fn=trial_fn, workers=workers, backend=backend,
                        progress=progress, desc="mismatch")
    rows = mismatch_rows(records, settings)
    (out_dir / "mismatch.json").write_text(json.dumps(
        {"levels": {s: list((levels or LEVELS)[s]) for s in settings}, "units": UNITS, "n_trials": n_trials,
         "scenarios": list(scenarios), "rows": rows}, indent=1))
    (out_dir / "mismatch.md").write_text(mismatch_markdown(rows))
    return rows

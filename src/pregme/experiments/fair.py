"""The fair benchmark (issue 12): every tunable controller at its defaults and tuned, side by side.

What it flies: each tunable controller that has a tuned row (a preset shipped in ``presets/tuned/``
or a ``--tuned`` result; :mod:`pregme.experiments.tune_controller`) twice, at its defaults (the
registered name) and tuned (``"<controller> (tuned)"``), in all six scenarios, on the evaluation
seeds ``0 .. n-1`` (never a training seed: tuning used 1 000 000 up). Stored trials of the main
sweep are reused (same scenario, label, seed and options: same trial).

What it reports, per scenario and row:

* **the per-trial value**: the compared error of one flight, cm
  (:func:`pregme.experiments.compare.compared_error`: on setpoint the mean ``‖e‖`` over the settled
  window, the same for every controller; its mean ``‖e‖`` in the scored window otherwise); a flight
  that did not end OK, or did not settle, has none and is counted as such, with its cause;
* **the mean with its 95 % BCa bootstrap interval** over the flights that ended OK
  (:func:`pregme.experiments.stats.bootstrap_mean_ci`) and the failures;
* **paired Wilcoxon signed-rank tests** over the same seeds (:func:`~pregme.experiments.stats.paired_test`):
  each tuned row against its own defaults, and the lowest tuned row against every other tuned row
  of the scenario, Holm-adjusted within each family of comparisons, and PreGME's claims: `pregme (tuned)` against every
  other tuned row in every scenario, Holm-adjusted within the scenario. A pair where either flight
  failed is left out of the test (the failures are in the table).

and the paper's key pair, ``pregme`` against ``px4`` at their defaults, in every scenario (one family,
Holm-adjusted over the scenarios). The report prints every test in one table of Holm-adjusted
p-values, and no p-value or interval below :data:`pregme.experiments.stats.MIN_N` trials.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from pregme.experiments import stats
from pregme.experiments.sweep import TrialSpec, make_specs

SCENARIOS = ("setpoint", "circle", "figure8", "staff", "mixology", "cart")
#: The controller whose claims the benchmark tests: its tuned row against every other tuned row.
CLAIM_CONTROLLER = "pregme"


def fair_controllers(extra: Sequence) -> list:
    """The rows to fly: for every tuner row among ``extra`` (``(label, controller, options)`` with
    ``label == tuned_label(controller, row)``, row tuned or robust), the controller at its defaults
    (once) and the row."""
    from pregme.experiments.tune_controller import row_of_label

    tuned = [c for c in extra if not isinstance(c, str) and (row_of_label(c[0]) or ("",))[0] == c[1]]
    out: list = []
    for entry in tuned:
        out += [entry[1], entry] if entry[1] not in out else [entry]
    return out


def fair_specs(extra: Sequence, n_trials: int, durations: dict, scenarios: Sequence[str] = SCENARIOS
               ) -> list[TrialSpec]:
    """Every (scenario, row, evaluation seed) of the fair benchmark; ``durations``: scenario -> s or None."""
    rows = fair_controllers(extra)
    out: list[TrialSpec] = []
    for s in scenarios:
        out += make_specs([s], rows, n_trials, duration_s=durations.get(s))
    return out


def trial_value(record: dict) -> float:
    """One flight's compared error, cm (module docstring); NaN for a flight without one."""
    from pregme.experiments.compare import compared_error

    return compared_error(record)


def _records_by(records: Sequence[dict]) -> dict[tuple[str, str], list[dict]]:
    out: dict[tuple[str, str], list[dict]] = {}
    for r in records:
        scenario = r["spec"]["scenario"].rsplit("/", 1)[-1].removesuffix(".toml")
        out.setdefault((scenario, r["spec"]["label"]), []).append(r)
    return out


def _per_seed(records: Sequence[dict]) -> dict[tuple[str, str], dict[int, float]]:
    out: dict[tuple[str, str], dict[int, float]] = {}
    for r in records:
        scenario = r["spec"]["scenario"].rsplit("/", 1)[-1].removesuffix(".toml")
        out.setdefault((scenario, r["spec"]["label"]), {})[int(r["spec"]["seed"])] = trial_value(r)
    return out


def _paired(a: dict[int, float], b: dict[int, float]) -> stats.PairedTest:
    seeds = sorted(set(a) & set(b))
    return stats.paired_test([a[s] for s in seeds], [b[s] for s in seeds])


def fair_results(records: Sequence[dict], extra: Sequence, scenarios: Sequence[str] = SCENARIOS) -> dict:
    """Rows (mean, CI, failures per scenario and label) and the paired tests (module docstring)."""
    from pregme.experiments.tune_controller import ROWS, tuned_label

    from pregme.experiments.compare import FAILED, causes_text, outcome_counts

    per = _per_seed(records)
    by = _records_by(records)
    rows_of = fair_controllers(extra)
    labels = [c if isinstance(c, str) else c[0] for c in rows_of]
    controllers = [c for c in rows_of if isinstance(c, str)]
    rows, vs_default, ranking = [], [], []
    for s in scenarios:
        for label in labels:
            vals = per.get((s, label), {})
            if not vals:
                continue
            x = np.array([vals[k] for k in sorted(vals)], dtype=float)
            ci = stats.bootstrap_mean_ci(x[np.isfinite(x)])
            counts = outcome_counts(by[(s, label)])
            rows.append({"scenario": s, "label": label, "trials": int(x.size),
                         "failed": counts.pop(FAILED), "no_value": counts, "causes": causes_text(by[(s, label)]),
                         "seeds": sorted(vals), "mean_cm": ci.mean, "ci_low_cm": ci.low, "ci_high_cm": ci.high})
        tests = [(c, row, _paired(per[(s, tuned_label(c, row))], per[(s, c)])) for c in controllers for row in ROWS
                 if (s, c) in per and (s, tuned_label(c, row)) in per]
        adjusted = stats.holm([t.p_value for _, _, t in tests]) if tests else []
        for (c, row, t), p in zip(tests, adjusted):
            vs_default.append({"scenario": s, "a": tuned_label(c, row), "b": c, "test": t, "p_holm": float(p)})
        tuned = {tuned_label(c): per[(s, tuned_label(c))] for c in controllers if (s, tuned_label(c)) in per}
        if len(tuned) >= 2:
            means = {k: _ok_mean(v) for k, v in tuned.items()}
            fails = {k: sum(not math.isfinite(x) for x in v.values()) for k, v in tuned.items()}
            best = min(tuned, key=lambda k: (fails[k], means[k] if math.isfinite(means[k]) else math.inf))
            others = [k for k in tuned if k != best]
            tests = [_paired(tuned[best], tuned[k]) for k in others]
            adjusted = stats.holm([t.p_value for t in tests])
            for k, t, p in zip(others, tests, adjusted):
                ranking.append({"scenario": s, "a": best, "b": k, "test": t, "p_holm": float(p)})
    claims = []
    ref = tuned_label(CLAIM_CONTROLLER)
    for s in scenarios:
        if (s, ref) not in per:
            continue
        for c in controllers:
            if c != CLAIM_CONTROLLER and (s, tuned_label(c)) in per:
                claims.append({"scenario": s, "a": ref, "b": tuned_label(c),
                               "test": _paired(per[(s, ref)], per[(s, tuned_label(c))]),
                               "failed": (sum(not math.isfinite(x) for x in per[(s, ref)].values()),
                                          sum(not math.isfinite(x) for x in per[(s, tuned_label(c))].values()))})
    for s in scenarios:  # Holm within each scenario, as the other families
        family = [c for c in claims if c["scenario"] == s]
        for c, p in zip(family, stats.holm([c["test"].p_value for c in family]) if family else []):
            c["p_holm"] = float(p)
    key_pair = [{"scenario": s, "a": CLAIM_CONTROLLER, "b": "px4", "test": _paired(per[(s, CLAIM_CONTROLLER)],
                                                                                per[(s, "px4")])}
                for s in scenarios if (s, CLAIM_CONTROLLER) in per and (s, "px4") in per]
    for c, p in zip(key_pair, stats.holm([c["test"].p_value for c in key_pair]) if key_pair else []):
        c["p_holm"] = float(p)  # one family over the scenarios
    return {"rows": rows, "vs_default": vs_default, "ranking": ranking, "claims": claims, "key_pair": key_pair}


def _ok_mean(v: dict[int, float]) -> float:
    x = np.array([y for y in v.values() if math.isfinite(y)])
    return float(x.mean()) if x.size else math.nan


def _sentence(c: dict) -> str:
    text = c["test"].sentence(c["a"], c["b"], p_value=c["p_holm"])
    return text + (" (Holm-adjusted)" if c["test"].n else "; the failures are in the table")


#: Why a row fails a scenario, as measured on the evaluation seeds (``python benchmarks/peer_failures.py
#: --cases SCENARIO:CONTROLLER --seeds 2 [--tuned]``); printed under the table wherever that row fails there.
FAILURE_REASONS: dict[tuple[str, str], str] = {
    ("cart", "px4"): "the rotors reach their limits 1.7-4.3 s into the pull; the error along the pull then grows "
                     "to 55-150 cm while the vehicle sinks, until the tilt passes 80° (a slow divergence at the "
                     "rotor limits, not an oscillation)",
    ("cart", "indi"): "as px4: the rotors at their limits early in the pull, then a slow divergence past 80° of tilt",
    ("cart", "baseline-2"): "as px4: the rotors at their limits early in the pull, then a slow divergence past 80° "
                            "of tilt (without ESO compensation nothing takes up the cart's pull)",
    ("setpoint", "baseline-2 (tuned)"): "it never settles: without ESO compensation the arm's static load leaves a "
                                        "steady 16 cm offset in y, outside the 5 cm band (the flight itself ends OK)",
    ("mixology", "baseline-2 (tuned)"): "the same 13 cm steady offset in y keeps the gripper 0.13 m from the shaker's "
                                        "grasp point at the scripted grasp (valid: <= 0.05 m)",
    ("cart", "baseline-2 (tuned)"): "the same 12-13 cm steady offset in y keeps the gripper 0.12-0.13 m from the "
                                    "cart's grasp point at the scripted grasp (valid: <= 0.05 m)",
    ("cart", "baseline-3 (tuned)"): "the rotors reach their limits at t = 10.9 s of the pull (84-90 % of the last "
                                    "second at a limit) and the tilt diverges past 80° at 11.7 s",
}


def failure_lines(rows: Sequence[dict]) -> list[str]:
    """One line per (scenario, row) with failed flights: its measured reason, or how to measure it."""
    out = []
    for r in rows:
        unsettled = sum((r.get("no_value") or {}).values())
        if not r["failed"] and not unsettled:
            continue
        why = FAILURE_REASONS.get((r["scenario"], r["label"]))
        what = ", ".join(part for part in [f"{r['failed']} of {r['trials']} failed" if r["failed"] else ""]
                         + [f"{k} of {r['trials']} {w}" for w, k in (r.get("no_value") or {}).items() if k] if part)
        measured = r.get("causes") or ""
        how = ("reason not measured here (`python benchmarks/peer_failures.py --cases "
               f"{r['scenario']}:{r['label'].removesuffix(' (tuned)')} --seeds 2"
               + (" --tuned" if r["label"].endswith(" (tuned)") else "") + "`)")
        out.append(f"- {r['label']} on {r['scenario']} ({what}): " + ("; ".join(
            x for x in (measured, why) if x) or how) + ".")
    return out


def fair_markdown(results: dict, *, n_trials: int, quick: bool) -> str:
    """The section's text: the table, then every ranking sentence with its test."""
    rows = results["rows"]
    if not rows:
        return ("No tuned row was flown: no preset is shipped in `presets/tuned/` and none was given with "
                "`--tuned`.")
    seeds = sorted({s for r in rows for s in r["seeds"]})
    lines = [
        f"Every tunable controller with a tuned preset, at its defaults and tuned (`pregme tune --controller NAME`: "
        f"the same CMA-ES, objective and budget for all, on training seeds from 1,000,000 up; provenance in "
        f"`presets/tuned/<controller>.json`), flown on the evaluation seeds {seeds[0]}–{seeds[-1]} "
        f"({len(rows)} rows, {sum(r['trials'] for r in rows)} trials"
        + (", quick: shortened flights, indicative only" if quick else "") + "). "
        "Value per flight: the compared error, cm: on setpoint the mean ‖e‖ over the settled window (the same "
        "fixed window for every controller; a flight that never enters the 5 cm band *did not settle* and has "
        "none), otherwise the mean ‖e‖ over the scored window. Mean over the flights with a value, with its "
        "95 % BCa bootstrap interval from 5 flights on; failed flights are counted, not averaged. The shipped presets predate the two rows "
        "(`pregme tune --row tuned|robust`, the same gate for every controller): the PreGME family's were tuned "
        "behind the extended checker (`pregme.control.certify`), a restriction the peers did not have "
        "(docs/fair-benchmark.md).", "",
        "| scenario | controller | mean cm [95 % CI] | failed |", "|---|---|---|---|"]
    for r in rows:
        from pregme.experiments.compare import no_value_text

        ci = (stats.mean_text(r["mean_cm"], r["ci_low_cm"], r["ci_high_cm"], r["trials"] - r["failed"]
                              - sum((r.get("no_value") or {}).values()))
              if math.isfinite(r["mean_cm"]) else
              no_value_text({"failed": r["failed"], **(r.get("no_value") or {})}, r["trials"]))
        lines.append(f"| {r['scenario']} | {r['label']} | {ci} | {r['failed']} of {r['trials']} |")
    failures = failure_lines(rows)
    if failures:
        lines += ["", "**Why a row fails** (measured on the evaluation seeds):", ""] + failures
    from pregme.experiments.compare import tests_markdown

    families = ([dict(c, family="lowest tuned row vs the others") for c in results["ranking"]]
                + [dict(c, family=f"{CLAIM_CONTROLLER} (tuned) vs the others") for c in results.get("claims", [])]
                + [dict(c, family="tuned vs its defaults") for c in results["vs_default"]]
                + [dict(c, family="pregme vs px4") for c in results.get("key_pair", [])])
    table = tests_markdown(families)
    fold = table.startswith("|")  # the report folds the long table (report.html's +++); one line stays open
    lines += ["", "**Paired tests** (Wilcoxon signed-rank over the seeds where both flew; Holm-adjusted within each "
              "family and scenario; flights without a value are left out of the pairs and counted in the table "
              "above). `pregme vs px4`: the paper's key pair, each at its defaults, in every scenario.", ""]
    lines += (["+++ Every paired test (Holm-adjusted p)", "", table, "+++"] if fold else [table])
    return "\n".join(lines) + "\n"


def results_json(results: dict) -> dict:
    """``results`` with each test as plain numbers (for ``fair.json``)."""
    def test(c):
        t = c["test"]
        return {"scenario": c["scenario"], "a": c["a"], "b": c["b"], "n": t.n, "n_dropped": t.n_dropped,
                "median_diff_cm": t.median_diff, "mean_diff_cm": t.mean_diff, "p": t.p_value, "p_holm": c["p_holm"],
                "sentence": _sentence(c)}

    return {"rows": results["rows"], "vs_default": [test(c) for c in results["vs_default"]],
            "ranking": [test(c) for c in results["ranking"]],
            "claims": [{**test(c), "failed": list(c["failed"])} for c in results.get("claims", [])],
            "key_pair": [test(c) for c in results.get("key_pair", [])]}


def ranking_tests_text(records: Sequence[dict], scenario: str, order: Sequence[str]) -> str:
    """The paired tests behind a ranking ``order`` (best first) of one scenario: each neighbour pair,
    Wilcoxon over the seeds both flew, Holm-adjusted over the pairs; "" when fewer than two rows; one
    line instead of any test when the pairs are fewer than :data:`pregme.experiments.stats.MIN_N`."""
    per = _per_seed(records)
    pairs = [(a, b) for a, b in zip(order, order[1:]) if (scenario, a) in per and (scenario, b) in per]
    if not pairs:
        return ""
    tests = [_paired(per[(scenario, a)], per[(scenario, b)]) for a, b in pairs]
    most = max(t.n for t in tests)
    if most < stats.MIN_N:
        return f"Paired tests: {stats.too_few_text(most)}."
    adjusted = stats.holm([t.p_value for t in tests])
    parts = []
    for (a, b), t, p in zip(pairs, tests, adjusted):
        if t.n < stats.MIN_N:
            parts.append(f"{a} vs {b}: n = {t.n}, no test")
            continue
        verdict = "significant" if t.significant() and math.isfinite(p) and p < stats.ALPHA else "not significant"
        parts.append(f"{a} vs {b}: p = {p:.3g}, n = {t.n}, {verdict}")
    return ("Paired Wilcoxon signed-rank over seeds per neighbour pair, Holm-adjusted: " + "; ".join(parts) + ".")

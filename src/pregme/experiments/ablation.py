"""What each part of PreGME buys, at equal tuning (issue 12 item 3): one-switch ablations.

The full controller is PreGME at its **base values**: the tuned ``pregme`` preset shipped by
``pregme tune --controller pregme`` (:func:`pregme.experiments.tune_controller.shipped_presets`),
or, when none is shipped, the defaults (the paper preset); the table says which. Each ablation is
the same values with one part taken away (:data:`pregme.controllers.pregme.ABLATION_SWITCHES`):

* ``pregme~linear-gain``: the observers' fixed linear gain instead of the variable one;
* ``pregme~no-preset``: no preset error trajectory (β ≡ 0);
* ``pregme~no-eso``: no ESO compensation (Δ̂ ≡ 0 in the laws);
* ``pregme~no-envelope``: the envelope does not bound the preset rate c (``envelope_shaping``).

Where a variant's registered controller has its own tuned preset shipped (``gme-linear``,
``baseline-3``, ``baseline-2``), that row is flown too: the switch at its own best values.

Every row flies the same scenarios (:data:`SCENARIOS`: the paper's six, the two that start 0.3 m
off the reference and the unannounced payload grab) on the same evaluation seeds. Per (scenario,
row): Table I's compared error (:func:`pregme.experiments.compare.compared_error`), its mean with
the 95 % BCa interval, the failures, and the Wilcoxon signed-rank test against the full controller
on the seeds both flew (failed pairs left out, failures counted apart). The p-values of the table
are Holm-adjusted together (one family). The overall row per variant pools every (scenario, seed)
pair: the test is on the log of the error ratio (scale-free across scenarios), its median shown as
a percentage change; the overall tests are Holm-adjusted as a second family.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pregme.experiments.compare import FAILED, causes_text, no_value_text, outcome_counts, per_seed
from pregme.experiments.stats import (ALPHA, MIN_N, bootstrap_mean_ci, holm, mean_text, p_text, paired_test,
                                      too_few_text)

#: The paper's six experiments, then the cases where the parts should matter.
SCENARIOS = ("setpoint", "circle", "figure8", "staff", "mixology", "cart", "circle-offset", "figure8-offset",
             "grab")
#: The scenario each added one is built on (reproduce flies it only where its parent is flown).
PARENT = {"circle-offset": "circle", "figure8-offset": "figure8", "grab": "circle"}
FULL = "pregme"
#: The registered controllers that are a variant of PreGME and may ship their own tuned preset.
OWN_TUNED = ("gme-linear", "baseline-3", "baseline-2")
OWN_TUNED_PART = "own tuned preset"


@dataclass(frozen=True)
class Base:
    """The full controller's values: ``options`` for the ``pregme`` factory, and where they come from."""

    options: dict
    source: str
    tuned: bool
    label: str = "pregme"  # the full controller's row; every variant's label starts with it


@dataclass(frozen=True)
class Entry:
    """One row of the ablation: ``label`` flies registered ``controller`` with ``options``."""

    label: str
    controller: str
    options: dict
    part: str  # what it takes away ("" for the full controller); "own tuned preset" rows say so

    def as_controller(self) -> tuple[str, str, dict]:
        return (self.label, self.controller, dict(self.options))


def _presets_by_controller(presets) -> dict[str, tuple[str, str, dict]]:
    if presets is None:
        from pregme.experiments.tune_controller import shipped_presets

        presets = shipped_presets()
    return {p[1]: p for p in presets}


def distinct_label(label: str) -> str:
    """A shipped preset's label, made distinct from every registered controller's name (a preset
    labelled as a registered controller would otherwise share its rows)."""
    from pregme.controllers.registry import CONTROLLERS

    return f"{label}-shipped" if label in CONTROLLERS else label


def base_values(presets=None) -> Base:
    """The tuned ``pregme`` preset when one is shipped (``presets``: ``(label, controller, options)``
    as :func:`~pregme.experiments.tune_controller.shipped_presets` gives; default: those shipped), else
    the defaults."""
    by = _presets_by_controller(presets)
    if FULL in by:
        label, _, options = by[FULL]
        return Base(dict(options), f"the tuned preset `{distinct_label(label)}` (`pregme tune --controller pregme`, "
                                   "shipped)", True, distinct_label(label))
    return Base({}, "the defaults (paper preset): **no tuned `pregme` preset is shipped**, so the ablation "
                    "is not at equal tuning", False)


def entries(presets=None, base: Base | None = None) -> list[Entry]:
    """The full controller (at ``base``, default :func:`base_values`), its one-switch variants, and the
    variants' own tuned rows where shipped."""
    from pregme.controllers.pregme import ABLATION_SWITCHES

    base = base or base_values(presets)
    out = [Entry(base.label, "pregme", dict(base.options), "")]
    for suffix, (part, switch) in ABLATION_SWITCHES.items():  # a variant carries its base's full label
        out.append(Entry(f"{base.label}~{suffix}", "pregme", {**base.options, **switch}, part))
    by = _presets_by_controller(presets)
    for name in OWN_TUNED:
        if name in by:
            label, ctrl, options = by[name]
            out.append(Entry(distinct_label(label), ctrl, dict(options), f"{name} at its {OWN_TUNED_PART}"))
    return out


def ablation_specs(rows: Sequence[Entry], scenarios: Sequence[str], n_trials: int,
                   duration_s: Callable[[str], float | None] | None = None) -> list:
    """Every trial: each row on each scenario on evaluation seeds ``0 .. n_trials-1``."""
    from pregme.experiments.sweep import make_specs

    out = []
    for sc in scenarios:
        out += make_specs([sc], [e.as_controller() for e in rows], n_trials,
                          duration_s=duration_s(sc) if duration_s else None)
    return out


def _violations(record: dict) -> float:
    """Envelope violations of one trial that flew (fraction of samples, position or attitude), else NaN."""
    v = (record.get("metrics") or {}).get("envelope_violation_frac") if record["status"] == "OK" else None
    return math.nan if v is None else float(v)


def _mean_pct(values) -> float | None:
    finite = [v for v in values if math.isfinite(v)]
    return 100.0 * sum(finite) / len(finite) if finite else None


def _log_ratio(a: float, b: float) -> float:
    return math.log(a / b) if (math.isfinite(a) and math.isfinite(b) and a > 0 and b > 0) else math.nan


def ablation_rows(records: Sequence[dict], rows: Sequence[Entry] | None = None) -> dict:
    """``{"cells": [...], "overall": [...]}`` (module docstring) from the sweep's records.

    A cell: scenario, label, part, n, failed, mean_cm, ci_low_cm, ci_high_cm, and against the
    full controller (None for the full one itself): pairs, median_diff_cm, change_pct (of the
    means), p, p_holm, significant. An overall row: label, part, pairs, failed, n, median_change_pct
    (the median paired ratio − 1), p, p_holm, significant."""
    full_label = next((e.label for e in rows if not e.part), FULL) if rows else FULL
    data = per_seed(records)
    viol = per_seed(records, _violations)
    recs: dict[tuple[str, str], list[dict]] = {}
    for r in records:
        recs.setdefault((Path(r["spec"]["scenario"]).stem, r["spec"]["label"]), []).append(r)
    labels = [e.label for e in rows] if rows else list(dict.fromkeys(lbl for _, lbl in data))
    parts = {e.label: e.part for e in rows} if rows else {}
    scenarios = list(dict.fromkeys(sc for sc, _ in data))
    cells, tested = [], []
    pooled: dict[str, tuple[list, list]] = {}
    for sc in scenarios:
        full = data.get((sc, full_label), {})
        for label in labels:
            by_seed = data.get((sc, label))
            if not by_seed:
                continue
            seeds = sorted(by_seed)
            ci = bootstrap_mean_ci([by_seed[s] for s in seeds])
            counts = outcome_counts(recs.get((sc, label), []))
            cell = {"scenario": sc, "label": label, "part": parts.get(label, ""), "n": len(seeds),
                    "failed": counts.pop(FAILED), "no_value": counts, "causes": causes_text(recs.get((sc, label), [])),
                    "mean_cm": ci.mean, "ci_low_cm": ci.low, "ci_high_cm": ci.high,
                    "violations_pct": _mean_pct(viol.get((sc, label), {}).values()),
                    "pairs": None, "median_diff_cm": None, "change_pct": None, "p": None, "p_holm": None,
                    "significant": None}
            if label != full_label and full:
                common = [s for s in seeds if s in full]
                t = paired_test([by_seed[s] for s in common], [full[s] for s in common])
                full_mean = bootstrap_mean_ci([full[s] for s in common]).mean if common else math.nan
                cell.update(pairs=t.n, median_diff_cm=_finite(t.median_diff), p=_finite(t.p_value),
                            change_pct=_finite(100.0 * (ci.mean / full_mean - 1.0))
                            if math.isfinite(ci.mean) and math.isfinite(full_mean) and full_mean > 0 else None)
                tested.append(cell)
                a, b = pooled.setdefault(label, ([], []))
                for s in common:
                    a.append(_log_ratio(by_seed[s], full[s]))
                    b.append(0.0)
            cells.append(cell)
    _adjust(tested)
    overall = []
    for label in labels:
        if label == full_label or label not in pooled:
            continue
        a, b = pooled[label]
        t = paired_test(a, b)
        changed = [x for x in a if math.isfinite(x) and x != 0.0]
        mine = [c for c in cells if c["label"] == label]
        flights = [v for (sc, lbl), by_seed in viol.items() if lbl == label for v in by_seed.values()]
        overall.append({"label": label, "full": full_label, "part": parts.get(label, ""), "pairs": t.n,
                        "failed": sum(c["failed"] for c in mine), "n": sum(c["n"] for c in mine),
                        "no_value": {w: sum(c["no_value"][w] for c in mine) for w in mine[0]["no_value"]},
                        "median_change_pct": _finite(100.0 * (math.exp(t.median_diff) - 1.0))
                        if math.isfinite(t.median_diff) else None,
                        "changed_pairs": len(changed),
                        "median_change_changed_pct": _finite(100.0 * (math.exp(float(np.median(changed))) - 1.0))
                        if changed else None,
                        "violations_pct": _mean_pct(flights),
                        "p": _finite(t.p_value), "p_holm": None, "significant": None,
                        "smallest_possible_p": t.smallest_possible_p})
    _adjust(overall)
    full_failed = sum(c["failed"] for c in cells if c["label"] == full_label)
    full_viol = [v for (sc, lbl), by_seed in viol.items() if lbl == full_label for v in by_seed.values()]
    return {"cells": cells, "overall": overall, "full_failed": full_failed, "full_violations_pct": _mean_pct(full_viol),
            "full_n": sum(c["n"] for c in cells if c["label"] == full_label), "full_label": full_label}


def _finite(x: float) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


def _adjust(rows: list[dict]) -> None:
    """Holm-adjust the ``p`` of ``rows`` together, in place (None stays None)."""
    p = [r["p"] if r["p"] is not None else math.nan for r in rows]
    if not rows:
        return
    for r, ph in zip(rows, holm(p)):
        r["p_holm"] = _finite(float(ph))
        r["significant"] = bool(r["p_holm"] is not None and r["p_holm"] < ALPHA)


def _num(x, digits: int = 2) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def _smallest_holm_p(n_pairs: int, m: int) -> float:
    """The smallest Holm-adjusted two-sided p that ``n_pairs`` pairs can reach in a family of ``m``."""
    return min(1.0, m * 2.0 / 2.0 ** n_pairs) if n_pairs else 1.0


def _outcome_text(c: dict) -> str:
    """A cell's flights without a value: "1 of 2 failed (tilt limit at 5.5 s (seed 1))", "2 of 2 did not settle"."""
    parts = [f"{c['failed']} of {c['n']} failed" + (f" ({c['causes']})" if c.get("causes") else "")] if c["failed"] else []
    parts += [f"{k} of {c['n']} {why}" for why, k in (c.get("no_value") or {}).items() if k]
    return "; ".join(parts) or "0"


def cells_markdown(result: dict) -> str:
    """Every cell as a long table (mean [95 % CI] where n allows, flights without a value and why,
    envelope violations, Δ against the full controller, p and Holm p over the table's cells where
    n allows), then what the seed count allows."""
    full = result.get("full_label", FULL)
    lines = [f"| scenario | row | mean cm [95 % CI] | failed / no value | envelope violations | vs {full}: median Δ cm | "
             "change of mean | p | Holm p |", "|---|---|---|---|---|---|---|---|---|"]
    tested = [c for c in result["cells"] if c["p"] is not None]
    for c in result["cells"]:
        valued = c["n"] - c["failed"] - sum((c.get("no_value") or {}).values())
        ci = (mean_text(c["mean_cm"], c["ci_low_cm"], c["ci_high_cm"], valued) if c["mean_cm"] is not None
              and math.isfinite(c["mean_cm"]) else no_value_text({"failed": c["failed"], **c.get("no_value", {})},
                                                                 c["n"]))
        change = "" if c["change_pct"] is None else f"{c['change_pct']:+.0f} %"
        pairs = c["pairs"] or 0
        sig = "" if c["p_holm"] is None or pairs < MIN_N else (" **significant**" if c["significant"] else " n.s.")
        viol = "—" if c.get("violations_pct") is None else f"{c['violations_pct']:.2f} %"
        lines.append(f"| {c['scenario']} | {c['label']} | {ci} | {_outcome_text(c)} | {viol} | "
                     f"{'' if c['label'] == full else _num(c['median_diff_cm'])} | {change} | {p_text(c['p'], pairs)} | "
                     f"{p_text(c['p_holm'], pairs)}{sig} |")
    out = "\n".join(lines) + "\n"
    if tested:
        pairs = min(c["pairs"] or 0 for c in tested)
        if pairs < MIN_N:
            out += f"\nPer cell: {too_few_text(pairs)}. The pooled rows above carry the verdicts.\n"
        else:
            floor = _smallest_holm_p(pairs, len(tested))
            if floor >= ALPHA:
                out += (f"\nWith {pairs} pairs per cell and {len(tested)} cells in the family, no cell can reach a "
                        f"Holm-adjusted p below {floor:.2g}: \"n.s.\" here is the seed count, not the data. The "
                        "pooled rows above carry the verdicts.\n")
    return out


def overall_markdown(result: dict) -> str:
    """One row per variant: what taking its part away does over every scenario and seed."""
    lines = ["| row | part taken away | pairs (differing) | failed / no value | median change of the error (over the "
             "differing pairs) | envelope violations | p | Holm p | verdict |", "|---|---|---|---|---|---|---|---|---|"]
    for r in result["overall"]:
        change = "—" if r["median_change_pct"] is None else f"{r['median_change_pct']:+.1f} %"
        if r.get("median_change_changed_pct") is not None and r["changed_pairs"] < r["pairs"]:
            change += f" ({r['median_change_changed_pct']:+.1f} %)"
        viol = "—" if r.get("violations_pct") is None else f"{r['violations_pct']:.2f} %"
        lines.append(f"| {r['label']} | {r['part']} | {r['pairs']} ({r.get('changed_pairs', r['pairs'])}) | "
                     f"{_outcome_text(r)} | {change} | {viol} | {p_text(r['p'], r['pairs'])} | "
                     f"{p_text(r['p_holm'], r['pairs'])} | {verdict(r)} |")
    return "\n".join(lines) + "\n"


def verdict(r: dict) -> str:
    """A plain sentence for an overall row: does the part pay off, cost, or not differ. The direction
    of a significant test is that of the pairs that differ (the signed-rank test drops the others)."""
    if r["pairs"] == 0:
        return "no pair flew" + (f"; {r['failed']} flights failed" if r["failed"] else "")
    if r.get("changed_pairs") == 0:
        return "identical flights: the part never acted"
    if r["pairs"] < MIN_N:
        return too_few_text(r["pairs"])
    if not r["significant"]:
        few = (f"; {r['pairs']} pairs cannot reach p < {ALPHA:g}" if r["smallest_possible_p"] >= ALPHA else "")
        return "not significant" + few
    direction = r.get("median_change_changed_pct")
    direction = r["median_change_pct"] if direction is None else direction
    if r.get("part", "").endswith(OWN_TUNED_PART):  # a whole controller at its own values, not one part
        return f"{r.get('full', FULL)} lower" if direction > 0 else f"{r['label']} lower"
    lost = f"; but {r['failed']} of {r['n']} flights failed without it" if r.get("failed") else ""
    return ("the part pays off (error higher without it)" if direction > 0
            else "the part costs (error lower without it)" + lost)


def summary_sentences(result: dict, base: Base) -> list[str]:
    """The findings in words, each backed by the overall test it names."""
    viol = result.get("full_violations_pct")
    out = [f"Base values: {base.source}." + ("" if viol is None else
                                             f" The full controller's envelope violations: {viol:.2f} % of samples.")]
    for r in result["overall"]:
        change = "—" if r["median_change_pct"] is None else f"{r['median_change_pct']:+.1f} %"
        if r.get("median_change_changed_pct") is not None and r["changed_pairs"] < r["pairs"]:
            change += (f" over all {r['pairs']} paired flights, {r['median_change_changed_pct']:+.1f} % over the "
                       f"{r['changed_pairs']} that differ")
        else:
            change += f" over {r['pairs']} paired flights"
        fails = (f"; {r['failed']} of {r['n']} of its flights failed (not in the pairs)"
                 if r["failed"] and "failed without it" not in verdict(r) else "")
        out.append(f"**{r['label']}** ({r['part']}): median error change {change}, Holm p = "
                   f"{p_text(r['p_holm'], r['pairs'])}: {verdict(r)}{fails}.")
    if result["full_failed"]:
        out.append(f"The full controller itself failed {result['full_failed']} of {result['full_n']} flights "
                   "(left out of every pair).")
    return out


def run_ablation(out_dir, *, n_trials: int = 10, scenarios: Sequence[str] = SCENARIOS, presets=None,
                 base: Base | None = None,
                 duration_s: Callable[[str], float | None] | None = None, trial_fn: Callable | None = None,
                 workers=None, backend: str = "process", progress: bool = True) -> tuple[dict, Base, list[Entry]]:
    """Fly the ablation (resuming stored trials under ``out_dir``), write ``ablation.json`` and
    ``ablation.md``; return the result, the base values and the rows (``base``: other base values
    than :func:`base_values`, e.g. a hand-tuned preset)."""
    from pregme.experiments.sweep import run_sweep

    base = base or base_values(presets)
    rows = entries(presets, base)
    specs = ablation_specs(rows, scenarios, n_trials, duration_s)
    out_dir = Path(out_dir)
    records = run_sweep(specs, out_dir, trial_fn=trial_fn, workers=workers, backend=backend, progress=progress,
                        desc="ablation")
    result = ablation_rows(records, rows)
    (out_dir / "ablation.json").write_text(json.dumps(
        {"base": base.source, "base_tuned": base.tuned, "n_trials": n_trials, "scenarios": list(scenarios),
         "rows": [{"label": e.label, "controller": e.controller, "options": e.options, "part": e.part}
                  for e in rows], **result}, indent=1, default=_jsonable))
    (out_dir / "ablation.md").write_text(overall_markdown(result) + "\n" + cells_markdown(result))
    return result, base, rows


def _jsonable(x: Any):
    if isinstance(x, tuple):
        return list(x)
    return float(x)

"""Controllers compared over the same seeds: the mean of each with its 95 % interval, and rankings
whose every step is a paired test (for the tables and sentences of the report).

* :func:`compared_error`: the compared error of one stored trial, cm, the one rule of every
  comparison we make (fair benchmark, ablation, model error, tests, rankings): on a scenario with a
  settled window (setpoint) the mean ‖e‖ over that fixed window, the same for every controller
  (:mod:`pregme.metrics`, ``settled_mean_err_cm``); otherwise the mean ‖e‖ over the scored window.
  NaN for a trial that did not end OK, did not settle, or did not fly the settled window; so it is
  left out of every mean and pair, and :func:`outcome` says which of those it was (every table
  prints that word instead of a number). The paper's own setpoint statistic (the mean after each
  controller's own entry into the band) appears only beside the paper's Table I numbers.
* :func:`summary_rows`: per (scenario, label) the mean, its BCa bootstrap interval and the failures
  (:func:`pregme.experiments.stats.bootstrap_mean_ci`).
* :func:`rank`: the labels of one scenario ordered by mean, and a Wilcoxon signed-rank test
  (:func:`pregme.experiments.stats.paired_test`) between each neighbour pair in that order, on
  the seeds both flew; the p-values of one ranking are Holm-adjusted together
  (:func:`pregme.experiments.stats.holm`), and each step's sentence says whether the difference is
  significant at 5 %. A ranking that the tests do not support is printed as such, never as an order.
"""

from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass
from pathlib import Path

from pregme.experiments.stats import ALPHA, MeanCI, PairedTest, bootstrap_mean_ci, holm, paired_test

#: How a trial without a compared error ended, as every table prints it.
FAILED = "failed"
DID_NOT_SETTLE = "did not settle"
NOT_FLOWN = "needs a full run"  # the flight ended before the settled window (a quick run)
STALE = "stored by older code"  # a record without the settled metrics, on a scenario that has them


@functools.lru_cache(maxsize=64)
def has_settled_window(scenario: str) -> bool:
    """Whether ``scenario`` (a name or TOML path) defines a settled window (False if it cannot be loaded)."""
    from pregme.errors import ConfigError
    from pregme.scenarios import load_scenario

    try:
        return load_scenario(scenario).settled_from_s is not None
    except (ConfigError, OSError):
        return False


def outcome(record: dict) -> str:
    """``""`` when the trial has a compared error, else why not: :data:`FAILED`,
    :data:`DID_NOT_SETTLE`, :data:`NOT_FLOWN` or :data:`STALE`."""
    if record["status"] != "OK":
        return FAILED
    metrics = record.get("metrics") or {}
    if "settled_status" not in metrics and has_settled_window(record["spec"]["scenario"]):
        return STALE  # never its whole-window mean in place of the settled one
    status = metrics.get("settled_status")
    if status == "did not settle":
        return DID_NOT_SETTLE
    if status == "not flown":
        return NOT_FLOWN
    return ""


def compared_error(record: dict) -> float:
    """The compared error of one trial record, cm (module docstring); NaN when :func:`outcome` is not ``""``."""
    if outcome(record):
        return math.nan
    m = record.get("metrics") or {}
    value = m.get("settled_mean_err_cm") if m.get("settled_status") else m.get("mean_err_cm")
    return math.nan if value is None else float(value)


def outcome_counts(records) -> dict[str, int]:
    """``{FAILED: n, DID_NOT_SETTLE: n, NOT_FLOWN: n, STALE: n}`` over ``records`` (zeros included)."""
    counts = {FAILED: 0, DID_NOT_SETTLE: 0, NOT_FLOWN: 0, STALE: 0}
    for r in records:
        why = outcome(r)
        if why:
            counts[why] += 1
    return counts


def no_value_text(counts: dict[str, int], n: int) -> str:
    """What a cell without a mean says: "did not settle (2 of 2)", "failed (1 of 2), did not settle (1 of 2)"."""
    parts = [f"{why} ({k} of {n})" for why, k in counts.items() if k]
    return ", ".join(parts) or "—"


def per_seed(records, value=compared_error) -> dict[tuple[str, str], dict[int, float]]:
    """``{(scenario, label): {seed: value}}`` of the stored trial records."""
    out: dict = {}
    for r in records:
        spec = r["spec"]
        out.setdefault((Path(spec["scenario"]).stem, spec["label"]), {})[int(spec["seed"])] = value(r)
    return out


@dataclass(frozen=True)
class Row:
    """One controller on one scenario: ``ci`` of the trials that flew, ``failed`` of ``n``."""

    scenario: str
    label: str
    ci: MeanCI
    failed: int
    n: int


def summary_rows(records, value=compared_error) -> list[Row]:
    """Mean, 95 % interval and failures per (scenario, label), in the order first seen."""
    rows = []
    for (scenario, label), by_seed in per_seed(records, value).items():
        values = [by_seed[s] for s in sorted(by_seed)]
        ci = bootstrap_mean_ci(values)
        rows.append(Row(scenario, label, ci, failed=ci.n_dropped, n=len(values)))
    return rows


@dataclass(frozen=True)
class Step:
    """One step of a ranking: ``better`` (the lower mean) against ``worse``."""

    better: str
    worse: str
    test: PairedTest
    p_holm: float

    @property
    def significant(self) -> bool:
        return math.isfinite(self.p_holm) and self.p_holm < ALPHA

    def sentence(self, unit: str = "cm") -> str:
        return self.test.sentence(self.better, self.worse, unit=unit, p_value=self.p_holm) + " (Holm-adjusted)"


@dataclass(frozen=True)
class Ranking:
    """The labels of one scenario by mean (lowest first) and the tested step between neighbours."""

    scenario: str
    order: tuple[str, ...]
    steps: tuple[Step, ...]

    def sentences(self, unit: str = "cm") -> list[str]:
        return [f"{self.scenario}: {s.sentence(unit)}" for s in self.steps]


def rank(records, scenario: str, labels=None, value=compared_error) -> Ranking:
    """Rank ``labels`` (default: all) on ``scenario`` by mean, each neighbour step tested (module docstring).

    Labels without a single trial that flew are left out of the order."""
    data = {label: by_seed for (sc, label), by_seed in per_seed(records, value).items()
            if sc == scenario and (labels is None or label in labels)}
    means = {}
    for label, by_seed in data.items():
        finite = [v for v in by_seed.values() if math.isfinite(v)]
        if finite:
            means[label] = sum(finite) / len(finite)
    order = tuple(sorted(means, key=lambda k: means[k]))
    tests = []
    for a, b in zip(order, order[1:]):
        seeds = sorted(set(data[a]) & set(data[b]))
        tests.append((a, b, paired_test([data[a][s] for s in seeds], [data[b][s] for s in seeds])))
    adjusted = holm([t.p_value for _, _, t in tests]) if tests else []
    steps = tuple(Step(a, b, t, float(p)) for (a, b, t), p in zip(tests, adjusted))
    return Ranking(scenario, order, steps)


#: The measured cause of a failed trial, from the simulator's exit status and its message
#: (:func:`pregme.sim.runner.run_trial` names what stopped the flight), first match wins.
_CAUSES = (("failed: attach", "missed grasp"), ("grasp point", "missed grasp"), ("tilt beyond", "tilt limit"),
           ("body rate", "body-rate limit"), ("touched the floor", "hit the ground"),
           ("above the ground", "hit the ground"), ("from the reference", "flew away (3 m off)"),
           ("non-finite", "non-finite state"), ("worker process died", "worker died"))


def failure_cause(record: dict) -> str:
    """How a failed trial ended, in words with its time ("tilt limit at 5.5 s"); ``""`` for one that ended OK."""
    if record["status"] == "OK":
        return ""
    message = str(record.get("message") or "")
    cause = next((why for key, why in _CAUSES if key in message), None)
    if cause is None:
        cause = "error in the trial" if record["status"] == "ERROR" else record["status"].lower()
    at = re.search(r"t=([0-9.]+) s", message)
    return f"{cause} at {float(at.group(1)):.1f} s" if at else cause


def causes_text(records) -> str:
    """The failed trials' causes counted: "tilt limit at 5.5 s (seed 1); missed grasp at 6.0 s (seed 0)"."""
    return "; ".join(f"{failure_cause(r)} (seed {r['spec']['seed']})" for r in records if r["status"] != "OK")


def tests_markdown(tests, *, unit: str = "cm") -> str:
    """Paired tests as one table of Holm-adjusted p-values: ``tests`` are dicts with ``family``,
    ``scenario``, ``a``, ``b``, ``test`` (a :class:`~pregme.experiments.stats.PairedTest`) and
    ``p_holm``. Below :data:`~pregme.experiments.stats.MIN_N` pairs a row gives no p and no verdict;
    when no row has enough pairs, the table is one line instead."""
    from pregme.experiments.stats import MIN_N, too_few_text

    tests = list(tests)
    if not tests:
        return ""
    most = max(t["test"].n for t in tests)
    if most < MIN_N:
        return f"Paired tests: {too_few_text(most)}."
    lines = [f"| family | scenario | a vs b | pairs | median a − b ({unit}) | Holm p | verdict |",
             "|---|---|---|---|---|---|---|"]
    for t in tests:
        pt, p = t["test"], t["p_holm"]
        if pt.n < MIN_N:
            verdict, p_cell = f"n = {pt.n}: no test", "—"
        else:
            p_cell = f"{p:.2g}" if math.isfinite(p) else "—"
            verdict = ((f"{t['a']} lower" if pt.median_diff < 0 else f"{t['b']} lower")
                       if math.isfinite(p) and p < ALPHA else "not significant")
        median = f"{pt.median_diff:+.2f}" if math.isfinite(pt.median_diff) else "—"
        lines.append(f"| {t['family']} | {t['scenario']} | {t['a']} vs {t['b']} | {pt.n} | {median} | {p_cell} | "
                     f"{verdict} |")
    return "\n".join(lines) + "\n"

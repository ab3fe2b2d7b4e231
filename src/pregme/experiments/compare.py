"""Controllers compared over the same seeds: the mean of each with its 95 % interval, and rankings
whose every step is a paired test (for the tables and sentences of the report).

* :func:`compared_error`: Table I's compared error of one stored trial, cm (setpoint: the
  steady-state mean; otherwise the mean ‖e‖ in the scored window); NaN for a trial that did not end
  OK, so it is left out of every mean and pair and counted as a failure.
* :func:`summary_rows`: per (scenario, label) the mean, its BCa bootstrap interval and the failures
  (:func:`pregme.experiments.stats.bootstrap_mean_ci`).
* :func:`rank`: the labels of one scenario ordered by mean, and a Wilcoxon signed-rank test
  (:func:`pregme.experiments.stats.paired_test`) between each neighbour pair in that order, on
  the seeds both flew; the p-values of one ranking are Holm-adjusted together
  (:func:`pregme.experiments.stats.holm`), and each step's sentence says whether the difference is
  significant at 5 %. A ranking that the tests do not support is printed as such, never as an order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from pregme.experiments.stats import ALPHA, MeanCI, PairedTest, bootstrap_mean_ci, holm, paired_test

STEADY_STATE_SCENARIOS = ("setpoint",)


def compared_error(record: dict) -> float:
    """Table I's compared error of one trial record, cm; NaN if the trial did not end OK."""
    if record["status"] != "OK":
        return math.nan
    m = record["metrics"]
    scenario = Path(record["spec"]["scenario"]).stem
    value = m.get("steady_mean_err_cm") if scenario in STEADY_STATE_SCENARIOS else None
    value = m.get("mean_err_cm") if value is None else value
    return math.nan if value is None else float(value)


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

"""The report's first screen from one result object: what ran, the headline, the one count of
trials, the failures with their causes, what the ablations and the model-error sweep found.

``experiments`` computes a :class:`ReproduceResult` (plain numbers and names, no files, no
simulator); this module only says it. The same object is written as ``result.json`` beside the
report, and ``tests/test_report_consistency.py`` checks every number the report prints in more than
one place against it.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from dataclasses import asdict, dataclass, field


@dataclass(frozen=True)
class Outcome:
    """One trial that has no compared error: where, and why (a failure's measured cause, or
    "did not settle")."""

    part: str
    scenario: str
    label: str
    seed: int
    why: str


@dataclass(frozen=True)
class PartCount:
    """The trials of one part of the run: ``trials`` in it, ``shared`` of them stored once already
    by an earlier part (the same trial, counted there), ``new`` = trials - shared."""

    part: str
    trials: int
    shared: int

    @property
    def new(self) -> int:
        return self.trials - self.shared


@dataclass(frozen=True)
class Ratio:
    """PreGME's (``pregme``) error over PX4's on one Table I scenario, ours and the paper's."""

    scenario: str
    ours: float
    paper: float


@dataclass(frozen=True)
class AblationFinding:
    """One pooled ablation row: the part taken away and the median change of the error (%)."""

    label: str
    part: str
    change_pct: float | None
    pairs: int
    verdict: str


@dataclass(frozen=True)
class MismatchLimit:
    """A controller that lost flights at a model-error size: ``failed`` of ``n`` there."""

    controller: str
    setting: str
    size: str
    failed: int
    n: int


@dataclass
class ReproduceResult:
    """Every number the first screen prints, and the one count of trials (module docstring)."""

    command: str
    quick: bool
    n_trials: int
    parts: list[PartCount] = field(default_factory=list)
    failures: list[Outcome] = field(default_factory=list)
    unsettled: list[Outcome] = field(default_factory=list)
    ratios: list[Ratio] = field(default_factory=list)
    ablation: list[AblationFinding] = field(default_factory=list)
    mismatch: list[MismatchLimit] = field(default_factory=list)
    findings: list[str] = field(default_factory=list)  # measured facts stated with their number

    @property
    def total(self) -> int:
        """Every trial flown (or reused) for this report, each counted once."""
        return sum(p.new for p in self.parts)

    def to_json(self) -> dict:
        out = asdict(self)
        out["total"] = self.total
        return out


#: The parts whose failures the first screen lists one by one (the others: a count, details in their sections).
DETAILED_PARTS = ("experiments", "fair benchmark")


def _and(parts: list[str]) -> str:
    return ", ".join(parts[:-1]) + " and " + parts[-1] if len(parts) > 1 else (parts[0] if parts else "")


def _x(v: float) -> str:
    return f"{v:.2f}×" if math.isfinite(v) else "—"


def count_line(result: ReproduceResult) -> str:
    """"**Trials: 198** (experiments 120, fair benchmark 40 (12 shared), ...); 12 failed, 4 did not settle"."""
    parts = [f"{p.part} {p.trials}" + (f" ({p.shared} of them the experiments' own)" if p.shared else "")
             for p in result.parts]
    return (f"**Trials: {result.total}**, each counted once ({'; '.join(parts)}); "
            f"**{len(result.failures)} failed**, **{len(result.unsettled)} did not settle**.")


def _grouped(outcomes: list[Outcome], causes: bool = True) -> str:
    """"px4 on cart 2 (tilt limit ×2)": per (label, scenario) the count and the causes; a variant
    (``label~...``) is grouped under its base's label."""
    groups: dict[tuple[str, str, str], list[str]] = {}
    for o in outcomes:
        base = o.label.split("~", 1)[0] + (" and its variants" if "~" in o.label else "")
        groups.setdefault((o.part, base.replace(" and its variants", ""), o.scenario), []).append(
            o.why.split(" at ")[0] if causes else o.label)
    out = []
    for (part, label, sc), whys in groups.items():
        head = f"{label}{' (and variants)' if any('~' in w for w in whys) else ''} on {sc} {len(whys)}"
        out.append(head + (" (" + ", ".join(f"{w}" + (f" ×{k}" if k > 1 else "") for w, k in Counter(whys).items())
                           + ")" if causes else "") + f" [{part}]")
    return "; ".join(out)


def summary_markdown(result: ReproduceResult, links: str = "") -> str:
    """The first screen (Markdown): the headline ratios against the paper's, the count and the
    failures, the ablation's findings, the model-error limits, the measured facts; then ``links``."""
    lines = []
    if result.ratios:
        lines.append(f"**Result.** PreGME with the paper's parameters (`pregme`) has {_and([_x(r.ours) for r in result.ratios])} "
                     f"the position error of PX4 (`px4`, the paper's Baseline I) on "
                     f"{_and([r.scenario for r in result.ratios])}; the paper reports "
                     f"{_and([_x(r.paper) for r in result.ratios])} (Table I's statistics; below 1 beats PX4).")
    main = [o for o in result.failures if o.part in DETAILED_PARTS]
    others = Counter(o.part for o in result.failures if o.part not in DETAILED_PARTS)
    failed = ("; ".join(x for x in [_grouped(main)] + [f"{part}: {n} (its section)" for part, n in others.items()] if x))
    lines.append(count_line(result) + (f" Failed: {failed}." if result.failures else "")
                 + (f" Did not settle: {_grouped(result.unsettled, causes=False)}." if result.unsettled else ""))
    if result.ablation:
        lines.append("**Ablation** (median change of the error without the part, over every scenario and seed): "
                     + "; ".join(f"{a.part or a.label} "
                                 + ("—" if a.change_pct is None else f"{a.change_pct:+.1f} %") + f" ({a.verdict}"
                                 + ("; **against the paper's claim** that every part lowers the error"
                                    if a.verdict.startswith("the part costs") else "") + ")"
                                 for a in result.ablation) + ".")
    if result.mismatch:
        lines.append("**Model error: where flights were lost**: " + "; ".join(
            f"{m.controller} at {m.setting} {m.size} ({m.failed} of {m.n})" for m in result.mismatch) + ".")
    elif result.parts and any(p.part == "model error" for p in result.parts):
        lines.append("**Model error**: no flight was lost at any size flown.")
    lines += [f"**{f.split(':', 1)[0]}**:{f.split(':', 1)[1]}" if ":" in f else f for f in result.findings]
    if result.quick:
        full = re.sub(r"--trials \d+", "--trials 10", result.command.replace(" --quick", ""))
        lines.append("**Quick run**: few trials, flights cut to 6 s of each scored window (setpoint: of its settled "
                     f"window): indicative only; no interval or test below n = 5. Full run: `{full}`.")
    if links:
        lines.append(links)
    return "\n\n".join(lines) + "\n"

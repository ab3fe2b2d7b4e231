"""Table I (and the real-flight experiments' numbers) from stored trials, beside the paper's.

Statistics across trials, for one (scenario, controller label); only trials that flew to the end
(status ``OK``) enter them, the others are counted in ``failed``:

* ``mean_cm``, ``sd_cm``: mean and standard deviation of the position error ``‖p - p_d‖`` over
  all samples of all trials (pooled from the per-trial mean, SD and sample count), cm. The paper's
  "mean ± SD" is this spread of the error, not the spread of the trial means.
* ``max_cm``: the largest error in any trial, cm.
* ``steady_mean_cm``: mean over trials of the per-trial steady-state mean (after the error first
  enters the ρ∞ band), cm.
* ``envelope_violation_frac``: mean over trials of the fraction of samples outside the envelope.
* ``eso_rmse_v`` (m/s²), ``eso_rmse_w`` (rad/s²): mean over trials of the observers' RMSE against
  the simulator's ground-truth coupling (NaN for controllers without observers).

The paper's Table I prints, for the setpoint task, the steady-state mean in its mean column (its
text gives the same four numbers as steady-state means), so for ``setpoint`` the ratio to Baseline I
and the comparison with the paper use ``steady_mean_cm``; for the trajectories they use ``mean_cm``.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Sequence
from importlib import resources
from pathlib import Path

import numpy as np

#: Our controller names for the paper's method names (paper/table1.csv).
PAPER_METHODS = {"baseline_1_px4": "px4", "baseline_2_no_eso": "baseline-2",
                 "baseline_3_no_preset": "baseline-3", "pregme": "pregme"}
#: What the paper calls each of our controllers.
PAPER_NAMES = {"px4": "Baseline I (PX4)", "baseline-2": "Baseline II (no ESO)",
               "baseline-3": "Baseline III (no preset trajectory)", "pregme": "PreGME"}
TABLE1_SCENARIOS = ("setpoint", "circle", "figure8")
TABLE1_CONTROLLERS = ("px4", "baseline-2", "baseline-3", "pregme")
#: The reference every ratio is taken against (the paper's Baseline I).
RATIO_REFERENCE = "px4"
#: Scenarios whose paper number is the steady-state mean (see the module docstring).
STEADY_STATE_SCENARIOS = frozenset({"setpoint"})

COLUMNS = ("scenario", "controller", "trials", "failed", "mean_cm", "sd_cm", "max_cm",
           "steady_mean_cm", "envelope_violation_frac", "eso_rmse_v", "eso_rmse_w", "ratio_to_px4", "paper_mean_cm",
           "paper_sd_cm", "paper_max_cm", "paper_ratio_to_px4", "compared")


def paper_table1() -> dict[tuple[str, str], dict]:
    """The paper's Table I: ``{(scenario, controller): {"mean_cm", "sd_cm", "max_cm"}}``."""
    text = resources.files("pregme.experiments").joinpath("paper_data/table1.csv").read_text()
    rows = csv.DictReader(text.splitlines())
    return {(r["scenario"], PAPER_METHODS[r["method"]]):
            {k: float(r[k]) for k in ("mean_cm", "sd_cm", "max_cm")} for r in rows}


def paper_experiments() -> list[dict]:
    """The paper's real-flight numbers (paper/experiments.csv) as rows of str/float."""
    text = resources.files("pregme.experiments").joinpath("paper_data/experiments.csv").read_text()
    return [dict(r, value=float(r["value"])) for r in csv.DictReader(text.splitlines())]


#: Our names for the per-trial metrics of :func:`pregme.metrics.compute_metrics`.
METRIC_KEYS = {"mean_cm": "mean_err_cm", "sd_cm": "sd_err_cm", "max_cm": "max_err_cm",
               "steady_mean_cm": "steady_mean_err_cm", "mean_abs_cm": "mean_abs_err_cm",
               "envelope_violation_frac": "envelope_violation_frac", "n_samples": "n_samples",
               "eso_rmse_v": "eso_rmse_v", "eso_rmse_w": "eso_rmse_w"}


def _num(metrics: dict, key: str) -> float:
    value = metrics.get(METRIC_KEYS[key])
    return float(value) if value is not None else math.nan


def _nanmean(values) -> float:
    """Mean of the finite values; NaN (without a warning) when there are none."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else math.nan


def aggregate(records: Sequence[dict]) -> dict:
    """Statistics across the trials ``records`` of one (scenario, label); see the module docstring.

    Returns
    -------
    dict
        ``trials``, ``failed``, ``statuses`` (name -> count), ``mean_cm``, ``sd_cm``, ``max_cm``,
        ``steady_mean_cm``, ``envelope_violation_frac``, ``mean_abs_cm`` (3 per-axis values),
        ``eso_rmse_v``, ``eso_rmse_w``, ``unscored`` (flew, but no samples in the scored window);
        NaN where no trial flew to the end.
    """
    statuses: dict[str, int] = {}
    for r in records:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    flown = [r["metrics"] for r in records if r["status"] == "OK"]
    # A trial that flew but has no finite error in its scored window (too short) is not scored.
    ok = [m for m in flown if math.isfinite(_num(m, "mean_cm")) and (m.get(METRIC_KEYS["n_samples"]) or 1) > 0]
    out = {"trials": len(records), "failed": len(records) - len(flown), "unscored": len(flown) - len(ok),
           "statuses": statuses}
    if not ok:
        nan = math.nan
        return out | {"mean_cm": nan, "sd_cm": nan, "max_cm": nan, "steady_mean_cm": nan,
                      "envelope_violation_frac": nan, "mean_abs_cm": [nan] * 3,
                      "eso_rmse_v": nan, "eso_rmse_w": nan}
    n = np.array([float(m.get(METRIC_KEYS["n_samples"]) or 1.0) for m in ok])
    means = np.array([_num(m, "mean_cm") for m in ok])
    sds = np.array([_num(m, "sd_cm") for m in ok])
    pooled_mean = float(np.sum(n * means) / n.sum())
    # Pooled variance: within-trial variance plus the spread of the trial means (population form).
    pooled_var = float(np.sum(n * (sds**2 + (means - pooled_mean) ** 2)) / n.sum())
    steady = np.array([_num(m, "steady_mean_cm") for m in ok])
    axes = np.array([m.get(METRIC_KEYS["mean_abs_cm"]) or [math.nan] * 3 for m in ok], dtype=float)
    return out | {
        "mean_cm": pooled_mean,
        "sd_cm": math.sqrt(pooled_var),
        "max_cm": float(np.max([_num(m, "max_cm") for m in ok])),
        "steady_mean_cm": _nanmean(steady),
        "envelope_violation_frac": _nanmean([_num(m, "envelope_violation_frac") for m in ok]),
        "eso_rmse_v": _nanmean([_num(m, "eso_rmse_v") for m in ok]),
        "eso_rmse_w": _nanmean([_num(m, "eso_rmse_w") for m in ok]),
        "mean_abs_cm": (np.sum(n[:, None] * axes, axis=0) / n.sum()).tolist(),
    }


def group(records: Iterable[dict]) -> dict[tuple[str, str], list[dict]]:
    """Records by (scenario, label), in first-seen order."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in records:
        spec = r["spec"]
        scenario = Path(spec["scenario"]).stem if spec["scenario"].endswith(".toml") else spec["scenario"]
        groups.setdefault((scenario, spec["label"]), []).append(r)
    return groups


def _compared(scenario: str, stats: dict) -> float:
    key = "steady_mean_cm" if scenario in STEADY_STATE_SCENARIOS else "mean_cm"
    return stats[key]


def build_table1(records: Iterable[dict], *, scenarios: Sequence[str] = TABLE1_SCENARIOS,
                 order: Sequence[str] = TABLE1_CONTROLLERS) -> list[dict]:
    """Rows of Table I: the paper's four methods in its order, then every other label present.

    Each row has the keys :data:`COLUMNS`; paper columns are NaN where the paper has no number.
    """
    groups = group(records)
    paper = paper_table1()
    rows = []
    for scenario in scenarios:
        labels = [c for c in order if (scenario, c) in groups]
        labels += sorted(label for (s, label) in groups if s == scenario and label not in labels)
        stats = {label: aggregate(groups[(scenario, label)]) for label in labels}
        ref = _compared(scenario, stats[RATIO_REFERENCE]) if RATIO_REFERENCE in stats else math.nan
        paper_ref = paper.get((scenario, RATIO_REFERENCE), {}).get("mean_cm", math.nan)
        for label in labels:
            s = stats[label]
            p = paper.get((scenario, label), {})
            rows.append({
                "scenario": scenario, "controller": label, "trials": s["trials"], "failed": s["failed"],
                "mean_cm": s["mean_cm"], "sd_cm": s["sd_cm"], "max_cm": s["max_cm"],
                "steady_mean_cm": s["steady_mean_cm"],
                "envelope_violation_frac": s["envelope_violation_frac"],
                "eso_rmse_v": s["eso_rmse_v"], "eso_rmse_w": s["eso_rmse_w"],
                "ratio_to_px4": _compared(scenario, s) / ref if ref else math.nan,
                "paper_mean_cm": p.get("mean_cm", math.nan), "paper_sd_cm": p.get("sd_cm", math.nan),
                "paper_max_cm": p.get("max_cm", math.nan),
                "paper_ratio_to_px4": p.get("mean_cm", math.nan) / paper_ref,
                "compared": "steady_mean_cm" if scenario in STEADY_STATE_SCENARIOS else "mean_cm",
            })
    return rows


def _fmt(value, digits: int = 2) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if value is None or not math.isfinite(value):
        return "—"
    return f"{value:.{digits}f}"


def table1_markdown(rows: Sequence[dict]) -> str:
    """Table I as a Markdown table with the paper's numbers beside ours."""
    head = ("| Scenario | Controller | Trials (failed) | Mean ± SD (cm) | Max (cm) | Steady mean (cm) "
            "| Envelope violations | ESO RMSE Δ_v (m/s²) / Δ_ω (rad/s²) | Ratio to PX4 | Paper mean ± SD (cm) | Paper max (cm) "
            "| Paper ratio to PX4 |")
    lines = [head, "|" + "|".join(["---"] * 12) + "|"]
    for r in rows:
        paper = (f"{_fmt(r['paper_mean_cm'])} ± {_fmt(r['paper_sd_cm'])}"
                 if math.isfinite(r["paper_mean_cm"]) else "—")
        lines.append("| " + " | ".join([
            r["scenario"], PAPER_NAMES.get(r["controller"], r["controller"]),
            f"{r['trials']} ({r['failed']})", f"{_fmt(r['mean_cm'])} ± {_fmt(r['sd_cm'])}",
            _fmt(r["max_cm"]), _fmt(r["steady_mean_cm"]),
            _fmt(100 * r["envelope_violation_frac"], 1) + (" %" if math.isfinite(r["envelope_violation_frac"]) else ""),
            f"{_fmt(r['eso_rmse_v'], 3)} / {_fmt(r['eso_rmse_w'], 3)}",
            _fmt(r["ratio_to_px4"]), paper, _fmt(r["paper_max_cm"]), _fmt(r["paper_ratio_to_px4"]),
        ]) + " |")
    lines.append("")
    lines.append("Ratios compare the steady-state mean for setpoint (the number the paper's Table I prints "
                 "there) and the mean error for the trajectories. Only trials that flew to the end enter "
                 "the statistics; failed trials are counted in brackets.")
    return "\n".join(lines) + "\n"


def write_table(rows: Sequence[dict], out_dir: str | Path, stem: str = "table1",
                markdown: str | None = None) -> dict[str, Path]:
    """Write ``rows`` as ``<stem>.md``, ``<stem>.csv`` and ``<stem>.json``; returns the paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {ext: out_dir / f"{stem}.{ext}" for ext in ("md", "csv", "json")}
    paths["md"].write_text(markdown if markdown is not None else table1_markdown(rows))
    columns = list(rows[0]) if rows else list(COLUMNS)
    with paths["csv"].open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns)
        writer.writeheader()
        for r in rows:
            writer.writerow({k: _csv_value(r[k]) for k in columns})
    paths["json"].write_text(json.dumps([{k: _json_value(v) for k, v in r.items()} for r in rows], indent=1))
    return paths


def _csv_value(v):
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    if isinstance(v, (list, tuple)):
        return ";".join(_csv_value(float(x)) for x in v)
    return v


def _json_value(v):
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, (list, tuple)):
        return [_json_value(float(x)) for x in v]
    if isinstance(v, dict):
        return {k: _json_value(x) for k, x in v.items()}
    return v


# ----------------------------------------------------------------------------------------------
# The real-flight experiments (staff, mixology, cart): per-axis mean errors beside the paper's.

#: Our scenario names for the paper's experiment names (paper/experiments.csv).
PAPER_EXPERIMENTS = {"staff_twirling": "staff", "mixology": "mixology", "cart_pulling": "cart"}


def build_experiments_table(records: Iterable[dict]) -> list[dict]:
    """Per (scenario, label) of the real-flight experiments: mean |e_x|, |e_y|, |e_z| and mean ‖e‖.

    The paper's per-axis numbers are PreGME's; its overall means for Baselines I and II are
    parsed from the raincloud notes ("baseline I 24 cm; baseline II 10 cm").
    """
    groups = group(records)
    paper: dict[str, dict] = {}
    for r in paper_experiments():
        scenario = PAPER_EXPERIMENTS[r["experiment"]]
        entry = paper.setdefault(scenario, {})
        if r["quantity"].startswith("mean_err_"):
            entry[("pregme", r["quantity"][-1])] = r["value"]
        elif r["quantity"] == "overall_mean_err_pregme":
            entry[("pregme", "overall")] = r["value"]
            for part in r["note"].split(";"):
                words = part.strip().split()
                if len(words) == 4 and words[0] == "baseline" and words[3] == "cm":
                    name = {"I": "px4", "II": "baseline-2", "III": "baseline-3"}[words[1]]
                    entry[(name, "overall")] = float(words[2])
    rows = []
    for scenario in PAPER_EXPERIMENTS.values():
        labels = [c for c in TABLE1_CONTROLLERS if (scenario, c) in groups]
        labels += sorted(lbl for (s, lbl) in groups if s == scenario and lbl not in labels)
        for label in labels:
            s = aggregate(groups[(scenario, label)])
            p = paper.get(scenario, {})
            rows.append({
                "scenario": scenario, "controller": label, "trials": s["trials"], "failed": s["failed"],
                "mean_abs_x_cm": s["mean_abs_cm"][0], "mean_abs_y_cm": s["mean_abs_cm"][1],
                "mean_abs_z_cm": s["mean_abs_cm"][2], "mean_cm": s["mean_cm"], "sd_cm": s["sd_cm"],
                "paper_x_cm": p.get((label, "x"), math.nan), "paper_y_cm": p.get((label, "y"), math.nan),
                "paper_z_cm": p.get((label, "z"), math.nan),
                "paper_mean_cm": p.get((label, "overall"), math.nan),
            })
    return rows


def experiments_markdown(rows: Sequence[dict]) -> str:
    """The real-flight experiments' table as Markdown."""
    head = ("| Experiment | Controller | Trials (failed) | Mean abs. error x / y / z (cm) | Mean ‖e‖ ± SD (cm) "
            "| Paper x / y / z (cm) | Paper mean ‖e‖ (cm) |")
    lines = [head, "|" + "|".join(["---"] * 7) + "|"]
    for r in rows:
        lines.append("| " + " | ".join([
            r["scenario"], PAPER_NAMES.get(r["controller"], r["controller"]), f"{r['trials']} ({r['failed']})",
            " / ".join(_fmt(r[f"mean_abs_{a}_cm"]) for a in "xyz"),
            f"{_fmt(r['mean_cm'])} ± {_fmt(r['sd_cm'])}",
            " / ".join(_fmt(r[f"paper_{a}_cm"]) for a in "xyz"), _fmt(r["paper_mean_cm"], 0),
        ]) + " |")
    lines.append("")
    lines.append("The paper's numbers are from real flights (per-axis: PreGME only; overall means read off "
                 "its raincloud plots, rounded to the cm). Ours are simulated, over each scenario's scored "
                 "window (`metrics_window_s` of its TOML file).")
    return "\n".join(lines) + "\n"

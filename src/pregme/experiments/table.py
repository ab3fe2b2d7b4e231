"""Table I (and the real-flight experiments' numbers) from stored trials, beside the paper's.

Statistics across trials, for one (scenario, controller label); only trials that flew to the end
(status ``OK``) enter them, the others are counted in ``failed``:

* ``mean_cm``, ``sd_cm``: mean and standard deviation of the position error ``‖p - p_d‖`` over
  all samples of all trials (pooled from the per-trial mean, SD and sample count), cm. The paper's
  "mean ± SD" is this spread of the error, not the spread of the trial means.
* ``max_cm``: the largest error in any trial, cm.
* ``steady_mean_cm``: mean over trials of the per-trial steady-state mean (after the error first
  enters the ρ∞ band), cm: the paper's setpoint statistic, shown only beside the paper's numbers.
* ``entry_s``: mean over trials of the time the error first enters the band, s; ``max_after_entry_cm``:
  the largest error after that entry in any trial (the overshoot after entry), cm.
* ``settled_mean_cm``: mean over trials of the settled-window mean (``settled_mean_err_cm``: the
  fixed window, the same for every controller; what every comparison of ours uses), cm, with
  ``did_not_settle`` and ``not_flown`` counting the flights without one.
* ``envelope_violation_frac``: mean over trials of the fraction of samples outside the envelope.
* ``eso_rmse_v`` (m/s²), ``eso_rmse_w`` (rad/s²): mean over trials of the observers' RMSE against
  the simulator's ground-truth coupling (NaN for controllers without observers).

* ``steady_sd_cm``, ``steady_max_cm`` (setpoint only): SD and maximum of ``‖e‖`` over the
  steady-state samples of all trials (from each trial's steady-state entry to the end of its scored
  window), read from the stored series; with them ``steady_mean_cm`` is the mean of those same
  samples (so the three describe one set of samples), else the mean over trials of the per-trial
  steady-state means.

The paper's Table I prints, for the setpoint task, steady-state numbers (its text gives the same four
means as steady-state means, and its maxima of 5–17 cm are far below the 1.39 m step), so for
``setpoint`` the comparison with the paper and the ratio to Baseline I use the steady-state mean, SD
and maximum; for the trajectories they use ``mean_cm``, ``sd_cm``, ``max_cm`` over the scored window.
Each row carries the compared numbers as ``table_mean_cm``, ``table_sd_cm``, ``table_max_cm`` (and
names the key in ``compared``).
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
#: The sub-heading of Table I's rows for the controllers the paper does not fly.
BEYOND_HEADING = "Beyond the paper: the same statistics for the other controllers"
#: Scenarios whose paper number is the steady-state mean (see the module docstring).
STEADY_STATE_SCENARIOS = frozenset({"setpoint"})

COLUMNS = ("scenario", "controller", "trials", "failed", "mean_cm", "sd_cm", "max_cm",
           "steady_mean_cm", "steady_sd_cm", "steady_max_cm", "entry_s", "max_after_entry_cm", "settled_mean_cm",
           "did_not_settle", "not_flown", "envelope_violation_frac", "eso_rmse_v",
           "eso_rmse_w", "table_mean_cm", "table_sd_cm", "table_max_cm", "ratio_to_px4", "paper_mean_cm",
           "paper_sd_cm", "paper_max_cm", "paper_ratio_to_px4", "compared", "window_s", "settled_window_s",
           "statuses")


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
               "entry_s": "steady_entry_time_s", "max_after_entry_cm": "max_after_entry_cm",
               "settled_mean_cm": "settled_mean_err_cm",
               "eso_rmse_v": "eso_rmse_v", "eso_rmse_w": "eso_rmse_w"}


def _num(metrics: dict, key: str) -> float:
    value = metrics.get(METRIC_KEYS[key])
    return float(value) if value is not None else math.nan


def _nanmean(values) -> float:
    """Mean of the finite values; NaN (without a warning) when there are none."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else math.nan


def _nanmax(values) -> float:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(v.max()) if v.size else math.nan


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
    settled = [(m.get("settled_status")) for m in ok]
    out = {"trials": len(records), "failed": len(records) - len(flown), "unscored": len(flown) - len(ok),
           "statuses": statuses, "did_not_settle": settled.count("did not settle"),
           "not_flown": settled.count("not flown")}
    if not ok:
        nan = math.nan
        return out | {"mean_cm": nan, "sd_cm": nan, "max_cm": nan, "steady_mean_cm": nan,
                      "envelope_violation_frac": nan, "mean_abs_cm": [nan] * 3,
                      "eso_rmse_v": nan, "eso_rmse_w": nan, "entry_s": nan, "max_after_entry_cm": nan,
                      "settled_mean_cm": nan}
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
        "entry_s": _nanmean([_num(m, "entry_s") for m in ok]),
        "max_after_entry_cm": _nanmax([_num(m, "max_after_entry_cm") for m in ok]),
        "settled_mean_cm": _nanmean([_num(m, "settled_mean_cm") for m in ok]),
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


def scored_window(records: Iterable[dict]) -> tuple[float, float] | None:
    """The scored window ``(t0, t1)``, s, of the trials that flew to the end, as their metrics
    record it (the scenario's window cut to the flight's length); the widest if they differ; None
    when no trial records one."""
    windows = [r["metrics"]["window_s"] for r in records
               if r["status"] == "OK" and (r.get("metrics") or {}).get("window_s")]
    if not windows:
        return None
    return float(min(w[0] for w in windows)), float(max(w[1] for w in windows))


def settled_window(records: Iterable[dict]) -> tuple[float, float] | None:
    """The settled window ``(t0, t1)``, s, of the trials that flew it (the widest if they differ); None if none did."""
    spans = [r["metrics"]["settled_window_s"] for r in records
             if r["status"] == "OK" and (r.get("metrics") or {}).get("settled_window_s")]
    if not spans:
        return None
    return float(min(w[0] for w in spans)), float(max(w[1] for w in spans))


def steady_state_samples(record: dict, series: dict | None = None) -> np.ndarray | None:
    """‖e‖ (cm) of one trial from its steady-state entry to the end of its scored window (empty
    when it never enters the band); None when the trial has no stored series. ``series``: the
    trial's series when already loaded."""
    from pregme.experiments.sweep import load_series  # the stored form; imported late (layering)

    if series is None:
        series = load_series(record) if "dir" in record else {}
    if not series:
        return None
    m = record.get("metrics") or {}
    entry = m.get("steady_entry_time_s")
    if entry is None:
        return np.zeros(0)
    t = np.asarray(series["t"], dtype=float)
    end = (m.get("window_s") or [None, t[-1]])[1]
    e = 100.0 * np.linalg.norm(np.asarray(series["err"], dtype=float), axis=1)
    return e[(t >= entry) & (t <= end) & np.isfinite(e)]


def _steady_stats(records: Sequence[dict], stats: dict) -> dict:
    """``steady_mean_cm``, ``steady_sd_cm``, ``steady_max_cm`` over all steady-state samples of the
    trials that flew to the end (see the module docstring); SD and max NaN without stored series."""
    ok = [r for r in records if r["status"] == "OK"]
    parts = [steady_state_samples(r) for r in ok]
    nan = math.nan
    if not ok or any(p is None for p in parts):
        return {"steady_mean_cm": stats["steady_mean_cm"], "steady_sd_cm": nan, "steady_max_cm": nan}
    samples = np.concatenate(parts)
    if not samples.size:
        return {"steady_mean_cm": nan, "steady_sd_cm": nan, "steady_max_cm": nan}
    return {"steady_mean_cm": float(samples.mean()), "steady_sd_cm": float(samples.std()),
            "steady_max_cm": float(samples.max())}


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
        steady = scenario in STEADY_STATE_SCENARIOS
        stats = {}
        for label in labels:
            st = aggregate(groups[(scenario, label)])
            if steady:
                st |= _steady_stats(groups[(scenario, label)], st)
            else:
                st |= {"steady_sd_cm": math.nan, "steady_max_cm": math.nan}
            prefix = "steady_" if steady else ""
            st |= {f"table_{k}_cm": st[f"{prefix}{k}_cm"] for k in ("mean", "sd", "max")}
            stats[label] = st
        ref = stats[RATIO_REFERENCE]["table_mean_cm"] if RATIO_REFERENCE in stats else math.nan
        paper_ref = paper.get((scenario, RATIO_REFERENCE), {}).get("mean_cm", math.nan)
        window = scored_window(r for label in labels for r in groups[(scenario, label)])
        settled = settled_window(r for label in labels for r in groups[(scenario, label)])
        for label in labels:
            s = stats[label]
            p = paper.get((scenario, label), {})
            rows.append({
                "scenario": scenario, "controller": label, "trials": s["trials"], "failed": s["failed"],
                "mean_cm": s["mean_cm"], "sd_cm": s["sd_cm"], "max_cm": s["max_cm"],
                "steady_mean_cm": s["steady_mean_cm"], "steady_sd_cm": s["steady_sd_cm"],
                "steady_max_cm": s["steady_max_cm"], "entry_s": s["entry_s"],
                "max_after_entry_cm": s["max_after_entry_cm"], "settled_mean_cm": s["settled_mean_cm"],
                "did_not_settle": s["did_not_settle"], "not_flown": s["not_flown"],
                "envelope_violation_frac": s["envelope_violation_frac"],
                "eso_rmse_v": s["eso_rmse_v"], "eso_rmse_w": s["eso_rmse_w"],
                "table_mean_cm": s["table_mean_cm"], "table_sd_cm": s["table_sd_cm"],
                "table_max_cm": s["table_max_cm"],
                "ratio_to_px4": s["table_mean_cm"] / ref if ref else math.nan,
                "paper_mean_cm": p.get("mean_cm", math.nan), "paper_sd_cm": p.get("sd_cm", math.nan),
                "paper_max_cm": p.get("max_cm", math.nan),
                "paper_ratio_to_px4": p.get("mean_cm", math.nan) / paper_ref,
                "compared": "steady_mean_cm" if steady else "mean_cm",
                "window_s": list(window) if window else None,
                "settled_window_s": list(settled) if settled else None,
                "statuses": {k: v for k, v in s["statuses"].items() if k != "OK"},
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


def window_text(window, short: bool = False) -> str:
    """How every table, caption and note names a scored window: "scored window 5–11 s" ("5–11 s"
    with ``short``), or "whole flight" when none was recorded."""
    if not window:
        return "whole flight"
    return ("" if short else "scored window ") + f"{window[0]:g}–{window[1]:g} s"


def _pm(mean, sd) -> str:
    return f"{_fmt(mean)} ± {_fmt(sd)}" if math.isfinite(mean) else "—"


def no_value_text(row: dict) -> str:
    """Why a Table I row has no number: "did not settle (2 of 2)", "failed (2 of 2)", "needs a full run"."""
    if row["failed"] == row["trials"]:
        return f"failed ({row['failed']} of {row['trials']})"
    return _no_value(row)


def _no_value(row: dict) -> str:
    """What a row without a steady or settled number says instead of a dash."""
    flew = row["trials"] - row["failed"]
    if flew and row.get("not_flown") == flew:
        return "needs a full run"
    if flew and row.get("did_not_settle"):
        return f"did not settle ({row['did_not_settle']} of {row['trials']})"
    return "—"


def _steady_pm(row: dict) -> str:
    return _pm(row["table_mean_cm"], row["table_sd_cm"]) if math.isfinite(row["table_mean_cm"]) else no_value_text(row)


def _statistic(scenario: str, window) -> str:
    """What Table I's numbers of ``scenario`` are, in words (for headings and notes)."""
    return (f"steady state within the {window_text(window)}" if scenario in STEADY_STATE_SCENARIOS
            else window_text(window))


def _settled_span(rows: Sequence[dict]) -> str:
    span = next((r.get("settled_window_s") for r in rows if r.get("settled_window_s")), None)
    return window_text(span, short=True) if span else "(not flown)"


def _failed_text(row: dict) -> str:
    return f"{row['trials']} ({row['failed']})"


def table1_markdown(rows: Sequence[dict]) -> str:
    """Table I as Markdown: per scenario the paper's four controllers with the paper's numbers beside
    ours (one statistic per column), then the other controllers in their own table, then the
    statistics the paper does not print; each with a note on how to read it."""
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    lines: list[str] = []
    for scenario in scenarios:
        srows = [r for r in rows if r["scenario"] == scenario and r["controller"] in TABLE1_CONTROLLERS]
        if not srows:
            continue
        window = srows[0]["window_s"]
        steady = scenario in STEADY_STATE_SCENARIOS
        extra_heads = (["Entry into ρ∞ (s)", "Max after entry (cm)", f"Ours: settled window {_settled_span(srows)} "
                        "(cm)"] if steady else [])
        lines += [f"### Table I (the paper's simulation), {scenario}: {_statistic(scenario, window)}", "",
                  "| Controller | Paper's name | Trials (failed) | Mean ± SD (cm) | Paper: mean ± SD (cm) "
                  "| Max (cm) | Paper: max (cm) | Mean ÷ px4's | Paper: mean ÷ Baseline I's |"
                  + "".join(f" {h} |" for h in extra_heads),
                  "|" + "|".join(["---"] * (9 + len(extra_heads))) + "|"]
        for r in srows:
            more = ([_fmt(r["entry_s"]), _fmt(r["max_after_entry_cm"]),
                     _fmt(r["settled_mean_cm"]) if math.isfinite(r["settled_mean_cm"]) else no_value_text(r)]
                    if steady else [])
            lines.append("| " + " | ".join([
                r["controller"], PAPER_NAMES[r["controller"]], _failed_text(r),
                _steady_pm(r), _pm(r["paper_mean_cm"], r["paper_sd_cm"]),
                _fmt(r["table_max_cm"]), _fmt(r["paper_max_cm"]), _fmt(r["ratio_to_px4"]),
                _fmt(r["paper_ratio_to_px4"])] + more) + " |")
        what = ("the samples from the moment the error first enters the ρ∞ = 5 cm band on every axis to "
                "the end of the scored window, pooled over the trials" if steady else
                "every sample of the scored window, pooled over the trials")
        paper_what = ("The paper's setpoint numbers are steady-state too (its text calls them so; its maxima "
                      "of 5–17 cm are far below the 1.39 m step). That statistic starts at each controller's own "
                      "entry time (its own column), so its samples differ between controllers; every comparison of "
                      "ours (fair benchmark, ablation, model error, tests) uses instead the settled window, the "
                      "same fixed window for every controller (last column; the scenario's `settled_from_s`: 6 s "
                      "after the step, when the paper preset's envelope is within 7 mm of ρ∞). A flight that "
                      "never enters the band reads *did not settle*." if steady else
                      "The paper prints the same statistic (mean ± SD and maximum of ‖e‖; it does not state "
                      "its averaging window).")
        lines += ["", f"How to read this table: each number describes ‖p − p_d‖, the base's position error, "
                      f"over {what} that flew to the end (failed trials are counted in brackets and left out). "
                      f"{paper_what} The ratio divides a controller's mean by px4's (the paper's Baseline I) "
                      "in the same run, so a ratio below 1 beats PX4; compare ratios rather than centimetres "
                      "across simulators.", ""]
    extra = [r for r in rows if r["controller"] not in TABLE1_CONTROLLERS]
    if extra:
        labels = list(dict.fromkeys(r["controller"] for r in extra))
        by = {(r["scenario"], r["controller"]): r for r in rows}
        heads = []
        for scenario in scenarios:
            window = next(r["window_s"] for r in rows if r["scenario"] == scenario)
            kind = "steady state" if scenario in STEADY_STATE_SCENARIOS else window_text(window, short=True)
            heads += [f"{scenario} {kind}: mean ± SD (cm)", f"{scenario}: ÷ px4's"]
        lines += [f"### {BEYOND_HEADING}", "",
                  "| Controller | " + " | ".join(heads) + " | Trials (failed) |",
                  "|" + "|".join(["---"] * (len(heads) + 2)) + "|"]
        for label in labels:
            cells = []
            for scenario in scenarios:
                r = by.get((scenario, label))
                cells += ([_steady_pm(r), _fmt(r["ratio_to_px4"])] if r else ["—", "—"])
            trials = ", ".join(f"{s} {_failed_text(by[(s, label)])}" for s in scenarios if (s, label) in by)
            lines.append(f"| {label} | " + " | ".join(cells) + f" | {trials} |")
        lines += ["", "How to read this table: the controllers the paper does not fly (see the glossary), with "
                      "exactly the statistics of the Table I rows above (steady state on setpoint, the scored "
                      "window on the trajectories), from the same seeds; the paper has no numbers for them.", ""]
    lines += ["### More statistics of the same trials (the paper prints none of these)", "",
              "| Scenario | Controller | Mean ± SD, whole scored window (cm) | Max, whole scored window (cm) "
              "| Envelope violations (% of samples) | ESO RMSE Δ_v (m/s²) | ESO RMSE Δ_ω (rad/s²) |",
              "|" + "|".join(["---"] * 7) + "|"]
    for r in rows:
        frac = r["envelope_violation_frac"]
        lines.append("| " + " | ".join([
            f"{r['scenario']} ({window_text(r['window_s'], short=True)})", r["controller"],
            _pm(r["mean_cm"], r["sd_cm"]),
            _fmt(r["max_cm"]), _fmt(100 * frac, 1) if math.isfinite(frac) else "—",
            _fmt(r["eso_rmse_v"], 3), _fmt(r["eso_rmse_w"], 3)]) + " |")
    lines += ["", "How to read this table: every sample of the scored window, the transient included (on "
                  "setpoint the 1.39 m step dominates mean and max). **Envelope violations**: the share of those "
                  "samples at which the position error leaves the prescribed envelope on some axis, "
                  "|e_i| ≥ ρ_p,i(t), or (where the controller logs it) the attitude error leaves its envelope, "
                  "|q̃_v,i| ≥ ρ_q,i(t); ρ(t) = (ρ0 − ρ∞)e^(−lt) + ρ∞ is the controller's own envelope, "
                  "so only "
                  "controllers that have one (the PreGME family) get a number. **ESO RMSE**: root mean square of "
                  "the observers' estimate minus the simulator's true coupling Δ_v (translational, m/s²) and "
                  "Δ_ω (rotational, rad/s²); only controllers with observers. — : no number.", ""]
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
    if isinstance(v, dict):
        return ";".join(f"{k}={x}" for k, x in v.items())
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
        window = scored_window(r for label in labels for r in groups[(scenario, label)])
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
                "window_s": list(window) if window else None,
            })
    return rows


def _in_paper(row: dict) -> bool:
    return any(math.isfinite(row[k]) for k in ("paper_x_cm", "paper_y_cm", "paper_z_cm", "paper_mean_cm"))


def experiments_markdown(rows: Sequence[dict]) -> str:
    """The experiments the paper flew for real (staff, mixology, cart) as Markdown: the controllers
    the paper reports with its numbers beside ours, then the others in their own table."""
    head = ("| Experiment (scored window) | Controller | Trials (failed) | Mean abs. error x / y / z (cm) "
            "| Mean ‖e‖ ± SD (cm) |")
    paper_rows = [r for r in rows if _in_paper(r)]
    lines = ["### The controllers the paper reports", "",
             head.replace("| Controller |", "| Controller | Paper's name |") + " Paper: x / y / z (cm) "
             "| Paper: mean ‖e‖ (cm) |", "|" + "|".join(["---"] * 8) + "|"]
    for r in paper_rows:
        lines.append("| " + " | ".join([
            f"{r['scenario']} ({window_text(r['window_s'], short=True)})", r["controller"],
            PAPER_NAMES.get(r["controller"], "—"), _failed_text(r),
            " / ".join(_fmt(r[f"mean_abs_{a}_cm"]) for a in "xyz"), _pm(r["mean_cm"], r["sd_cm"]),
            " / ".join(_fmt(r[f"paper_{a}_cm"]) for a in "xyz"), _fmt(r["paper_mean_cm"], 0),
        ]) + " |")
    lines += ["", "How to read this table: ours are simulated flights, over each experiment's scored window "
                  "(in brackets), pooled over the trials that flew to the end; the paper's are real flights "
                  "(it reports ten repeated trials for the staff and for the mixology). Its per-axis numbers (mean |e_x|, |e_y|, |e_z|) exist for PreGME only, and its overall "
                  "means of ‖e‖ are read off its raincloud plots, rounded to the cm. — : no number.", ""]
    extra = [r for r in rows if not _in_paper(r)]
    if extra:
        lines += ["### Beyond the paper: the other controllers in the same experiments", "", head,
                  "|" + "|".join(["---"] * 5) + "|"]
        for r in extra:
            lines.append("| " + " | ".join([
                f"{r['scenario']} ({window_text(r['window_s'], short=True)})", r["controller"], _failed_text(r),
                " / ".join(_fmt(r[f"mean_abs_{a}_cm"]) for a in "xyz"), _pm(r["mean_cm"], r["sd_cm"])]) + " |")
        lines += ["", "How to read this table: the same statistics as above for the controllers the paper does "
                      "not fly in these experiments (see the glossary).", ""]
    return "\n".join(lines) + "\n"

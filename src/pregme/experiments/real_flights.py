"""The held-out prediction: PreGME and the baselines on a plant profile against the paper's real flights.

:func:`predict` flies staff, mixology and cart on evaluation seeds 0-9 with PreGME (the paper's
preset, ``pregme``, and our tuned one, ``pregme (tuned)``), Baseline I (``px4``) and Baseline II
(``baseline-2``), and at equal tuning INDI and the linear-gain ESO (``indi (tuned)``,
``gme-linear (tuned)``: do the rankings survive the lab?), on each plant profile asked for
(``lab`` beside ``ideal``), and puts each number beside the real one (``paper_data/experiments.csv``):

* overall mean error: the mean over trials of each trial's mean ``‖e‖`` in the scored window (cm);
* per axis: the mean of ``|e_i|`` over every scored sample of every trial, and its SD (the
  paper's "mean err x, sd ..." per axis, pooled over its ten trials; cm).

Then the issue's pass criteria, evaluated as stated (:func:`criteria`): PreGME's overall means within
±30 % of the real 6 cm (staff) and 4 cm (mixology); its per-axis means within the paper's SD of
the real ones; the real order PreGME < Baseline II < Baseline I on both. And the sensitivity of each
controller to each effect: the profile with one effect switched off at a time (seeds 0-2).

This module reads PreGME's real numbers (it compares with them); the calibration
(:mod:`pregme.experiments.calibrate`) never imports it.
"""

from __future__ import annotations

import csv
import re
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from pregme.experiments.calibrate import baseline_targets, paper_csv
from pregme.scenarios.plant_effects import EFFECTS, load_plant

SCENARIOS = ("staff", "mixology", "cart")
CONTROLLERS = ("pregme", "pregme (tuned)", "baseline-2", "px4", "indi (tuned)", "gme-linear (tuned)")
LABELS = {"pregme": "PreGME (paper preset)", "pregme (tuned)": "PreGME (tuned)", "baseline-2": "Baseline II",
          "px4": "Baseline I", "indi (tuned)": "INDI (tuned)", "gme-linear (tuned)": "linear-gain ESO (tuned)"}
EXPERIMENT_OF = {"staff": "staff_twirling", "mixology": "mixology", "cart": "cart_pulling"}
OVERALL_TOLERANCE = 0.30
SENSITIVITY_SEEDS = (0, 1)


def real_numbers(csv_path=None) -> dict:
    """The paper's real flights: ``{scenario: {"pregme": {"overall", "axis_mean", "axis_sd"},
    "px4": {"overall"}, "baseline-2": {"overall"}}}`` (cm; None where the paper gives none)."""
    path = Path(csv_path) if csv_path is not None else paper_csv()
    out = {s: {"pregme": {"overall": None, "axis_mean": [None] * 3, "axis_sd": [None] * 3}} for s in SCENARIOS}
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            scen = {v: k for k, v in EXPERIMENT_OF.items()}.get(row["experiment"])
            if scen is None:
                continue
            q, v, note = row["quantity"], float(row["value"]), row["note"]
            pg = out[scen]["pregme"]
            if q.startswith("overall_mean_err"):
                pg["overall"] = v
            elif q.startswith("mean_err_"):
                i = "xyz".index(q[-1])
                pg["axis_mean"][i] = v
                sd = [float(x) for x in re.findall(r"sd (\d+(?:\.\d+)?)", note)]
                pg["axis_sd"][i] = sd[0] if sd else None
    for (scen, ctrl), v in baseline_targets(path).items():
        out[scen][ctrl] = {"overall": v}
    return out


def _controller(label: str):
    """(controller name, options) of a row label: registered names, and ``<name> (tuned)`` from
    the shipped presets (``presets/tuned``)."""
    if label.endswith(" (tuned)"):
        from pregme.experiments.tune_controller import shipped_presets

        for lbl, ctrl, values in shipped_presets():
            if lbl == label:
                return ctrl, values
        raise KeyError(label)
    return label, None


def _fly(job):
    from pregme.scenarios import load_scenario
    from pregme.sim.runner import run_trial

    plant, scen, label, seed, effects = job
    ctrl, opts = _controller(label)
    try:
        r = run_trial(scen, ctrl, seed=seed, controller_options=opts, plant_profile=effects)
    except Exception as err:  # one broken trial never takes the table down
        return job, {"status": "ERROR", "message": repr(err)}
    out = {"status": r.status.name, "mean_err_cm": r.metrics.get("mean_err_cm")}
    if r.status.name == "OK":
        w0, w1 = load_scenario(scen).window
        t = r.series["t"]
        e = np.abs(100.0 * r.series["err"][(t >= w0) & (t <= w1)])
        out |= {"n": int(e.shape[0]), "sum": e.sum(axis=0).tolist(), "sum2": (e * e).sum(axis=0).tolist()}
    return job, out


def _aggregate(trials: list[dict]) -> dict:
    ok = [t for t in trials if t["status"] == "OK" and t.get("mean_err_cm") is not None]
    n = sum(t["n"] for t in ok)
    if not ok or n == 0:
        return {"overall": None, "axis_mean": None, "axis_sd": None, "ok": len(ok), "trials": len(trials)}
    s = np.sum([t["sum"] for t in ok], axis=0)
    s2 = np.sum([t["sum2"] for t in ok], axis=0)
    mean = s / n
    sd = np.sqrt(np.maximum(s2 / n - mean * mean, 0.0))
    return {"overall": float(np.mean([t["mean_err_cm"] for t in ok])), "axis_mean": mean.tolist(),
            "axis_sd": sd.tolist(), "ok": len(ok), "trials": len(trials)}


def fly_table(plants, *, seeds=range(10), scenarios=SCENARIOS, controllers=CONTROLLERS, workers: int = 2,
              log=print) -> dict:
    """``{plant name: {scenario: {label: aggregate}}}`` (see :func:`_aggregate`)."""
    jobs = [(name, s, c, seed, eff) for name, eff in plants.items() for s in scenarios for c in controllers
            for seed in seeds]
    res: dict = {}
    t0 = time.perf_counter()
    with ThreadPoolExecutor(max(1, workers)) as ex:
        for i, (job, out) in enumerate(ex.map(_fly, jobs), 1):
            res.setdefault(job[0], {}).setdefault(job[1], {}).setdefault(job[2], []).append(out)
            if i % 20 == 0:
                log(f"  {i}/{len(jobs)} trials, {time.perf_counter() - t0:.0f} s")
    return {p: {s: {c: _aggregate(v) for c, v in cs.items()} for s, cs in ss.items()} for p, ss in res.items()}


def criteria(table: dict, real: dict) -> list[dict]:
    """The issue's held-out pass criteria on one plant's table, each with its numbers."""
    out = []
    for scen in ("staff", "mixology"):
        sim = table[scen]["pregme"]
        r = real[scen]["pregme"]
        if sim["overall"] is not None:
            ratio = sim["overall"] / r["overall"]
            out.append({"criterion": f"{scen}: PreGME overall mean within ±30 % of {r['overall']:g} cm",
                        "sim": sim["overall"], "real": r["overall"], "ratio": ratio,
                        "pass": abs(ratio - 1.0) <= OVERALL_TOLERANCE})
        for i, ax in enumerate("xyz"):
            if sim["axis_mean"] is None or r["axis_sd"][i] is None:
                continue
            miss = sim["axis_mean"][i] - r["axis_mean"][i]
            out.append({"criterion": f"{scen}: PreGME mean |e_{ax}| within the paper's SD "
                                     f"({r['axis_mean'][i]:g} ± {r['axis_sd'][i]:g} cm)",
                        "sim": sim["axis_mean"][i], "real": r["axis_mean"][i], "miss": miss,
                        "pass": abs(miss) <= r["axis_sd"][i]})
        o = [table[scen][c]["overall"] for c in ("pregme", "baseline-2", "px4")]
        out.append({"criterion": f"{scen}: real order PreGME < Baseline II < Baseline I",
                    "sim": o, "real": [r["overall"], real[scen]["baseline-2"]["overall"], real[scen]["px4"]["overall"]],
                    "pass": None not in o and o[0] < o[1] < o[2]})
    return out


def effect_sensitivity(effects, *, seeds=SENSITIVITY_SEEDS, scenarios=("staff", "mixology"),
                       controllers=("pregme", "baseline-2", "px4"), workers: int = 2, log=print) -> dict:
    """Overall mean error (cm) on ``effects`` and on it with each effect off in turn:
    ``{"all": {scenario: {label: cm}}, "<effect> off": {...}}``."""
    plants = {"all": effects}
    for eff in EFFECTS:
        if effects.on(eff):
            plants[f"{eff} off"] = effects.replace(**{k: 0.0 for k in EFFECTS[eff]})
    table = fly_table(plants, seeds=seeds, scenarios=scenarios, controllers=controllers, workers=workers, log=log)
    return {p: {s: {c: v["overall"] for c, v in cs.items()} for s, cs in ss.items()} for p, ss in table.items()}


def reach(effects, *, seeds=(0, 1), scenarios=("staff", "mixology"), controller: str = "pregme",
          workers: int = 2, log=print) -> dict:
    """Why a miss: PreGME's overall mean error (cm) with each magnitude at the end of its plausible
    range (``hi``; also ``lo`` where that is negative), the others as in ``effects``:
    ``{"<magnitude>=<value>": {scenario: cm}}``, plus ``"base"``. Never used to fit anything."""
    from pregme.scenarios.plant_effects import MAGNITUDES

    group_of = {k: e for e, keys in EFFECTS.items() for k in keys}
    plants = {"base": effects}
    for k, m in MAGNITUDES.items():
        for v in ([m.hi] + ([m.lo] if m.lo < 0.0 else [])):
            effect = group_of[k]
            # an effect that is off gets its other magnitudes at their priors
            others = {} if effects.on(effect) else {q: MAGNITUDES[q].prior for q in EFFECTS[effect]}
            plants[f"{k}={v:g}"] = effects.replace(**(others | {k: v}))
    table = fly_table(plants, seeds=seeds, scenarios=scenarios, controllers=(controller,), workers=workers, log=log)
    return {p: {s: cs[controller]["overall"] for s, cs in ss.items()} for p, ss in table.items()}


def predict(*, plants=("ideal", "lab"), seeds=range(10), workers: int = 2, sensitivity: bool = True,
            log=print) -> dict:
    """The prediction record (module docstring): tables per plant, the criteria, the real numbers,
    and (``sensitivity``) each controller's sensitivity to each effect of the last plant."""
    profiles = {str(p) if not hasattr(p, "name") else p.name: load_plant(p) for p in plants}
    t0 = time.perf_counter()
    real = real_numbers()
    tables = fly_table(profiles, seeds=seeds, workers=workers, log=log)
    record = {"seeds": list(seeds), "plants": {n: e.as_dict() for n, e in profiles.items()},
              "real": real, "tables": tables,
              "criteria": {n: criteria(tables[n], real) for n in profiles}, "labels": LABELS}
    last = list(profiles)[-1]
    if sensitivity and not profiles[last].is_ideal:
        record["sensitivity"] = {"plant": last, "seeds": list(SENSITIVITY_SEEDS),
                                 "table": effect_sensitivity(profiles[last], workers=workers, log=log)}
        record["reach"] = {"plant": last, "seeds": [0, 1], "table": reach(profiles[last], workers=workers, log=log)}
    record["wall_s"] = round(time.perf_counter() - t0, 1)
    return record


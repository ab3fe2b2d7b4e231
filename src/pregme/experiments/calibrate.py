"""``pregme calibrate``: fit the ``lab`` plant profile to the baselines' real flights, and only theirs.

Targets (the paper's real flights, ``paper_data/experiments.csv``): the overall mean position error
of Baseline I (``px4``) and Baseline II (``baseline-2``) on staff (24 / 10 cm) and mixology
(11 / 9 cm), read from the notes of the ``overall_mean_err_*`` rows. Those rows' values and every
per-axis row are PreGME's real numbers: held out, never read here (:func:`baseline_targets` reads
the note column only; ``tests/test_real_flights.py`` changes them and shows the fit unchanged).

Procedure, on training seeds (:data:`TRAINING_SEEDS`, disjoint from the evaluation seeds 0-9):

1. **Sensitivity**: every magnitude (:data:`pregme.scenarios.plant_effects.MAGNITUDES`) moved from
   its lab prior by a quarter of its plausible range (up, or down where that leaves the range),
   the others at their priors; ``d ln(target) / d (magnitude / range)`` per target.
2. **Fit** the :data:`N_FITTED` magnitudes with the largest sensitivity (summed over targets);
   the rest stay at their priors. Objective::

       J = sum_targets ln(sim / real)^2 + REG_WEIGHT * sum_fitted ((x - prior) / (hi - lo))^2

   minimised by a coordinate search inside each range (start at the priors, step a quarter of the
   range, halved after a sweep without improvement) until ``budget`` evaluations are spent.
   A trial that fails (crash, divergence) counts as 100 cm: a profile that makes a baseline fall
   is penalised, never an exception.

One evaluation flies each baseline on each scenario on each training seed (8 trials). The result
(:func:`calibrate`) is a JSON record with its provenance (command, commit, seeds, budget, wall
time, sensitivity, fit) and a profile TOML that ships as ``lab``.
"""

from __future__ import annotations

import csv
import datetime
import json
import math
import re
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor
from importlib import resources
from pathlib import Path
from typing import Callable

from pregme.errors import ConfigError
from pregme.scenarios.plant_effects import MAGNITUDES, make_effects, profile_toml

TRAINING_SEEDS = (100, 101)
BASELINES = {"px4": "Baseline I", "baseline-2": "Baseline II"}
SCENARIOS = ("staff", "mixology")
EXPERIMENTS = {"staff_twirling": "staff", "mixology": "mixology"}  # experiments.csv -> scenario
N_FITTED = 4
REG_WEIGHT = 0.1
FAILED_TRIAL_CM = 100.0
DEFAULT_BUDGET = 24  # fit evaluations (the sensitivity adds one per magnitude, and the prior)

Evaluator = Callable[[object, tuple], dict]


def paper_csv() -> Path:
    return Path(str(resources.files("pregme.experiments").joinpath("paper_data", "experiments.csv")))


def baseline_targets(csv_path: str | Path | None = None) -> dict[tuple[str, str], float]:
    """``{(scenario, controller): real overall mean error, cm}`` of Baselines I and II, from the
    notes of the ``overall_mean_err_*`` rows ("baseline I 24 cm; baseline II 10 cm"). Only the
    ``experiment``, ``quantity`` and ``note`` columns are read: the values are PreGME's (held out)."""
    path = Path(csv_path) if csv_path is not None else paper_csv()
    out = {}
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            if not row["quantity"].startswith("overall_mean_err"):
                continue
            scenario = EXPERIMENTS.get(row["experiment"])
            found = re.search(r"baseline I (\d+(?:\.\d+)?) cm; baseline II (\d+(?:\.\d+)?) cm", row["note"])
            if scenario is None or found is None:
                continue
            out[(scenario, "px4")] = float(found.group(1))
            out[(scenario, "baseline-2")] = float(found.group(2))
    if len(out) != 4:
        raise ConfigError(f"{path}: expected the baselines' staff and mixology numbers in its notes, found {out}")
    return out


def fly_mean_errors(effects, seeds: tuple, *, pairs=None, workers: int = 2) -> dict:
    """Mean over ``seeds`` of each (scenario, controller)'s overall mean error (cm) on ``effects``;
    failed trials count as :data:`FAILED_TRIAL_CM`. Also ``"_failed"``: how many failed."""
    from pregme.sim.runner import run_trial

    pairs = pairs or [(s, c) for s in SCENARIOS for c in BASELINES]
    jobs = [(s, c, seed) for s, c in pairs for seed in seeds]

    def one(job):
        s, c, seed = job
        try:
            r = run_trial(s, c, seed=seed, plant_profile=effects)
        except Exception as err:  # a diverged or broken trial never takes the fit down
            return job, None, repr(err)
        e = r.metrics.get("mean_err_cm")
        return job, (e if r.status.name == "OK" and e is not None else None), r.status.name

    sums: dict = {}
    failed = 0
    with ThreadPoolExecutor(max(1, workers)) as ex:  # the compiled loop releases the GIL
        for (s, c, _), e, _ in ex.map(one, jobs):
            if e is None:
                failed += 1
                e = FAILED_TRIAL_CM
            sums.setdefault((s, c), []).append(e)
    out = {k: sum(v) / len(v) for k, v in sums.items()}
    out["_failed"] = failed
    return out


def objective(sim: dict, targets: dict, x: dict, fitted) -> float:
    """``J`` of the module docstring."""
    misfit = sum(math.log(sim[k] / v) ** 2 for k, v in targets.items())
    reg = sum(((x[k] - MAGNITUDES[k].prior) / (MAGNITUDES[k].hi - MAGNITUDES[k].lo)) ** 2 for k in fitted)
    return misfit + REG_WEIGHT * reg


def _git_commit() -> str | None:
    try:
        return subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10,
                              cwd=Path(__file__).parent).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def _key(k) -> str:
    return f"{k[0]}/{k[1]}"


def calibrate(out_dir: str | Path, *, budget: int = DEFAULT_BUDGET, seeds: tuple = TRAINING_SEEDS,
              n_fitted: int = N_FITTED, workers: int = 2, csv_path=None, evaluate: Evaluator | None = None,
              command: str = "pregme calibrate", log=print) -> dict:
    """Sensitivity, then the fit (module docstring); writes ``calibration.json`` and ``lab.toml``
    into ``out_dir`` and returns the record. ``evaluate(effects, seeds)`` flies (default
    :func:`fly_mean_errors`); a test passes its own."""
    if not (isinstance(budget, int) and 1 <= budget <= 500):
        raise ConfigError(f"--budget={budget!r} is not valid; valid: an integer in [1, 500] evaluations")
    if not (isinstance(n_fitted, int) and 1 <= n_fitted <= len(MAGNITUDES)):
        raise ConfigError(f"--fit={n_fitted!r} is not valid; valid: an integer in [1, {len(MAGNITUDES)}]")
    if any(s in range(0, 10) for s in seeds):
        raise ConfigError(f"--seeds={list(seeds)}: seeds 0-9 are the evaluation seeds; use training seeds (>= 10)")
    targets = baseline_targets(csv_path)
    evaluate = evaluate or (lambda eff, sd: fly_mean_errors(eff, sd, workers=workers))
    t0 = time.perf_counter()
    n_eval = 0
    prior = {k: m.prior for k, m in MAGNITUDES.items()}

    def run(x: dict) -> dict:
        nonlocal n_eval
        n_eval += 1
        return evaluate(make_effects(x, name="calibration"), tuple(seeds))

    log(f"calibrate: prior ({len(targets)} targets, seeds {list(seeds)})")
    base = run(prior)
    sens: dict = {}
    for k, m in MAGNITUDES.items():
        step = 0.25 * (m.hi - m.lo)
        x1 = m.prior + step if m.prior + step <= m.hi else m.prior - step
        sim = run(prior | {k: x1})
        dx = (x1 - m.prior) / (m.hi - m.lo)
        sens[k] = {_key(t): math.log(sim[t] / base[t]) / dx for t in targets}
        log(f"  sensitivity {k}: " + ", ".join(f"{t} {v:+.3f}" for t, v in sens[k].items()))
    ranked = sorted(MAGNITUDES, key=lambda k: -sum(abs(v) for v in sens[k].values()))
    fitted = ranked[:n_fitted]
    log(f"calibrate: fitting {fitted}")

    x = dict(prior)
    best_sim = base
    best_j = objective(base, targets, x, fitted)
    history = [{"x": {k: x[k] for k in fitted}, "J": best_j, "sim": {_key(t): best_sim[t] for t in targets}}]
    step = {k: 0.25 * (MAGNITUDES[k].hi - MAGNITUDES[k].lo) for k in fitted}
    used = 0
    while used < budget:
        improved = False
        for k in fitted:
            for sign in (1.0, -1.0):
                if used >= budget:
                    break
                m = MAGNITUDES[k]
                trial_x = min(max(x[k] + sign * step[k], m.lo), m.hi)
                if trial_x == x[k]:
                    continue
                cand = x | {k: trial_x}
                sim = run(cand)
                used += 1
                j = objective(sim, targets, cand, fitted)
                history.append({"x": {q: cand[q] for q in fitted}, "J": j, "sim": {_key(t): sim[t] for t in targets}})
                log(f"  eval {used}/{budget}: {k}={trial_x:.4g} J={j:.4f} (best {best_j:.4f})")
                if j < best_j:
                    x, best_j, best_sim, improved = cand, j, sim, True
                    break
        if not improved:
            step = {k: v / 2.0 for k, v in step.items()}
            if all(step[k] < 0.02 * (MAGNITUDES[k].hi - MAGNITUDES[k].lo) for k in fitted):
                break
    wall = time.perf_counter() - t0
    record = {
        "command": command,
        "commit": _git_commit(),
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "seeds": list(seeds),
        "controllers": BASELINES,
        "scenarios": list(SCENARIOS),
        "targets_cm": {_key(t): v for t, v in targets.items()},
        "objective": "sum ln(sim/real)^2 + REG_WEIGHT sum ((x - prior)/(hi - lo))^2 over the fitted magnitudes",
        "reg_weight": REG_WEIGHT,
        "budget": {"fit_evaluations": budget, "evaluations": n_eval,
                   "trials": n_eval * len(targets) * len(seeds), "wall_s": round(wall, 1), "workers": workers},
        "prior": prior,
        "prior_sim_cm": {_key(t): base[t] for t in targets},
        "sensitivity": sens,
        "fitted": fitted,
        "fit": {k: x[k] for k in fitted},
        "magnitudes": x,
        "fit_sim_cm": {_key(t): best_sim[t] for t in targets},
        "fit_rel_err": {_key(t): best_sim[t] / v - 1.0 for t, v in targets.items()},
        "fit_failed_trials": best_sim.get("_failed", 0),
        "objective_value": best_j,
        "history": history,
    }
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "calibration.json").write_text(json.dumps(record, indent=1) + "\n")
    provenance = {"command": command, "commit": record["commit"] or "unknown", "date": record["date"],
                  "fitted": fitted, "objective_value": round(best_j, 6),
                  "evaluations": n_eval, "seeds": list(seeds), "record": "lab_calibration.json"}
    (out / "lab.toml").write_text(profile_toml(make_effects(x, name="lab"), provenance))
    log(f"calibrate: {n_eval} evaluations in {wall:.0f} s; fit " +
        ", ".join(f"{_key(t)} {best_sim[t]:.2f} cm (real {v:g})" for t, v in targets.items()))
    return record


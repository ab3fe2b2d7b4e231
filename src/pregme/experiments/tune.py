"""``pregme tune``: a CMA-ES search for a faster-observer PreGME preset, on training seeds.

The search (rerunnable; a rerun with the same options resumes from the stored trials)
--------------------------------------------------------------------------------------
* Parameters, one value per loop (the same on every axis), searched in log space:
  position ``α_v, ε_v, K_p, Λ_p`` and attitude ``α_ω, ε_ω`` (:data:`PARAMETERS`). Envelopes,
  preset-trajectory rates, attitude gains and the gain function ``(w, d)`` stay the paper's.
* Start: the ``tuned`` preset of :mod:`pregme.control.config` (hand-picked faster observers).
* Feasibility first: every candidate goes through one hook, :func:`candidate_check` (today the
  conditions of Theorems 1-2, :func:`pregme.control.check_conditions` with its default bounds; the
  extended checker's margins and actuator feasibility join it there). A candidate that fails it is
  not flown; its cost is above every flown candidate's and grows with its total failing margin
  (:func:`infeasible_cost`), so CMA-ES is pushed back into the feasible set.
* Cost of a feasible candidate: the mean over the training scenarios (default figure8 and
  setpoint: a trajectory and a large step, so that gains that only suit one are not chosen) and
  ``n_seeds`` training flights each (seeds from :data:`~pregme.experiments.sweep.TRAINING_SEED_BASE`,
  never an evaluation seed) of Table I's compared error in the scored window (cm): the
  steady-state mean for setpoint, the mean ``‖e‖`` otherwise (:func:`trial_cost`). A flight that
  does not end ``OK`` costs ``PENALTY_CM`` in that mean, and a candidate with any failed training
  flight is never chosen as the result (its failures are counted in the history). Default 4
  training seeds per scenario (a crash that shows on one seed in four is seen).
* CMA-ES (the optional extra ``tune``: ``pip install 'pregme[tune]'``) draws its samples from a
  ``numpy.random.Generator`` seeded by ``search_seed``: no global random state, and the same
  options give the same search.

Output in ``out_dir``: ``pregme-tuned.json`` (best parameters, their controller options, cost,
the condition check, every generation's history) and ``pregme-tuned.toml`` (loadable with
:func:`pregme.control.load_config`; fly it with ``controller_options={"config": load_config(path)}``),
and the trials under ``trials/``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from pregme.errors import ConfigError
from pregme.experiments.sweep import TrialSpec, run_sweep, training_seeds

PENALTY_CM = 1000.0
#: Everything not searched comes from the paper preset (never silently changed); the search starts
#: from the ``tuned`` preset's values of the searched parameters.
BASE_PRESET = "paper"
START_PRESET = "tuned"


@dataclass(frozen=True)
class Parameter:
    """One searched parameter: ``loop.field`` with its bounds (the search clips to them)."""

    loop: str
    field: str
    low: float
    high: float


#: The searched parameters, in the order of the CMA-ES vector (each in log space).
PARAMETERS = (
    Parameter("position", "alpha", 0.05, 20.0),
    Parameter("position", "eps", 0.01, 0.95),
    Parameter("position", "K", 0.5, 20.0),
    Parameter("position", "Lambda", 0.5, 20.0),
    Parameter("attitude", "alpha", 0.05, 20.0),
    Parameter("attitude", "eps", 0.002, 0.95),
)


def _base(name: str = BASE_PRESET):
    from pregme.control.config import get_preset

    return get_preset(name)


def start_vector() -> np.ndarray:
    """Log of the start preset's values (x axis) of :data:`PARAMETERS`."""
    start = _base(START_PRESET)
    return np.log([getattr(getattr(start, p.loop), p.field)[0] for p in PARAMETERS])


def decode(x: np.ndarray) -> dict:
    """Controller options (PreGME config overrides) for the log-parameter vector ``x``, clipped."""
    x = np.asarray(x, dtype=float)
    if x.shape != (len(PARAMETERS),) or not np.all(np.isfinite(x)):
        raise ConfigError(f"x={x!r} is not valid; expected {len(PARAMETERS)} finite log-parameters")
    options: dict = {"preset": BASE_PRESET, "position": {}, "attitude": {}}
    for p, xi in zip(PARAMETERS, x):
        value = float(f"{float(np.clip(math.exp(xi), p.low, p.high)):.4g}")  # 4 digits: readable presets
        options[p.loop][p.field] = [value] * 3
    return options


def config_of(options: dict):
    """The validated PreGMEConfig that ``options`` describe."""
    base = _base()
    return base.replace(position=options["position"], attitude=options["attitude"],
                        name="pregme-tuned-search")


def feasibility(options: dict) -> tuple[bool, float, list[str]]:
    """:func:`candidate_check` of the configuration that ``options`` describe."""
    return candidate_check(config_of(options))


def candidate_check(config) -> tuple[bool, float, list[str]]:
    """The one gate every candidate passes before it is flown: whether it passes, its total failing
    margin (0 when it passes; used by :func:`infeasible_cost`) and the failures, one line each.

    Today: the conditions of Theorems 1-2 (:func:`pregme.control.check_conditions`, default bounds).
    Further checks (discrete-time margins, actuator feasibility) are added here and only here.
    """
    from pregme.control import check_conditions

    report = check_conditions(config)
    deficit = sum(max(0.0, -m) for a in report.axes for m in (a.margin_a, a.margin_b, a.margin_c)
                  if math.isfinite(m)) + sum(1.0 for a in report.axes
                                             for m in (a.margin_a, a.margin_b, a.margin_c)
                                             if not math.isfinite(m))
    return report.ok, deficit, report.failures()


def infeasible_cost(deficit: float) -> float:
    """Cost of a candidate failing the conditions by ``deficit`` in total: above every flown one,
    growing with the deficit (logarithmically: condition (c)'s margins are exponential in t_f)."""
    return PENALTY_CM * (1.0 + math.log1p(deficit))


def trial_cost(record: dict) -> float:
    """One training flight's cost, cm: Table I's compared error (steady-state mean for setpoint,
    where the error enters the band; the mean ‖e‖ otherwise); ``PENALTY_CM`` if it did not end OK."""
    from pregme.experiments.table import STEADY_STATE_SCENARIOS

    if record["status"] != "OK":
        return PENALTY_CM
    m = record["metrics"]
    scenario = Path(record["spec"]["scenario"]).stem
    value = m.get("steady_mean_err_cm") if scenario in STEADY_STATE_SCENARIOS else None
    value = m.get("mean_err_cm") if value is None else value
    return float(value) if value is not None else PENALTY_CM


def _cost(records: list[dict]) -> float:
    return float(np.mean([trial_cost(r) for r in records]))


def run_tuning(out_dir: str | Path, *, iterations: int = 20, population: int = 8, n_seeds: int = 4,
               scenarios: tuple[str, ...] = ("figure8", "setpoint"), duration_s: float | None = 10.0,
               sigma0: float = 0.5,
               search_seed: int = 0, workers: int | None = None, progress: bool = True,
               trial_fn=None) -> dict:
    """Run the CMA-ES search described in the module docstring; returns the best preset's record.

    Parameters
    ----------
    out_dir : path
        Output directory (trials, ``pregme-tuned.json``, ``pregme-tuned.toml``).
    iterations : int
        CMA-ES generations (>= 1).
    population : int
        Candidates per generation (>= 2).
    n_seeds : int
        Training flights per candidate (seeds 1_000_000 ..).
    scenarios : tuple of str
        Training scenarios.
    duration_s : float or None
        Training flight length, s (None: the scenario's).
    sigma0 : float
        Initial step in log-parameter space (> 0).
    search_seed : int
        Seed of the search's own generator.
    workers : int, optional
        Worker processes for the flights.
    trial_fn : callable, optional
        Replaces the simulator (tests).
    """
    try:
        import cma
    except ImportError:
        raise ConfigError("pregme tune needs CMA-ES: install the optional extra, pip install 'pregme[tune]'") from None
    if population < 2:
        raise ConfigError(f"population={population!r} is not valid; expected an integer >= 2")
    if not (sigma0 > 0 and math.isfinite(sigma0)):
        raise ConfigError(f"sigma0={sigma0!r} is not valid; expected a finite number > 0")
    from tqdm.auto import tqdm

    if trial_fn is None:
        from pregme.scenarios import load_scenario

        for scenario in scenarios:
            load_scenario(scenario)  # a bad name fails here, not in every flight
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(search_seed)
    seeds = training_seeds(n_seeds)
    es = cma.CMAEvolutionStrategy(start_vector(), sigma0, {
        "popsize": population, "maxiter": iterations, "verbose": -9, "seed": float("nan"),
        "randn": lambda *shape: rng.standard_normal(shape)})
    history, best = [], {"cost_cm": math.inf}
    bar = tqdm(total=iterations, disable=not progress, desc="tune", unit="gen", dynamic_ncols=True)
    try:
        for gen in range(iterations):
            xs = es.ask()
            candidates = [decode(x) for x in xs]
            checks = [feasibility(o) for o in candidates]
            specs = [TrialSpec(scenario, "pregme", seed, label=f"g{gen:03d}-c{k:02d}", duration_s=duration_s,
                               controller_options=o)
                     for k, (o, (ok, _, _)) in enumerate(zip(candidates, checks)) if ok
                     for scenario in scenarios for seed in seeds]
            records = run_sweep(specs, out_dir, trial_fn=trial_fn, workers=workers, progress=False) if specs else []
            by_label: dict[str, list[dict]] = {}
            for r in records:
                by_label.setdefault(r["spec"]["label"], []).append(r)
            costs, failed = [], []
            for k, (o, (ok, deficit, failures)) in enumerate(zip(candidates, checks)):
                flown = by_label[f"g{gen:03d}-c{k:02d}"] if ok else []
                n_failed = sum(r["status"] != "OK" for r in flown)
                cost = _cost(flown) if ok else infeasible_cost(deficit)
                costs.append(cost)
                failed.append(n_failed)
                if ok and n_failed == 0 and cost < best["cost_cm"]:
                    best = {"cost_cm": cost, "options": o, "generation": gen, "candidate": k}
            es.tell(xs, costs)
            history.append({"generation": gen, "costs_cm": costs, "feasible": sum(c[0] for c in checks),
                            "failed_flights": failed, "best_cm": best["cost_cm"]})
            bar.update(1)
            bar.set_postfix(best_cm=f"{best['cost_cm']:.2f}")
    finally:
        bar.close()
    if not math.isfinite(best["cost_cm"]):
        raise ConfigError("no candidate passed the checks and flew every training flight to the end; "
                          "try a smaller --sigma or more --iterations")
    record = {
        "name": "pregme-tuned (CMA-ES search)", "objective_cm": best["cost_cm"],
        "objective": f"mean of Table I's compared error (cm) over {n_seeds} training flight(s) each of "
                     f"{', '.join(scenarios)}"
                     f"{'' if duration_s is None else f' ({duration_s:g} s)'}, scored window",
        "controller": "pregme", "controller_options": best["options"],
        "parameters": {f"{p.loop}.{p.field}": best["options"][p.loop][p.field][0] for p in PARAMETERS},
        "found_at": {"generation": best["generation"], "candidate": best["candidate"]},
        "search": {"iterations": iterations, "population": population, "training_seeds": seeds,
                   "sigma0": sigma0, "search_seed": search_seed, "base_preset": BASE_PRESET,
                   "parameters": [f"{p.loop}.{p.field} in [{p.low:g}, {p.high:g}]" for p in PARAMETERS]},
        "conditions_ok": feasibility(best["options"])[0],
        "history": history,
    }
    (out_dir / "pregme-tuned.json").write_text(json.dumps(record, indent=1))
    (out_dir / "pregme-tuned.toml").write_text(preset_toml(record))
    return record


def preset_toml(record: dict) -> str:
    """The best preset as a config file for :func:`pregme.control.load_config`."""
    opts = record["controller_options"]
    lines = [f"# {record['name']}: {record['objective']} = {record['objective_cm']:.3f} cm",
             f'preset = "{opts["preset"]}"', 'name = "pregme-tuned-search"']
    for loop in ("position", "attitude"):
        lines.append(f"\n[{loop}]")
        lines += [f"{k} = {v[0]!r}" for k, v in opts[loop].items()]
    return "\n".join(lines) + "\n"


#: The search result shipped with the package (written by ``pregme tune``; absent until run).
SHIPPED_RESULT = "presets/pregme-tuned-search.json"
SEARCH_LABEL = "pregme-search"


def tuned_controller(path: str | Path | None = None) -> tuple[str, str, dict] | None:
    """``(label, controller, options)`` of a search result to fly beside the others, or None.

    Parameters
    ----------
    path : path, optional
        A ``pregme-tuned.json`` from :func:`run_tuning`; default the one shipped with the package.
    """
    if path is None:
        res = resources.files("pregme.experiments").joinpath(SHIPPED_RESULT)
        if not res.is_file():
            return None
        text = res.read_text()
    else:
        try:
            text = Path(path).read_text()
        except OSError as err:
            raise ConfigError(f"--tuned={str(path)!r} cannot be read: {err.strerror}") from None
    record = json.loads(text)
    return (SEARCH_LABEL, record["controller"], record["controller_options"])

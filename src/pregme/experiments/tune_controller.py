"""``pregme tune [--controller NAME]`` (default pregme): the one tuner, for every controller, with the
same objective, budget and optimiser, on training seeds only (issue 12: a fair benchmark; issue 25:
two rows per controller, never worse than the start, convergence; ``docs/fair-benchmark.md``).

The rows
--------
Every controller gets two rows at the same budget (``--row``): ``tuned`` (:func:`tuned_label`,
``"<controller> (tuned)"``): no gate, only flights count; ``robust`` (``"<controller> (robust)"``):
every candidate must first pass the linearised discrete-time margins (6 dB / 30° / 10 ms on every
loop and axis), the same analysis for every controller (:func:`row_gate`: the PreGME family by
:mod:`pregme.control.margins` through :func:`certify_gate` with ``checks=("margins",)``, PX4 and
INDI by :mod:`pregme.controllers.peer_margins`). Theorems 1-2 and feasibility exist only for the
PreGME family: they are reported with its result (``pregme_extras``) and gate nothing unless a
robust run names them in ``gate_checks`` (then the provenance lists them as ``one_sided_extras``).

**The start** (:func:`start_candidates`): the defaults and the shipped presets (the tuner's preset
of this controller; for the PreGME family also the hand-derived ``tuned``) that pass the row's gate
are flown on the search's training flights; the best is the search's start, every one stays a
candidate, and the best start also flies the confirmation, so the result, the lowest mean over the
same flights, is never worse than its start (``never_worse_than_start``, ``start.kept``). Where none
passes, the start is the first candidate of a deficit-only search (:func:`certified_start`, nothing
flown) and ``start.none_passes_gate`` says so.

**Convergence** (:func:`run_row`): ``--search-seed 0 1`` runs independent searches; the row's
preset is the best, with every search's curve (``curve``: each evaluation's cost and the best so far,
the starts first) and their agreement (:func:`search_agreement`: the objectives' spread within
:data:`AGREEMENT_TOL`), drawn as ``<controller>-<row>-convergence.png``.

The search
----------
* **Space**: the controller's own :class:`~pregme.controllers.space.ParameterSpace`, declared next
  to its defaults (:func:`pregme.controllers.registry.parameter_space`), searched in its unit cube
  (log or linear per parameter), starting from the start above.
* **Optimiser**: CMA-ES (the optional extra ``tune``: the ``cma`` package) in the unit cube with
  the cube as its bounds, the same initial step ``sigma0`` (in unit-cube coordinates) and
  population for every controller; its samples come from a ``numpy.random.Generator`` seeded by
  ``search_seed`` (no global random state: the same options give the same search, and a rerun
  resumes from the stored flights).
* **Budget**: ``iterations × population`` evaluations (default 20 × 8 = 160) for every controller;
  one evaluation flies every training scenario on ``n_seeds`` training seeds (default 3), plus the
  starts' evaluations and the confirmation's ``(confirm_top + 1) × scenarios × confirm_seeds``
  flights (default 4 × 6 × 4 = 96, 3 % of the search's 2 880; the + 1: the start, where the search
  did not re-find it).
* **Confirmation** (issue 11 item 5: failed trials penalised over more training seeds; every
  controller alike): after the search, the ``confirm_top`` (``--confirm-top``, 3) best distinct
  flown candidates fly every training scenario on ``confirm_seeds`` (``--confirm-seeds``, 4)
  further training seeds, and the result is the one with the lowest mean cost over all its
  flights (search + confirmation: 36 by default). A failed flight costs ``FAILURE_PENALTY_CM``
  wherever it happens, so a candidate whose rare failure the search's 2 seeds missed loses to one
  that flies them all; the minimum over noisy evaluations also stops rewarding a lucky seed.
  ``objective_cm`` is that mean, ``search_objective_cm`` the search's; ``confirmation`` lists
  each confirmed candidate.
* **Objective** (lower is better, cm), the mean over those flights of :func:`trial_cost`:
  Table I's compared error in the scored window (the steady-state mean for setpoint, the mean
  ``‖e‖`` otherwise) ``+ BAND_WEIGHT_CM × band_violation_frac`` (the fraction of scored samples
  with ``|e_i|`` at or beyond the scenario's band, 5 cm = the paper's ρ∞ of position, on any axis:
  the same envelope for every controller, since the peers have none of their own), and
  ``FAILURE_PENALTY_CM`` for a flight that does not end OK (crash, divergence, fly-away, error).
* **Seeds**: only :func:`~pregme.experiments.sweep.training_seeds` (1 000 000 up); every spec is
  checked before it flies (:func:`check_training_only`), so no evaluation seed (0 .. 999 999) can
  enter tuning. Evaluation of a tuned preset is the benchmark's business, on its own seeds.
* **The certify gate** (the robust row of the PreGME family, :data:`CERTIFIED_FAMILY`: pregme,
  baseline-2, baseline-3, gme-linear; issue 11 item 5; by default its margins check alone, the
  robust row of every controller; the checks below apply where ``gate_checks`` names them): every
  candidate's configuration (built by the
  controller's own factory, so an ablation's switch is in it) must pass the extended checker
  :func:`pregme.control.certify.certify` on the tuning vehicle before it flies. A refused candidate
  is not flown and costs ``FAILURE_PENALTY_CM × (1 + log1p(deficit))`` (:func:`certificate_deficit`),
  above every flown one, so it can never be the result (the result is checked again at the end).
  Where the defaults themselves are refused (the paper preset fails Theorem 1-2's condition (c)),
  the search starts from the hand-picked ``tuned`` preset's values if they pass (the repository's
  own gate-passing PreGME preset), else from the first candidate a deficit-only CMA-ES finds that
  passes (:func:`certified_start`; no flight, so no part of the flight budget). The gate only restricts
  PreGME: it is a handicap, never an advantage, and the provenance says so. ``gate_checks``
  (``--gate-checks``) names which of certify's checks it runs (default all three, with the theorem
  repair below); ``gate_scenarios`` (``--gate-scenarios NAME|all``) adds those scenarios'
  feasibility with the coupling of each candidate's nominal flight (seed-free; about 1 s a scenario
  and candidate, so off by default): certified candidates that crashed on the cart in a 4 × 6 run
  were certified without it. Any other ``reject(options) -> (ok, deficit, failures)`` can replace it
  (``reject=None``: no gate).
* **The theorem repair** (:func:`theorem_repair`; on wherever the gate runs the theorems check,
  ``--no-repair`` turns it off, ``--repair-margin`` sets m, default 1 %). The hand-derived
  ``tuned`` preset passes all three checks but sits on the boundary of Theorem 1-2's conditions
  (a) and (c) (position Λ_p K_p = 4.05 against the bound δ_f/ρ∞ = 4; attitude Λ_q K_q = 58, about
  what (c) needs): without the repair every CMA-ES candidate around it fails a theorem condition
  (24 of 24 at σ0 0.2 and at 0.05), so the full gate flies nothing. These conditions are bounds on
  gain products, ρ0 and c, so before the gate each candidate is moved, deterministically, onto the
  set where they hold, reading only :func:`~pregme.control.conditions.check_conditions`' report
  of its configuration:

  - where (a) fails (κ_f = δ_f/(Λ_i λmin(K)) ≥ min(ρ∞_i, ρ0_i − e0_i)), and (c) in a loop whose
    ρ0 is not searched or is at its bound (the attitude loop: κ_b must stay below
    (ρ0 − ρ∞) e^{−l t_f} + ρ∞ − e0), every K and Λ of that loop is multiplied by √s, with s the
    least factor that meets every axis's bound × (1 + m): Λ_i λmin(K) grows by s, κ shrinks by
    1/s, and the loop's K/Λ ratios (what the margins see besides the product) are kept;
  - where (b) or (c) fails, the loop's ρ0 is raised to the checker's own ``rho0_min`` × (1 + m);
    at ρ0's bound, c to the checker's ``c_min`` × (1 + m);
  - values stay inside the space (clipped), only failing conditions move anything, and only
    upwards; the check is repeated (:data:`REPAIR_PASSES`) since each raise relaxes the others.

  The gate is unchanged: the repaired candidate must pass the full :func:`certify`, and it is
  what flies and what the result holds (``repaired`` in the result: each changed value, before
  and after); CMA-ES is told its cost at the point it sampled (the repair is a fixed map, so the
  search still sees where margins and feasibility refuse). Measured around ``tuned``
  (``python benchmarks/tune_gate_acceptance.py``, 3 first generations of 8 per σ0, nothing flown):
  the full gate accepts 8 of 24 repaired candidates at σ0 0.05 (0 of 24 raw; the stability half
  ``margins feasibility`` alone accepts 12 of 24 raw) and 0 of 24 at 0.2, where the theorems hold
  for 19 of 24 after the repair and the step's feasibility (22 of 24: a rotor below 0 N) and the
  attitude phase margin (19) refuse them (the stability half alone: 1 of 24); at 0.05 the
  refusals are the step's feasibility (9 of 16) and the position margins (8).
  At σ0 0.2 the search still gets going, as the refused candidates' deficit steers it: a 10 × 8
  search with a stand-in objective (nothing flown) passed 0, 0, 1, 3, 1, 3, 2, 3, 2, 3 of 8 per
  generation (18 of 80); at 0.05 it flies from the first generation.

Output in ``out_dir``: ``<controller>-<row>.json``, the preset with its provenance (row, space,
values, options, the start and its candidates, objective and its weights, budget, training seeds
and scenarios, optimiser and version, the gate, the PreGME family's extras, the commit and the
command that regenerate it, wall time, every generation's costs, the curve, every search and their
agreement), ``<controller>-<row>-search<seed>.json`` per search, ``<controller>-<row>-convergence.png``
and the flights under ``trials/``. Shipped presets live in ``presets/tuned/<controller>.json``
(the tuned row) and ``presets/tuned/<controller>-robust.json`` (package data;
:func:`shipped_presets`), flown as the rows ``"<controller> (tuned)"`` / ``"<controller> (robust)"``
(:func:`tuned_label`) by ``pregme reproduce`` and ``pregme table``.
"""

from __future__ import annotations

import functools

import json
import math
import shlex
import subprocess
import time
from importlib import resources
from pathlib import Path

import numpy as np

from pregme.errors import ConfigError
from pregme.experiments.sweep import TRAINING_SEED_BASE, TrialSpec, run_real_trial, run_sweep, training_seeds

#: The training scenarios: the paper's six experiments.
TRAINING_SCENARIOS = ("setpoint", "circle", "figure8", "staff", "mixology", "cart")
FAILURE_PENALTY_CM = 1000.0
BAND_WEIGHT_CM = 10.0
ITERATIONS, POPULATION, N_SEEDS, SIGMA0 = 20, 8, 3, 0.2
#: The two tuned rows of every controller, at the same budget: ``tuned`` flies every candidate (only
#: flights count); ``robust`` flies only candidates that pass the discrete-time margins (every
#: controller alike; :data:`ROBUST_CHECKS`).
ROWS = ("tuned", "robust")
ROBUST_CHECKS = ("margins",)
#: Two searches (different ``--search-seed``) agree when their training objectives are within this
#: fraction of the lower one.
AGREEMENT_TOL = 0.05
#: The confirmation (every controller): the CONFIRM_TOP best flown candidates fly CONFIRM_SEEDS more
#: training seeds, and the result is the best over all its flights.
CONFIRM_SEEDS, CONFIRM_TOP = 4, 3
PRESET_DIR = "presets/tuned"
GATE_CHECKS = ("theorems", "margins", "feasibility")
GATE_TEXT = ("pregme.control.certify.certify(config, vehicle) with its defaults and the checks named "
             "(theorems: Theorems 1-2; margins: discrete-time margins >= 6 dB / 30 deg / 10 ms at 250/100 Hz "
             "with the vehicle's motor lag; feasibility: the setpoint step's actuator demands and, for the scenarios "
             "listed under 'scenarios', theirs with the coupling of the candidate's nominal flight): a candidate that "
             "fails it is not flown and costs "
             "failure_penalty_cm x (1 + log1p(deficit)). It restricts only the PreGME family (a handicap, "
             "never an advantage): the peers have no checker and search their whole space.")
CONFIRM_TEXT = ("after the search, the confirm_top best distinct flown candidates fly every training scenario on "
                "the further training seeds listed; each one's cost is its mean over all its flights (a failed "
                "flight costs failure_penalty_cm), and the result is the lowest; the same rule for every "
                "controller")
PEER_GATE_TEXT = ("pregme.controllers.peer_margins.analyse_peer_margins(controller, vehicle, **options): the "
                  "discrete-time margins >= 6 dB / 30 deg / 10 ms of the linearised loop (position samples at 100 Hz, "
                  "the vehicle's motor lag, the controller's own inner rates), the PreGME family's thresholds and "
                  "timing: a candidate that fails it is not flown and costs failure_penalty_cm x (1 + log1p(deficit))")
START_TEXT = ("the start is the best, on the search's training flights, of the defaults and the shipped presets "
              "(the tuner's preset of this controller and, for the PreGME family, the hand-derived 'tuned') that pass "
              "the row's gate; every start that passes is flown and stays a candidate, the best start flies the "
              "confirmation too, so the result (the lowest mean over the same flights) is never worse than it; "
              "where none passes, the start is the first candidate of a deficit-only search (nothing flown) and "
              "none_passes_gate says so")
FEASIBLE_START_GENERATIONS = 60
#: The theorem repair (:func:`theorem_repair`): how far inside each bound it moves a candidate, and
#: the largest margin allowed; passes of (check, raise) before the gate decides.
REPAIR_MARGIN, REPAIR_MARGIN_MAX, REPAIR_PASSES = 0.01, 0.5, 6
REPAIR_TEXT = ("before the gate, each candidate is moved onto the set where Theorems 1-2's conditions hold, "
               "from check_conditions' report: where (a) fails, and (c) in a loop whose rho0 is not searched or "
               "at its bound, every K and Lambda of that loop is scaled by sqrt(s), the least s that meets every "
               "axis's bound times (1 + margin) (Lambda_i lambda_min(K) times s, kappa over s, their ratios kept); "
               "where (b) or (c) fails, the loop's rho0 is raised to the checker's rho0_min x (1 + margin), or at "
               "its bound c to c_min x (1 + margin); values clipped to the space; repeated up to 'passes' times. "
               "Only what fails is moved, only upwards; the full gate then judges the moved candidate, which is "
               "what flies; CMA-ES is told its cost at the point it sampled.")
#: Where the gate refuses a PreGME-family controller's defaults (the paper preset fails Theorem 1-2's
#: condition (c)), its search starts from this preset's values if they pass (:func:`fallback_start`).
FALLBACK_PRESET = "tuned"
#: Controllers whose candidates must pass :func:`pregme.control.certify.certify` before they fly.
#: The gate only restricts them (a handicap, never an advantage): the peers have no checker, and a
#: PreGME candidate the checker refuses is not flown even where it might fly well.
CERTIFIED_FAMILY = ("pregme", "baseline-2", "baseline-3", "gme-linear")


def tuned_label(controller: str, row: str = "tuned") -> str:
    """The row name of ``controller``'s tuned preset in every table, e.g. ``"px4 (tuned)"`` or, for
    the margins-gated row, ``"px4 (robust)"`` (the registered ``pregme-checked`` is a hand-picked
    preset, not this tuner's result)."""
    _check_row(row)
    return f"{controller} ({row})"


def _check_row(row) -> None:
    if row not in ROWS:
        raise ConfigError(f"row={row!r} is not valid; expected one of: {', '.join(ROWS)}")


def tuned_controller_of(label: str) -> str | None:
    """The controller whose tuned row ``label`` is (:func:`tuned_label`), else None."""
    suffix = tuned_label("")
    return label[: -len(suffix)] if label.endswith(suffix) and len(label) > len(suffix) else None


def row_of_label(label: str) -> tuple[str, str] | None:
    """``(controller, row)`` of a tuner row's label (:func:`tuned_label`), else None."""
    for row in ROWS:
        suffix = f" ({row})"
        if label.endswith(suffix) and len(label) > len(suffix):
            return label[: -len(suffix)], row
    return None


def check_training_only(specs) -> None:
    """Raise unless every spec flies a training seed (>= ``TRAINING_SEED_BASE``)."""
    bad = [s for s in specs if s.seed < TRAINING_SEED_BASE]
    if bad:
        raise ConfigError(f"seed={bad[0].seed} is an evaluation seed and may not enter tuning; "
                          f"training seeds are >= {TRAINING_SEED_BASE}")


def band_violation_frac(series: dict, window, band_m: float) -> float | None:
    """Fraction of samples in ``window`` (t0, t1) with ``|e_i| >= band_m`` on any axis (None if none)."""
    t = np.asarray(series["t"], dtype=float)
    err = np.asarray(series["err"], dtype=float)
    mask = (t >= window[0]) & (t <= window[1]) & np.all(np.isfinite(err), axis=1)
    if not mask.any():
        return None
    return float(np.mean(np.any(np.abs(err[mask]) >= band_m, axis=1)))


def tuning_trial(spec: TrialSpec, vehicle: str = "paper"):
    """A training flight in the simulator (on ``vehicle``), its metrics with ``band_violation_frac``
    (module level: picklable for worker processes)."""
    from pregme.experiments.flight_comparison import trial_on_vehicle
    from pregme.scenarios import load_scenario

    result = run_real_trial(spec) if vehicle == "paper" else trial_on_vehicle(vehicle, spec)
    window = result.metrics.get("window_s")
    if window is not None and "t" in result.series:
        band = load_scenario(spec.scenario).steady_band_m
        result.metrics["band_violation_frac"] = band_violation_frac(result.series, window, band)
    return result


def trial_cost(record: dict) -> float:
    """One training flight's cost, cm (module docstring)."""
    if record["status"] != "OK":
        return FAILURE_PENALTY_CM
    m = record["metrics"]
    scenario = Path(record["spec"]["scenario"]).stem
    value = m.get("steady_mean_err_cm") if scenario == "setpoint" else None
    value = m.get("mean_err_cm") if value is None else value
    if value is None or not math.isfinite(value):
        return FAILURE_PENALTY_CM
    band = m.get("band_violation_frac")
    return float(value) + (BAND_WEIGHT_CM * float(band) if band is not None else 0.0)


def rejected_cost(deficit: float) -> float:
    """Cost of a candidate the rejection hook refused, by its total deficit: above every flown one."""
    return FAILURE_PENALTY_CM * (1.0 + math.log1p(max(0.0, deficit)))


def _commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        return (out.stdout.strip() or None) if out.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None


def _durations(scenarios, scored_s: float | None) -> dict:
    """Flight length per scenario: its own (None), or the start of its scored window + ``scored_s``."""
    from pregme.scenarios import load_scenario

    out = {}
    for name in scenarios:
        sc = load_scenario(name)  # a bad name fails here, not in every flight
        out[name] = None if scored_s is None else min(sc.duration_s, sc.window[0] + scored_s)
    return out


def tuning_command(controller: str, out_dir, *, iterations: int, population: int, n_seeds: int,
                   scenarios, scored_s, sigma0: float, search_seed, gate_checks=None, repair=None,
                   theorems_gated: bool = False, confirm_seeds: int = CONFIRM_SEEDS,
                   confirm_top: int = CONFIRM_TOP, gate_scenarios=(), row: str = "tuned") -> str:
    """The command line that reruns this search (``search_seed``: one seed or several)."""
    seeds = [search_seed] if isinstance(search_seed, int) else list(search_seed)
    argv = ["pregme", "tune", "--controller", controller, "--iterations", str(iterations), "--population",
            str(population), "--seeds", str(n_seeds), "--sigma", f"{sigma0:g}", "--search-seed",
            *[str(x) for x in seeds]]
    if row != "tuned":
        argv += ["--row", row]
    if tuple(scenarios) != TRAINING_SCENARIOS:
        argv += ["--scenarios", *scenarios]
    if scored_s is not None:
        argv += ["--scored", f"{scored_s:g}"]
    if gate_checks is not None and row == "robust" and tuple(gate_checks) != ROBUST_CHECKS:
        argv += ["--gate-checks", *gate_checks]
    if theorems_gated and repair is None:
        argv += ["--no-repair"]
    elif repair is not None and repair.get("margin", REPAIR_MARGIN) != REPAIR_MARGIN:
        argv += ["--repair-margin", f"{repair['margin']:g}"]
    if confirm_seeds != CONFIRM_SEEDS:
        argv += ["--confirm-seeds", str(confirm_seeds)]
    if confirm_top != CONFIRM_TOP:
        argv += ["--confirm-top", str(confirm_top)]
    if gate_scenarios:
        argv += ["--gate-scenarios", *gate_scenarios]
    return shlex.join(argv + ["--out", str(out_dir)])


def preset_name(controller: str, row: str = "tuned") -> str:
    """File name of a tuning result: ``<controller>-tuned.json`` or ``<controller>-robust.json``."""
    _check_row(row)
    return f"{controller}-{row}.json"


def _values_key(values: dict) -> str:
    import hashlib
    return hashlib.sha1(json.dumps(values, sort_keys=True).encode()).hexdigest()[:10]


def start_candidates(controller: str, space, defaults: dict) -> list[tuple[str, dict]]:
    """Where a search may start: the defaults, the shipped tuner preset of ``controller`` (any row)
    and, for the PreGME family, the hand-derived ``tuned`` preset; each inside the space, distinct."""
    out = [("defaults", defaults)]
    root = resources.files("pregme.experiments").joinpath(PRESET_DIR)
    if root.is_dir():
        for entry in sorted(root.iterdir(), key=lambda p: p.name):
            if entry.name in (f"{controller}.json", f"{controller}-robust.json"):
                record = json.loads(entry.read_text())
                try:
                    out.append((f"shipped preset {PRESET_DIR}/{entry.name}", space.check(record["values"])))
                except (ConfigError, KeyError):
                    pass
    fallback = fallback_start(space)
    if fallback is not None:
        out.append((f"preset {fallback[0]!r}", fallback[1]))
    unique, seen = [], set()
    for name, values in out:
        key = _values_key(values)
        if key not in seen:
            seen.add(key)
            unique.append((name, values))
    return unique


def run_controller_tuning(controller: str, out_dir, *, iterations: int = ITERATIONS, population: int = POPULATION,
                          n_seeds: int = N_SEEDS, scenarios=TRAINING_SCENARIOS, scored_s: float | None = None,
                          sigma0: float = SIGMA0, search_seed: int = 0, workers: int | None = None,
                          backend: str = "process", progress: bool = True, trial_fn=None, reject="row",
                          row: str = "tuned", vehicle: str = "paper", gate_checks=None, repair="theorems",
                          repair_margin: float = REPAIR_MARGIN, confirm_seeds: int = CONFIRM_SEEDS,
                          confirm_top: int = CONFIRM_TOP, gate_scenarios=(), starts=None,
                          write: bool = True) -> dict:
    """Tune ``controller`` for ``row`` as the module docstring says; returns the preset record (also
    written to ``out_dir/<controller>-<row>.json`` unless ``write`` is False).

    Parameters
    ----------
    controller : str
        A registered controller with a parameter space.
    out_dir : path
        Output directory (flights, the preset).
    iterations, population : int
        CMA-ES generations (>= 1) and candidates per generation (>= 2).
    n_seeds : int
        Training flights per scenario and candidate (default 3).
    scenarios : sequence of str
        Training scenarios (default the paper's six).
    scored_s : float or None
        Fly each scenario only up to this many seconds into its scored window (None: all of it).
    sigma0 : float
        Initial CMA-ES step in unit-cube coordinates, in (0, 1].
    search_seed : int
        Seed of the search's own generator.
    trial_fn : callable, optional
        Replaces the simulator (tests); default :func:`tuning_trial`.
    row : "tuned" or "robust"
        ``tuned``: no gate; ``robust``: every candidate must pass the discrete-time margins first
        (:func:`row_gate`).
    reject : "row", callable or None
        ``reject(options) -> (ok, deficit, failures)``: candidates not to fly. Default ``"row"``: the
        row's gate (:func:`row_gate`); a callable replaces it (tests); None: no gate.
    vehicle : str
        The tuning vehicle: its nominal numbers give vehicle-dependent defaults and the gate judges
        candidates on it (the flights use ``paper``).
    gate_checks : subset of :data:`GATE_CHECKS` or None
        The robust row's checks (default :data:`ROBUST_CHECKS`; the PreGME family may add
        ``theorems``, ``feasibility``).
    repair : "theorems", callable or None
        ``repair(values) -> (values, changes)`` applied to every candidate before the gate (module
        docstring, "The theorem repair"). Default ``"theorems"``: :func:`theorem_repair` wherever
        the gate runs the theorems check, else none; None: no repair.
    repair_margin : float
        How far inside each theorem bound the repair moves a candidate, a fraction in
        (0, :data:`REPAIR_MARGIN_MAX`].
    confirm_seeds, confirm_top : int
        The confirmation (module docstring): the ``confirm_top`` (>= 1) best flown candidates and
        the start fly ``confirm_seeds`` (>= 0; 0: no confirmation) further training seeds.
    starts : list of (name, values), optional
        Where the search may start (default :func:`start_candidates`): each that passes the gate
        flies the training flights, the best is the search's start and stays a candidate.
    """
    try:
        import cma
    except ImportError:
        raise ConfigError("pregme tune needs CMA-ES: install the optional extra, pip install 'pregme[tune]'") from None
    from tqdm.auto import tqdm

    from pregme.controllers.registry import parameter_space

    space = parameter_space(controller)
    _check_row(row)
    gate = None
    if isinstance(reject, str):
        if reject != "row":
            raise ConfigError(f"reject={reject!r} is not valid; expected 'row', None or a callable")
        reject, checks = row_gate(controller, row, vehicle, checks=gate_checks, scenarios=tuple(gate_scenarios))
        if reject is not None:
            one_sided = [c for c in checks if c not in ROBUST_CHECKS]
            gate = {"checks": checks, "rule": GATE_TEXT if controller in CERTIFIED_FAMILY else PEER_GATE_TEXT,
                    "left_out": [c for c in GATE_CHECKS if c not in checks],
                    "one_sided_extras": one_sided, "scenarios": list(gate_scenarios)}
    elif reject is not None:
        gate = {"checks": ["custom"], "rule": "a caller's reject hook", "left_out": [], "one_sided_extras": [],
                "scenarios": []}
    repair_record = None
    _check_repair_margin(repair_margin)
    if isinstance(repair, str):
        if repair != "theorems":
            raise ConfigError(f"repair={repair!r} is not valid; expected 'theorems', None or a callable")
        repair = (theorem_repair(controller, vehicle, repair_margin)
                  if gate is not None and "theorems" in gate["checks"] else None)
        if repair is not None:
            repair_record = {"name": "theorems", "rule": REPAIR_TEXT, "margin": repair_margin,
                             "passes": REPAIR_PASSES}
    elif repair is not None:
        repair_record = {"name": getattr(repair, "__name__", "custom"), "rule": "a caller's repair hook"}
    for name, value, low in (("iterations", iterations, 1), ("population", population, 2),
                             ("confirm_seeds", confirm_seeds, 0), ("confirm_top", confirm_top, 1),
                             ("search_seed", search_seed, 0)):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            raise ConfigError(f"{name}={value!r} is not valid; expected an integer >= {low}")
    if not (isinstance(sigma0, (int, float)) and 0.0 < sigma0 <= 1.0):
        raise ConfigError(f"sigma0={sigma0!r} is not valid; expected a step in (0, 1] of the unit cube")
    if scored_s is not None and not (isinstance(scored_s, (int, float)) and 0.0 < scored_s <= 3600.0):
        raise ConfigError(f"scored_s={scored_s!r} is not valid; expected seconds in (0, 3600]")
    scenarios = tuple(scenarios)
    durations = _durations(scenarios, scored_s) if trial_fn is None else {s: None for s in scenarios}
    trial_fn = trial_fn or (tuning_trial if vehicle == "paper" else functools.partial(tuning_trial, vehicle=vehicle))
    vinfo = None
    if space.vehicle_defaults is not None:
        from pregme.sim.plant import Plant

        vinfo = Plant(vehicle=vehicle).vehicle_info
    defaults = space.defaults(vinfo)
    seeds = training_seeds(n_seeds)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    wall0, commit = time.perf_counter(), _commit()  # the commit that runs, not the one at the end

    def fly_candidates(cands: list[dict]) -> None:
        """Fly every candidate's training flights (one sweep), cost each; ``cands``: dicts with
        ``label`` and ``options``, filled in with ``cost_cm``, ``flight_costs``, ``failed_flights``."""
        specs = [TrialSpec(s, controller, seed, label=c["label"], duration_s=durations[s],
                           controller_options=c["options"]) for c in cands for s in scenarios for seed in seeds]
        check_training_only(specs)
        records = run_sweep(specs, out_dir, trial_fn=trial_fn, workers=workers, backend=backend,
                            progress=False) if specs else []
        by_label: dict[str, list[dict]] = {}
        for r in records:
            by_label.setdefault(r["spec"]["label"], []).append(r)
        for c in cands:
            flights = by_label.get(c["label"], [])
            c["flight_costs"] = [trial_cost(r) for r in flights]
            c["cost_cm"] = float(np.mean(c["flight_costs"]))
            c["failed_flights"] = sum(r["status"] != "OK" for r in flights)

    # -- the start: the best of the defaults and the shipped presets that pass the gate, flown ----------
    start_pool = []
    for name, values in (start_candidates(controller, space, defaults) if starts is None else starts):
        fixed, changes = repair(values) if repair is not None else (space.check(values), {})
        ok, deficit, failures = reject(space.options(fixed)) if reject is not None else (True, 0.0, [])
        start_pool.append({"name": name, "values": fixed, "repaired": changes, "passes_gate": bool(ok),
                           "deficit": deficit, "failures": list(failures)[:5]})
    passing = [c for c in start_pool if c["passes_gate"]]
    search_start_note = None
    if not passing:
        # no start passes: the first candidate a deficit-only search finds (nothing flown in it)
        values, info = certified_start(space, reject, defaults, population=population, sigma0=sigma0,
                                       search_seed=search_seed, repair=repair)
        passing = [{"name": "certified-start search (no start passes the gate)", "values": values,
                    "repaired": info.get("repaired", {}), "passes_gate": True, "deficit": 0.0, "failures": []}]
        search_start_note = {k: v for k, v in info.items() if k != "repaired"}
    for c in passing:
        c.update(options=space.options(c["values"]), label=f"{controller}-start-{_values_key(c['values'])}")
    fly_candidates(passing)
    start = min(passing, key=lambda c: c["cost_cm"])
    flown = [dict(cost_cm=c["cost_cm"], values=c["values"], options=c["options"], generation=-1, candidate=k,
                  failed_flights=c["failed_flights"], flight_costs=c["flight_costs"], repaired=c["repaired"],
                  start=c["name"]) for k, c in enumerate(passing)]
    start_flown = flown[passing.index(start)]
    curve = []  # (evaluation, cost of that candidate, best so far), the starts first
    best_so_far = math.inf
    for c in flown:
        best_so_far = min(best_so_far, c["cost_cm"])
        curve.append([len(curve) + 1, c["cost_cm"], best_so_far])

    # -- the search ----------------------------------------------------------------------------------
    rng = np.random.default_rng(search_seed)
    es = cma.CMAEvolutionStrategy(space.to_unit(start["values"]), sigma0, {
        "popsize": population, "maxiter": iterations, "bounds": [0.0, 1.0], "verbose": -9,
        "seed": float("nan"), "randn": lambda *shape: rng.standard_normal(shape)})
    history, best = [], min(flown, key=lambda c: c["cost_cm"])
    tag = f"{controller}-{row}-s{search_seed}"
    bar = tqdm(total=iterations, disable=not progress, desc=f"tune {controller} ({row})", unit="gen",
               dynamic_ncols=True)
    try:
        for gen in range(iterations):
            xs = es.ask()
            values = [space.from_unit(np.clip(x, 0.0, 1.0), clip=True) for x in xs]
            # the repaired candidate flies; CMA-ES is told its cost at the point it sampled
            repaired = [repair(v) if repair is not None else (v, {}) for v in values]
            values, changes = [r[0] for r in repaired], [r[1] for r in repaired]
            options = [space.options(v) for v in values]
            checks = [reject(o) if reject is not None else (True, 0.0, []) for o in options]
            cands = [{"label": f"{tag}-g{gen:03d}-c{k:02d}", "options": options[k]}
                     for k, (ok, _, _) in enumerate(checks) if ok]
            fly_candidates(cands)
            by_label = {c["label"]: c for c in cands}
            costs = []
            for k, (ok, deficit, _) in enumerate(checks):
                c = by_label.get(f"{tag}-g{gen:03d}-c{k:02d}")
                cost = c["cost_cm"] if ok else rejected_cost(deficit)
                costs.append(cost)
                if ok:
                    flown.append({"cost_cm": cost, "values": values[k], "options": options[k], "generation": gen,
                                  "candidate": k, "failed_flights": c["failed_flights"],
                                  "flight_costs": c["flight_costs"], "repaired": changes[k]})
                    if cost < best["cost_cm"]:
                        best = flown[-1]
                    best_so_far = min(best_so_far, cost)
                curve.append([len(curve) + 1, cost, best_so_far])
            es.tell(xs, costs)
            history.append({"generation": gen, "costs_cm": costs, "flown": int(sum(c[0] for c in checks)),
                            "repaired": int(sum(bool(c) for c in changes)), "best_cm": best["cost_cm"]})
            bar.update(1)
            bar.set_postfix(best_cm=f"{best['cost_cm']:.2f}")
    finally:
        bar.close()
    search_best = min((c for c in flown if c["generation"] >= 0), key=lambda c: c["cost_cm"], default=None)
    best, confirmation = _confirm(tag, flown, out_dir, n_seeds=n_seeds, confirm_seeds=confirm_seeds,
                                  confirm_top=confirm_top, scenarios=scenarios, durations=durations,
                                  trial_fn=trial_fn, workers=workers, backend=backend, always=start_flown,
                                  controller=controller)
    start_confirmed = next(c for c in confirmation["_confirmed"] if c["values"] is start_flown["values"])
    del confirmation["_confirmed"]
    if reject is not None:
        ok, _, failures = reject(best["options"])
        if not ok:  # the gate is deterministic: a refused candidate was never flown, so never the best
            raise RuntimeError(f"{controller}: the result fails the gate: {failures[0]}")
    record = {
        "label": tuned_label(controller, row), "controller": controller, "row": row,
        "values": best["values"], "controller_options": best["options"],
        "start_values": start["values"], "default_values": defaults,
        "start": {"from": start["name"], "objective_cm": start_confirmed["cost_cm"],
                  "search_objective_cm": start["cost_cm"], "kept": best["values"] is start_flown["values"],
                  "candidates": [{k: c.get(k) for k in ("name", "passes_gate", "deficit", "failures", "cost_cm")}
                                 for c in start_pool],
                  "none_passes_gate": search_start_note is not None, "certified_start": search_start_note,
                  "rule": START_TEXT},
        "objective_cm": best["cost_cm"], "search_objective_cm": best["search_cost_cm"],
        "never_worse_than_start": best["cost_cm"] <= start_confirmed["cost_cm"],
        "objective": {
            "definition": "mean over the training flights of: Table I's compared error in the scored window "
                          "(cm; setpoint: steady-state mean) + band_weight_cm x fraction of scored samples with "
                          "|e_i| >= the scenario's band (5 cm) on any axis; failure_penalty_cm for a flight "
                          "that does not end OK; the result's over its search and confirmation flights",
            "band_weight_cm": BAND_WEIGHT_CM, "failure_penalty_cm": FAILURE_PENALTY_CM,
            "best_failed_flights": best["failed_flights"], "best_flights": len(best["flight_costs"])},
        "budget": {"evaluations": iterations * population, "start_evaluations": len(passing),
                   "iterations": iterations, "population": population,
                   "flights_per_evaluation": len(scenarios) * len(seeds), "scenarios": list(scenarios),
                   "training_seeds": seeds, "scored_s": scored_s,
                   "durations_s": {s: d for s, d in durations.items()},
                   "confirmation_flights": confirmation["flights"]},
        "confirmation": confirmation,
        "curve": {"columns": ["evaluation", "cost_cm", "best_cm"], "rows": curve,
                  "note": "every evaluation in order, the starts first; a candidate the gate refused is not flown "
                          "and costs failure_penalty_cm x (1 + log1p(deficit)); best_cm: the lowest flown so far "
                          "(search flights only, before the confirmation)"},
        "optimiser": {"name": "CMA-ES", "package": f"cma {cma.__version__}", "space": "unit cube",
                      "sigma0": sigma0, "search_seed": search_seed, "rejection_hook": reject is not None,
                      "certify_gate": gate, "theorem_repair": repair_record, "vehicle": vehicle,
                      "rejected": int(sum(len(h["costs_cm"]) - h["flown"] for h in history)),
                      "repaired": int(sum(h["repaired"] for h in history)),
                      "search_best_cm": None if search_best is None else search_best["cost_cm"]},
        "space": [{"name": p.name, "unit": p.unit, "low": p.low, "high": p.high, "scale": p.scale}
                  for p in space.params],
        "found_at": {"generation": best["generation"], "candidate": best["candidate"]},
        "repaired": best["repaired"],
        "pregme_extras": pregme_extras(controller, best["options"], vehicle),
        "commit": commit,
        "command": tuning_command(controller, out_dir, iterations=iterations, population=population,
                                  n_seeds=n_seeds, scenarios=scenarios, scored_s=scored_s, sigma0=sigma0,
                                  search_seed=search_seed, gate_checks=gate["checks"] if gate else None,
                                  repair=repair_record,
                                  theorems_gated=gate is not None and "theorems" in gate["checks"],
                                  confirm_seeds=confirm_seeds, confirm_top=confirm_top,
                                  gate_scenarios=gate["scenarios"] if gate else (), row=row),
        "wall_time_s": time.perf_counter() - wall0,
        "history": history,
    }
    if write:
        (out_dir / preset_name(controller, row)).write_text(json.dumps(record, indent=1))
    return record


def pregme_extras(controller: str, options: dict, vehicle: str = "paper") -> dict | None:
    """Theorems 1-2 and the setpoint step's feasibility of a PreGME-family result, reported beside
    it (no peer has them, so they gate nothing unless a robust run names them); None for a peer."""
    if controller not in CERTIFIED_FAMILY:
        return None
    from pregme.control.certify import certify
    from pregme.controllers.registry import make_controller
    from pregme.sim.plant import Plant

    info = Plant(vehicle=vehicle).vehicle_info
    cert = certify(make_controller(controller, info, **options).config, info, vehicle_name=vehicle,
                   checks=("theorems", "feasibility"))
    return {"checks": ["theorems", "feasibility"], "ok": cert.ok, "failures": cert.failures()[:10],
            "rule": "reported, not gated: the peers have neither check"}


def search_agreement(records: list[dict], tol: float = AGREEMENT_TOL) -> dict:
    """Whether searches with different search seeds reached the same training objective: the
    spread ``(max − min)/min`` of their ``objective_cm`` against ``tol``."""
    objectives = [float(r["objective_cm"]) for r in records]
    spread = (max(objectives) - min(objectives)) / min(objectives) if min(objectives) > 0 else math.inf
    return {"search_seeds": [r["optimiser"]["search_seed"] for r in records], "objectives_cm": objectives,
            "spread": spread, "tolerance": tol, "agree": bool(spread <= tol),
            "rule": "(max - min) / min of the searches' training objectives (each over its own search and "
                    "confirmation flights) against the tolerance"}


def run_row(controller: str, out_dir, *, search_seeds=(0,), row: str = "tuned", **options) -> dict:
    """One tuned row from one or more independent searches (``search_seeds``, each in its own
    generator, all flying into ``out_dir``): each search's record is written as
    ``<controller>-<row>-search<seed>.json``; the row's preset (``<controller>-<row>.json``) is the
    search with the lowest training objective, with every search's seed, objective and curve and,
    for two or more, their agreement (:func:`search_agreement`)."""
    seeds = list(search_seeds)
    if not seeds or len(set(seeds)) != len(seeds):
        raise ConfigError(f"search_seeds={seeds!r} is not valid; expected distinct integers >= 0")
    out_dir = Path(out_dir)
    records = []
    for seed in seeds:
        rec = run_controller_tuning(controller, out_dir, search_seed=seed, row=row, write=False, **options)
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / f"{controller}-{row}-search{seed}.json").write_text(json.dumps(rec, indent=1))
        records.append(rec)
    best = dict(min(records, key=lambda r: r["objective_cm"]))
    best["searches"] = [{"search_seed": r["optimiser"]["search_seed"], "objective_cm": r["objective_cm"],
                         "never_worse_than_start": r["never_worse_than_start"], "curve": r["curve"]["rows"],
                         "wall_time_s": r["wall_time_s"]} for r in records]
    best["agreement"] = search_agreement(records) if len(records) > 1 else None
    best["wall_time_s_all_searches"] = float(sum(r["wall_time_s"] for r in records))
    first = records[0]
    best["command"] = tuning_command(
        controller, out_dir, iterations=first["budget"]["iterations"], population=first["budget"]["population"],
        n_seeds=len(first["budget"]["training_seeds"]), scenarios=first["budget"]["scenarios"],
        scored_s=first["budget"]["scored_s"], sigma0=first["optimiser"]["sigma0"], search_seed=seeds,
        gate_checks=(first["optimiser"]["certify_gate"] or {}).get("checks"),
        repair=first["optimiser"]["theorem_repair"],
        theorems_gated="theorems" in ((first["optimiser"]["certify_gate"] or {}).get("checks") or []),
        confirm_seeds=len(first["confirmation"]["seeds"]) if first["confirmation"]["seeds"] else 0,
        confirm_top=first["confirmation"]["top"], gate_scenarios=(first["optimiser"]["certify_gate"] or {}).get(
            "scenarios") or (), row=row)
    (out_dir / preset_name(controller, row)).write_text(json.dumps(best, indent=1))
    from pregme.plotting.tuning import save_convergence
    save_convergence([best], out_dir / f"{controller}-{row}-convergence.png")
    return best


def _confirm(tag, flown, out_dir, *, n_seeds, confirm_seeds, confirm_top, scenarios, durations, trial_fn,
             workers, backend, always=None, controller=None):
    """The confirmation: ``confirm_top`` best distinct flown candidates, and ``always`` (the start)
    if it is not among them, fly ``confirm_seeds`` more training seeds; returns ``(best, record)``,
    ``best`` the confirmed candidate with the lowest mean over all its flights (``cost_cm``; its
    search cost is ``search_cost_cm``). ``record["_confirmed"]``: every confirmed candidate."""
    ranked, seen = [], set()
    for c in sorted(flown, key=lambda c: c["cost_cm"]):  # stable: ties keep the search's order
        key = json.dumps(c["values"], sort_keys=True)
        if key not in seen:
            seen.add(key)
            ranked.append(c)
    top = ranked[:confirm_top] if confirm_seeds > 0 else ranked[:1]
    if always is not None and not any(c["values"] is always["values"] for c in top):
        same = [c for c in top if json.dumps(c["values"], sort_keys=True) == json.dumps(always["values"],
                                                                                         sort_keys=True)]
        if same:  # the search re-found the start: one candidate
            top = [always if c is same[0] else c for c in top]
        else:
            top = top + [always]
    seeds = training_seeds(n_seeds + confirm_seeds)[n_seeds:] if confirm_seeds > 0 else []

    def lab(c):
        if c["generation"] < 0:  # a start: the same flights for every search and row that has it
            return f"{controller}-start-{_values_key(c['values'])}-confirm"
        return f"{tag}-confirm-g{c['generation']:03d}-c{c['candidate']:02d}"

    specs = [TrialSpec(s, controller, seed, label=lab(c), duration_s=durations[s], controller_options=c["options"])
             for c in top for s in scenarios for seed in seeds]
    check_training_only(specs)
    records = run_sweep(specs, out_dir, trial_fn=trial_fn, workers=workers, backend=backend,
                        progress=False) if specs else []
    out = []
    for c in top:
        mine = [r for r in records if r["spec"]["label"] == lab(c)]
        costs = c["flight_costs"] + [trial_cost(r) for r in mine]
        out.append({**c, "search_cost_cm": c["cost_cm"], "cost_cm": float(np.mean(costs)), "flight_costs": costs,
                    "failed_flights": c["failed_flights"] + sum(r["status"] != "OK" for r in mine)})
    best = min(out, key=lambda c: c["cost_cm"])
    record = {"rule": CONFIRM_TEXT, "seeds": seeds, "top": confirm_top, "flights": len(specs),
              "changed_result": best is not out[0],
              "candidates": [{"generation": c["generation"], "candidate": c["candidate"],
                              "start": c.get("start"), "search_cost_cm": c["search_cost_cm"], "cost_cm": c["cost_cm"],
                              "failed_flights": c["failed_flights"], "flights": len(c["flight_costs"])}
                             for c in out],
              "_confirmed": out}
    return best, record


# ----------------------------------------------------------------------------------------------
# The certify gate of the PreGME family (issue 11 item 5)



def certificate_deficit(cert) -> float:
    """How far a :class:`~pregme.control.certify.Certificate` is from passing, a number >= 0 that is
    0 exactly when it passes: the Theorem 1-2 margins' shortfalls (1 for a non-finite one), each
    discrete-time margin's shortfall relative to its threshold (2 + the spectral radius's excess
    for an unstable loop) and each infeasible demand's relative excess over its limit."""
    total = 0.0
    if cert.conditions is not None:
        for a in cert.conditions.axes:
            for m in (a.margin_a, a.margin_b, a.margin_c):
                total += (max(0.0, -m) if math.isfinite(m) else 1.0)
    if cert.margins is not None:
        total += margins_deficit(cert.margins)
    for f in cert.feasibility:
        for c in f.checks:
            if not c.ok:
                scale = abs(c.limit) if c.limit else 1.0
                total += abs(c.demand - c.limit) / scale
    if not cert.ok and total <= 0.0:
        total = 1e-6  # failing by a check not measured above: still a failure
    return float(total)


def margins_deficit(report) -> float:
    """How far a :class:`~pregme.control.margins.MarginReport` is from passing (0 exactly when it
    passes): each margin's shortfall relative to its threshold, 2 + the spectral radius's excess
    for an unstable loop."""
    total = 0.0
    for row in report.rows:
        m, (g, p, d) = row.margins, row.thresholds
        if not m.stable:
            total += 2.0 + max(0.0, m.spectral_radius - 1.0)
            continue
        total += (max(0.0, g - m.gain_up_db) / g + max(0.0, g + m.gain_down_db) / g
                  + max(0.0, p - m.phase_deg) / p + max(0.0, d - m.delay_s) / d)
    if not report.ok and total <= 0.0:
        total = 1e-6
    return float(total)


def peer_margins_gate(controller: str, vehicle: str = "paper"):
    """The robust row's reject hook for a peer (PX4, INDI): its discrete-time margins
    (:func:`pregme.controllers.peer_margins.analyse_peer_margins`) at the PreGME family's thresholds
    and timing (position samples at 100 Hz, the vehicle's motor lag, no delay), each controller at
    its own inner rates; None for a controller without a peer margin model."""
    from pregme.controllers.peer_margins import PEERS, analyse_peer_margins
    from pregme.sim.plant import Plant

    if controller not in PEERS:
        return None
    info = Plant(vehicle=vehicle).vehicle_info

    def reject(options: dict):
        report = analyse_peer_margins(controller, info, **options)
        return report.ok, margins_deficit(report), report.failures()

    return reject


def row_gate(controller: str, row: str, vehicle: str = "paper", checks=None, scenarios=()):
    """``(reject, checks)`` of ``row`` for ``controller``: ``tuned``: no gate (``(None, [])``);
    ``robust``: the discrete-time margins for every controller (:data:`ROBUST_CHECKS`); a PreGME-family
    controller may add ``theorems`` and ``feasibility`` (``checks``), which no peer has, so that
    gate is one-sided and its provenance says so."""
    _check_row(row)
    if row == "tuned":
        if checks is not None and tuple(checks) != ():
            raise ConfigError(f"gate_checks={list(checks)!r} is not valid for row='tuned' (ungated); "
                              "the checks apply to row='robust'")
        if scenarios:
            raise ConfigError(f"gate_scenarios={list(scenarios)!r} is not valid for row='tuned' (ungated); "
                              "they apply to row='robust' with the feasibility check")
        return None, []
    checks = tuple(ROBUST_CHECKS if checks is None else checks)
    unknown = [c for c in checks if c not in GATE_CHECKS]
    if unknown or not checks or "margins" not in checks:
        raise ConfigError(f"gate_checks={list(checks)!r} is not valid; expected 'margins' and any of "
                          f"{', '.join(c for c in GATE_CHECKS if c != 'margins')} (the PreGME family's extras)")
    if controller in CERTIFIED_FAMILY:
        scenarios = _gate_scenarios(scenarios, checks)
        return certify_gate(controller, vehicle, checks=checks, scenarios=scenarios), list(checks)
    if checks != ROBUST_CHECKS or scenarios:
        raise ConfigError(f"gate_checks={list(checks)!r} is not valid for {controller}: only 'margins' (theorems "
                          f"and feasibility are the PreGME family's)")
    reject = peer_margins_gate(controller, vehicle)
    if reject is None:
        raise ConfigError(f"controller={controller!r} has no margin analysis, so no robust row")
    return reject, list(checks)


def fallback_start(space):
    """``(name, values)`` of the preset the PreGME family starts from where the gate refuses its
    defaults: :data:`FALLBACK_PRESET` (``tuned``, the hand-picked preset that passes Theorems 1-2)
    read in the space's parameters; None outside the family or where a value is out of bounds."""
    if space.controller not in CERTIFIED_FAMILY:
        return None
    from pregme.control.config import get_preset

    cfg, values = get_preset(FALLBACK_PRESET), {}
    for p in space.params:
        path, axes = p.targets[0]
        node = cfg
        for key in path.split("."):
            node = getattr(node, key)
        values[p.name] = float(node if axes is None else node[axes[0]])
    try:
        return FALLBACK_PRESET, space.check(values)
    except ConfigError:
        return None


def certified_start(space, reject, start: dict, *, population: int, sigma0: float, search_seed: int,
                    max_generations: int = FEASIBLE_START_GENERATIONS, fallback=None,
                    repair=None) -> tuple[dict, dict]:
    """A start that passes ``reject``: ``start`` itself if it does; else ``fallback`` (``(name,
    values)``, e.g. :func:`fallback_start`) if it does; else the first candidate that passes in a
    CMA-ES search from ``start`` (same population and step as the main search, its own generator
    from ``search_seed``) that minimises the gate's deficit alone. Nothing flies in this phase, so
    it costs no part of the flight budget; it only moves the start into the set the gate allows.
    With ``repair`` (``values -> (values, changes)``), every point is repaired before it is judged
    and the repaired point is returned (``info["repaired"]``: its changes).
    Returns ``(values, info)``; raises ConfigError if no candidate passes in ``max_generations``."""
    import cma

    def fix(values):
        return repair(values) if repair is not None else (values, {})

    fixed, changes = fix(start)
    ok, deficit, failures = reject(space.options(fixed))
    if ok:
        return fixed, {"from": "defaults", "generations": 0, "checked": 1, "repaired": changes}
    if fallback is not None:
        name, values = fallback
        values, changes = fix(values)
        if reject(space.options(values))[0]:
            return values, {"from": f"preset {name!r} (the defaults fail the gate)", "generations": 0,
                            "checked": 2, "defaults_deficit": deficit, "defaults_failures": failures[:5],
                            "repaired": changes}
    rng = np.random.default_rng([search_seed, 1])
    es = cma.CMAEvolutionStrategy(space.to_unit(start), sigma0, {
        "popsize": population, "bounds": [0.0, 1.0], "verbose": -9, "seed": float("nan"),
        "randn": lambda *shape: rng.standard_normal(shape)})
    checked, best = 1, (deficit, failures)
    for gen in range(max_generations):
        xs = es.ask()
        fixed = [fix(space.from_unit(np.clip(x, 0.0, 1.0), clip=True)) for x in xs]
        results = [reject(space.options(v)) for v, _ in fixed]
        checked += len(xs)
        for (v, ch), (ok, d, f) in zip(fixed, results):
            if ok:
                return v, {"from": "certified-start search", "generations": gen + 1, "checked": checked,
                           "defaults_deficit": deficit, "defaults_failures": failures[:5], "repaired": ch}
            if d < best[0]:
                best = (d, f)
        es.tell(xs, [math.log1p(d) for _, d, _ in results])
    raise ConfigError(f"{space.controller}: no candidate passes the certify gate after {max_generations} generations "
                      f"of the certified-start search ({checked} checked; closest: deficit {best[0]:.3g}, "
                      f"{best[1][0] if best[1] else ''})")


def _gate_scenarios(names, gate_checks) -> tuple:
    """The scenarios whose feasibility, with their coupling, the gate checks (``"all"``: the paper's
    six); they need the feasibility check in the gate."""
    from pregme.scenarios import scenario_names
    out = scenario_names(names, "gate_scenarios")
    if out and "feasibility" not in gate_checks:
        raise ConfigError(f"gate_scenarios={list(names)!r} needs 'feasibility' in gate_checks={list(gate_checks)!r}")
    return out


def certify_gate(controller: str, vehicle: str = "paper", checks=None, scenarios=()):
    """The reject hook for ``controller`` (None outside :data:`CERTIFIED_FAMILY`): it builds the
    configuration a candidate's options make (the controller's own factory, so the ablation's
    switch is in it) and runs the extended checker on the tuning vehicle with its defaults (Theorems
    1-2, discrete-time margins at 250/100 Hz with the vehicle's motor lag, the setpoint step's
    feasibility). With ``scenarios`` (names) also their feasibility with the coupling of the
    candidate's nominal flight (:func:`pregme.sim.coupling.record_coupling`: noiseless,
    unperturbed, seed-free, so no evaluation seed enters; about 1 s a scenario, after the cheaper
    checks pass); a candidate that cannot fly a scenario's nominal flight is refused."""
    if controller not in CERTIFIED_FAMILY:
        return None
    from pregme.control.certify import certify
    from pregme.controllers.registry import make_controller
    from pregme.scenarios import load_scenario
    from pregme.sim.coupling import scenario_couplings
    from pregme.sim.plant import Plant

    info = Plant(vehicle=vehicle).vehicle_info
    checks = GATE_CHECKS if checks is None else checks
    loaded = [load_scenario(n) for n in scenarios]

    def reject(options: dict):
        config = make_controller(controller, info, **options).config
        cert = certify(config, info, vehicle_name=vehicle, checks=checks)
        if not cert.ok or not loaded:
            return cert.ok, certificate_deficit(cert), cert.failures()
        couplings, unflown = scenario_couplings(loaded, vehicle, config)
        if unflown:
            return False, 1.0 * len(unflown), unflown
        cert = certify(config, info, vehicle_name=vehicle, checks=("feasibility",), steps=(), scenarios=loaded,
                       couplings=couplings)
        return cert.ok, certificate_deficit(cert), cert.failures()

    return reject


# ----------------------------------------------------------------------------------------------
# The theorem repair: each candidate moved onto the set where Theorems 1-2 hold, before the gate


def _loop_params(space, loop: str, field_name: str) -> list:
    """The space's parameters that set ``<loop>.<field_name>`` (e.g. ``position.K``)."""
    return [p for p in space.params if any(path == f"{loop}.{field_name}" for path, _ in p.targets)]


def _raise_to(values: dict, p, target: float, changes: dict) -> bool:
    """``values[p.name]`` raised to ``target`` (clipped to its bound), the change noted in ``changes``;
    whether it moved."""
    new = min(max(values[p.name], target), p.high)
    if not new > values[p.name]:
        return False
    changes.setdefault(p.name, [values[p.name], new])[1] = new
    values[p.name] = new
    return True


def _check_repair_margin(margin) -> None:
    if isinstance(margin, bool) or not isinstance(margin, (int, float)) or not 0.0 < margin <= REPAIR_MARGIN_MAX:
        raise ConfigError(f"repair_margin={margin!r} is not valid; expected a fraction in (0, {REPAIR_MARGIN_MAX:g}]")


def theorem_repair(controller: str, vehicle: str = "paper", margin: float = REPAIR_MARGIN):
    """The repair hook ``repair(values) -> (values, changes)`` for ``controller`` (None outside
    :data:`CERTIFIED_FAMILY`): a deterministic map of a candidate onto the set where the conditions
    of Theorems 1-2 hold (module docstring, "The theorem repair"). ``changes`` is ``{name: [before,
    after]}`` of what moved (empty where the candidate already satisfies them). It reads only what
    :func:`pregme.control.conditions.check_conditions` reports for the candidate's configuration;
    the gate (:func:`certify_gate`) judges the result unchanged."""
    if controller not in CERTIFIED_FAMILY:
        return None
    _check_repair_margin(margin)
    from pregme.control.conditions import check_conditions
    from pregme.controllers.registry import make_controller, parameter_space
    from pregme.sim.plant import Plant

    space = parameter_space(controller)
    info = Plant(vehicle=vehicle).vehicle_info
    grow = 1.0 + float(margin)

    def report(values):
        config = make_controller(controller, info, **space.options(values)).config
        return config, check_conditions(config)

    def repair(values: dict):
        v, changes = space.check(values), {}
        for _ in range(REPAIR_PASSES):
            config, rep = report(v)
            if rep.ok:
                break
            for loop in ("position", "attitude"):
                axes = [a for a in rep.axes if a.loop == loop and not a.ok]
                if not axes:
                    continue
                cfg = getattr(config, loop)
                rho0_p, c_p = _loop_params(space, loop, "rho0"), _loop_params(space, loop, "c")
                rho0_free = any(v[p.name] < p.high for p in rho0_p)  # rho0 searched and not at its bound
                # (a), and (c) where rho0 cannot rise: scaling every K and Lambda of the loop by sqrt(s)
                # scales Lambda_i lambda_min(K) by s, kappa_f and kappa_b by 1/s.
                need = 1.0
                for a in axes:
                    room_a = min(cfg.rho_inf[a.axis], cfg.rho0[a.axis] - a.e0)
                    if room_a > 0.0:
                        need = max(need, a.kappa_f / room_a)
                    if not rho0_free:  # (c): kappa_b < (rho0 - rho_inf) e^(-l t_f) + rho_inf - e0
                        room_c = ((cfg.rho0[a.axis] - cfg.rho_inf[a.axis]) * math.exp(-cfg.l[a.axis] * a.t_f)
                                  + cfg.rho_inf[a.axis] - a.e0)
                        if room_c > 0.0:
                            need = max(need, a.kappa_b / room_c)
                gains = _loop_params(space, loop, "K") + _loop_params(space, loop, "Lambda")
                moved = [_raise_to(v, p, v[p.name] * math.sqrt(need * grow), changes) for p in gains if need > 1.0]
                if any(moved):
                    continue  # the gains moved: rho0_min and c_min are read again in the next pass
                # (b), (c): rho0 up to the checker's own rho0_min; where it is at its bound, c up to c_min
                if rho0_free and any(not (a.ok_b and a.ok_c) for a in axes):
                    for p in rho0_p:
                        _raise_to(v, p, grow * max(a.rho0_min for a in axes), changes)
                elif c_p and any(not a.ok_b for a in axes):
                    c_min = max((a.c_min for a in axes if math.isfinite(a.c_min)), default=0.0)
                    for p in c_p:
                        _raise_to(v, p, grow * c_min, changes)
        return v, changes

    return repair


def load_preset(path) -> tuple[str, str, dict]:
    """``(label, controller, options)`` of a ``<controller>-tuned.json``, its values checked against
    the controller's space (a preset outside its space is refused with one line)."""
    from pregme.controllers.registry import parameter_space

    try:
        record = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ConfigError(f"tuned preset {str(path)!r} cannot be read: {err}") from None
    space = parameter_space(record["controller"])
    values = space.check(record["values"])
    if space.values_of(record["controller_options"]) != values:
        raise ConfigError(f"tuned preset {str(path)!r}: controller_options do not carry its values")
    return tuned_label(record["controller"], record.get("row", "tuned")), record["controller"], space.options(values)


def shipped_presets() -> list[tuple[str, str, dict]]:
    """Every tuned preset shipped in ``presets/tuned/`` (empty until one is generated and shipped)."""
    root = resources.files("pregme.experiments").joinpath(PRESET_DIR)
    if not root.is_dir():
        return []
    out = []
    for entry in sorted(root.iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".json"):
            with resources.as_file(entry) as path:
                out.append(load_preset(path))
    return out

"""pregme tune --controller: one tuner for every controller (its own space, the common objective,
CMA-ES in the unit cube), training seeds only, reproducible and resumable, presets with provenance."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("cma")

from pregme.cli import main  # noqa: E402
from pregme.controllers.registry import parameter_space  # noqa: E402
from pregme.errors import ConfigError  # noqa: E402
from pregme.experiments import tune_controller as tc  # noqa: E402
from pregme.experiments.sweep import TRAINING_SEED_BASE, TrialSpec, load_sweep  # noqa: E402
from pregme.experiments.synthetic import SyntheticResult  # noqa: E402

SPACE = parameter_space("px4")
OPTIMUM = np.linspace(0.2, 0.8, len(SPACE))  # where the made-up objective is lowest, unit cube
FLOWN: list[TrialSpec] = []


def bowl_trial(spec: TrialSpec):
    """A made-up flight whose error is a bowl around OPTIMUM in the px4 space's unit cube."""
    FLOWN.append(spec)
    u = SPACE.to_unit(SPACE.values_of(spec.controller_options))
    err = 1.0 + 10.0 * float(np.sum((u - OPTIMUM) ** 2)) + 0.01 * (spec.seed - TRAINING_SEED_BASE)
    return SyntheticResult(spec.scenario, spec.controller, spec.seed, "OK", "", 1.0, 0.0,
                           series={"t": np.zeros(1)}, metrics={"mean_err_cm": err, "band_violation_frac": 0.0})


def tune(out, **kw):
    """A bowl search from the defaults alone (the shipped presets as starts: test_starts_* below)."""
    args = dict(iterations=4, population=6, n_seeds=2, scenarios=("circle", "figure8"), trial_fn=bowl_trial,
                backend="serial", progress=False, starts=[("defaults", SPACE.defaults())])
    return tc.run_controller_tuning("px4", out, **{**args, **kw})


def test_the_search_improves_on_the_defaults_and_flies_training_seeds_only(tmp_path):
    FLOWN.clear()
    record = tune(tmp_path)
    start_cost = 1.0 + 10.0 * float(np.sum((SPACE.to_unit(SPACE.defaults()) - OPTIMUM) ** 2)) + 0.005
    assert record["objective_cm"] < start_cost - 0.5
    assert FLOWN and all(s.seed >= TRAINING_SEED_BASE for s in FLOWN)
    # the search's 2 seeds, then the confirmation's 4 more
    assert {s.seed for s in FLOWN} == set(range(TRAINING_SEED_BASE, TRAINING_SEED_BASE + 2 + tc.CONFIRM_SEEDS))
    # the budget: (the start + evaluations) x scenarios x seeds, + the confirmation: the top 3 and the
    # start (not among them here) x scenarios x 4 seeds
    assert not record["start"]["kept"] and record["start"]["from"] == "defaults"
    assert len(FLOWN) == (1 + 4 * 6) * 2 * 2 + (tc.CONFIRM_TOP + 1) * 2 * tc.CONFIRM_SEEDS
    assert record["budget"]["confirmation_flights"] == (tc.CONFIRM_TOP + 1) * 2 * tc.CONFIRM_SEEDS
    assert record["objective_cm"] <= record["start"]["objective_cm"] and record["never_worse_than_start"]
    assert record["pregme_extras"] is None and record["optimiser"]["certify_gate"] is None  # a peer, row tuned
    records = load_sweep(tmp_path)
    assert all(r["spec"]["seed"] >= TRAINING_SEED_BASE for r in records)
    for v in record["values"].values():
        assert math.isfinite(v)
    SPACE.check(record["values"])  # inside the bounds


def test_no_evaluation_seed_can_enter_tuning(tmp_path, monkeypatch):
    with pytest.raises(ConfigError, match=r"seed=5 is an evaluation seed and may not enter tuning"):
        tc.check_training_only([TrialSpec("circle", "px4", 5)])
    tc.check_training_only([TrialSpec("circle", "px4", TRAINING_SEED_BASE)])
    FLOWN.clear()
    monkeypatch.setattr(tc, "training_seeds", lambda n: list(range(n)))  # a broken seed source
    with pytest.raises(ConfigError, match="evaluation seed"):
        tune(tmp_path)
    assert FLOWN == []  # refused before anything flew


def test_same_options_same_search_and_a_rerun_resumes(tmp_path):
    a = tune(tmp_path / "a")
    b = tune(tmp_path / "b")
    assert a["history"] == b["history"] and a["values"] == b["values"]
    FLOWN.clear()
    again = tune(tmp_path / "a")
    assert FLOWN == [] and again["history"] == a["history"]
    c = tune(tmp_path / "c", search_seed=1)
    assert c["history"] != a["history"]


def test_the_preset_carries_its_provenance_and_loads_back(tmp_path):
    record = tune(tmp_path)
    stored = json.loads((tmp_path / "px4-tuned.json").read_text())
    assert stored["budget"]["evaluations"] == 24 and stored["budget"]["training_seeds"] == [1000000, 1000001]
    assert stored["objective"]["band_weight_cm"] == tc.BAND_WEIGHT_CM
    assert stored["objective"]["failure_penalty_cm"] == tc.FAILURE_PENALTY_CM
    assert stored["optimiser"]["name"] == "CMA-ES" and stored["optimiser"]["package"].startswith("cma ")
    assert stored["command"].startswith("pregme tune --controller px4 --iterations 4 --population 6 --seeds 2")
    assert "--scenarios circle figure8" in stored["command"]
    assert "commit" in stored and [p["name"] for p in stored["space"]] == list(SPACE.names)
    label, controller, options = tc.load_preset(tmp_path / "px4-tuned.json")
    assert (label, controller) == ("px4 (tuned)", "px4") and options == record["controller_options"]
    stored["values"]["MPC_XY_P"] = 9.0
    (tmp_path / "bad.json").write_text(json.dumps(stored))
    with pytest.raises(ConfigError, match=r"px4 parameter MPC_XY_P=9\.0 is outside its range"):
        tc.load_preset(tmp_path / "bad.json")


def test_rejected_candidates_are_not_flown_and_cost_more_than_any_flight(tmp_path):
    FLOWN.clear()

    def reject(options):
        ok = options["MPC_XY_P"] <= 1.0
        return ok, 0.0 if ok else options["MPC_XY_P"] - 1.0, [] if ok else ["MPC_XY_P > 1"]

    record = tune(tmp_path, reject=reject)
    assert FLOWN and all(s.controller_options["MPC_XY_P"] <= 1.0 for s in FLOWN)
    flown_costs = [c for h in record["history"] for c in h["costs_cm"] if c < tc.FAILURE_PENALTY_CM]
    rejected = [c for h in record["history"] for c in h["costs_cm"] if c >= tc.FAILURE_PENALTY_CM]
    assert flown_costs and max(flown_costs) < min(rejected, default=math.inf)
    assert record["values"]["MPC_XY_P"] <= 1.0


def test_trial_cost_weights_error_band_and_failure():
    def rec(scenario, status="OK", **metrics):
        return {"status": status, "spec": {"scenario": scenario}, "metrics": metrics}

    assert tc.trial_cost(rec("circle", mean_err_cm=2.0, band_violation_frac=0.3)) == pytest.approx(2.0 + 3.0)
    assert tc.trial_cost(rec("setpoint", mean_err_cm=20.0, steady_mean_err_cm=1.5,
                             band_violation_frac=0.0)) == 1.5
    assert tc.trial_cost(rec("circle", "CRASHED", mean_err_cm=2.0)) == tc.FAILURE_PENALTY_CM
    assert tc.trial_cost(rec("circle", mean_err_cm=None)) == tc.FAILURE_PENALTY_CM
    assert tc.rejected_cost(0.0) == tc.FAILURE_PENALTY_CM < tc.rejected_cost(1.0)


def test_band_violation_counts_samples_beyond_the_band_on_any_axis_in_the_window():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    err = np.array([[0.5, 0, 0], [0.01, 0.06, 0], [0.0, 0.0, 0.05], [0.01, 0.01, 0.01], [0.2, 0, 0]])
    # window [1, 3]: rows 1 (y 6 cm) and 2 (z exactly 5 cm) are out, row 3 is in
    assert tc.band_violation_frac({"t": t, "err": err}, (1.0, 3.0), 0.05) == pytest.approx(2 / 3)
    assert tc.band_violation_frac({"t": t, "err": err}, (10.0, 11.0), 0.05) is None


def test_a_real_training_flight_is_scored_with_the_band(tmp_path, capsys):
    assert main(["tune", "--controller", "indi", "--iterations", "1", "--population", "2", "--seeds", "1",
                 "--scenarios", "circle", "--scored", "0.5", "--backend", "serial", "--no-progress",
                 "--out", str(tmp_path)]) == 0
    assert "indi (tuned): best objective" in capsys.readouterr().out
    record = json.loads((tmp_path / "indi-tuned.json").read_text())
    (r,) = [r for r in load_sweep(tmp_path) if r["spec"]["label"] == "indi-tuned-s0-g000-c00"]
    assert r["spec"]["duration_s"] == 5.5 and r["spec"]["seed"] == TRAINING_SEED_BASE
    assert r["status"] == "OK" and 0.0 <= r["metrics"]["band_violation_frac"] <= 1.0
    assert record["budget"]["durations_s"] == {"circle": 5.5}
    assert "--scored 0.5" in record["command"]


@pytest.mark.parametrize("argv, message", [
    (["tune", "--controller", "pregme-checked"], "controller='pregme-checked' has no parameter space"),
    (["tune", "--controller", "px4", "--sigma", "2"], "sigma0=2.0 is not valid"),
    (["tune", "--controller", "px4", "--iterations", "0"], "--iterations=0 is not valid"),
    (["tune", "--controller", "px4", "--population", "1"], "population=1 is not valid"),
    (["tune", "--controller", "px4", "--scored", "-1"], "--scored=-1.0 is not valid"),
    (["tune", "--controller", "px4", "--scenarios", "moon"], "scenario='moon'"),
    (["tune", "--controller", "px4", "--confirm-seeds", "-1"],
     "confirm_seeds=-1 is not valid; expected an integer >= 0"),
    (["tune", "--controller", "px4", "--confirm-top", "0"], "confirm_top=0 is not valid; expected an integer >= 1"),
])
def test_tune_controller_cli_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, message):
    assert main(argv + ["--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_the_old_search_is_gone_and_pregme_is_the_default_controller(tmp_path, capsys):
    import importlib.util

    assert importlib.util.find_spec("pregme.experiments.tune") is None  # one tuner
    assert main(["tune", "--iterations", "0", "--out", str(tmp_path)]) == 2
    assert "--iterations=0" in capsys.readouterr().err
    from pregme.cli import build_parser

    args = build_parser().parse_args(["tune"])
    assert (args.controller, args.iterations, args.population, args.seeds) == (
        "pregme", tc.ITERATIONS, tc.POPULATION, tc.N_SEEDS)


def _reject_high_xy_p(options):
    ok = options["MPC_XY_P"] <= 1.0
    return ok, 0.0 if ok else options["MPC_XY_P"] - 1.0, [] if ok else ["MPC_XY_P > 1"]


def test_a_start_the_gate_refuses_is_moved_into_the_allowed_set_without_flying(tmp_path):
    FLOWN.clear()
    start = SPACE.with_values({"MPC_XY_P": 1.5})
    values, info = tc.certified_start(SPACE, _reject_high_xy_p, start, population=6, sigma0=0.2, search_seed=0)
    assert values["MPC_XY_P"] <= 1.0 and info["from"] == "certified-start search" and info["generations"] >= 1
    assert FLOWN == []  # the gate alone, nothing flown
    same, info = tc.certified_start(SPACE, _reject_high_xy_p, SPACE.defaults(), population=6, sigma0=0.2,
                                    search_seed=0)
    assert same == SPACE.defaults() and info["from"] == "defaults"
    with pytest.raises(ConfigError, match="no candidate passes the certify gate after 2 generations"):
        tc.certified_start(SPACE, lambda o: (False, 1.0, ["never"]), start, population=4, sigma0=0.2,
                           search_seed=0, max_generations=2)


def test_the_certify_gate_restricts_the_pregme_family_only_and_refuses_the_paper_preset():
    assert tc.certify_gate("px4") is None and tc.certify_gate("indi") is None
    assert set(tc.CERTIFIED_FAMILY) == {"pregme", "baseline-2", "baseline-3", "gme-linear"}
    from pregme.control.certify import certify
    from pregme.controllers.registry import make_controller
    from pregme.sim.plant import Plant

    space = parameter_space("pregme")
    gate = tc.certify_gate("pregme")
    ok, deficit, failures = gate(space.options(space.defaults()))  # the paper preset: Theorem 1-2 (c) fails
    assert not ok and deficit > 0 and any("condition (c)" in f for f in failures)
    info = Plant(vehicle="paper").vehicle_info
    cert = certify(make_controller("pregme", info, **space.options(space.defaults())).config, info)
    assert tc.certificate_deficit(cert) == deficit and cert.failures() == failures
    # the ablation's own switch is in the judged configuration
    b2 = tc.certify_gate("baseline-2")
    assert make_controller("baseline-2", info, **space.options(space.defaults())).config.eso_compensation is False
    assert b2(space.options(space.defaults()))[0] is False


def test_the_full_gate_on_the_robust_row_of_the_family_and_a_refused_candidate_is_never_the_result(tmp_path,
                                                                                                  monkeypatch):
    """pregme's real gate replaced by a known rule (position.K <= 2): what the tuner does with it."""
    space = parameter_space("pregme")
    calls = []

    def gate(controller, vehicle="paper", checks=None, scenarios=()):
        def reject(options):
            calls.append(options)
            k = options["position"]["K"][0]
            return k <= 2.0, max(0.0, k - 2.0), [] if k <= 2.0 else [f"K={k} > 2"]
        return reject

    monkeypatch.setattr(tc, "certify_gate", gate)
    flown = []

    def trial(spec):
        flown.append(spec)
        k = spec.controller_options["position"]["K"][0]
        return SyntheticResult(spec.scenario, spec.controller, spec.seed, "OK", "", 1.0, 0.0,
                               series={"t": np.zeros(1)},
                               metrics={"mean_err_cm": 5.0 - k, "band_violation_frac": 0.0})  # better with K up

    kw = dict(iterations=3, population=4, n_seeds=1, scenarios=("circle",), trial_fn=trial, backend="serial",
              progress=False, starts=[("defaults", space.defaults())])
    record = tc.run_controller_tuning("pregme", tmp_path, row="robust", gate_checks=tc.GATE_CHECKS, **kw)
    assert calls and flown and all(s.controller_options["position"]["K"][0] <= 2.0 for s in flown)
    assert record["values"]["position.K"] <= 2.0  # the objective pulls up; the gate holds it
    gate_record = record["optimiser"]["certify_gate"]
    assert gate_record["checks"] == list(tc.GATE_CHECKS) and gate_record["left_out"] == []
    assert gate_record["one_sided_extras"] == ["theorems", "feasibility"] and "handicap" in gate_record["rule"]
    assert space.defaults()["position.K"] > 2.0 and record["start_values"]["position.K"] <= 2.0
    # the refused defaults were never flown; the provenance says that no start passed
    assert record["start"]["none_passes_gate"] and record["start"]["from"].startswith("certified-start search")
    assert "--row robust" in record["command"] and "--gate-checks theorems margins feasibility" in record["command"]
    off = tc.run_controller_tuning("pregme", tmp_path / "off", **kw)   # row tuned: no gate
    assert off["optimiser"]["certify_gate"] is None and off["optimiser"]["rejected"] == 0
    assert off["row"] == "tuned" and off["label"] == "pregme (tuned)"
    # Theorems 1-2 and feasibility reported beside a family result, gating nothing in the tuned row
    extras = off["pregme_extras"]
    assert extras["checks"] == ["theorems", "feasibility"] and "not gated" in extras["rule"]
    assert isinstance(extras["ok"], bool) and (extras["ok"] or extras["failures"])


def test_every_shipped_preset_validates_against_its_space_and_carries_its_provenance():
    from importlib import resources

    root = resources.files("pregme.experiments").joinpath(tc.PRESET_DIR)
    files = sorted(p.name for p in root.iterdir() if p.name.endswith(".json")) if root.is_dir() else []
    shipped = tc.shipped_presets()
    # presets/tuned/<controller>.json: the tuned row; <controller>-robust.json: the robust row
    names = [f"{c}.json" if tc.row_of_label(label)[1] == "tuned" else f"{c}-robust.json" for label, c, _ in shipped]
    assert names == files
    for (label, controller, options), name in zip(shipped, names):
        row = tc.row_of_label(label)[1]
        assert label == tc.tuned_label(controller, row) == f"{controller} ({row})"
        assert tc.row_of_label(label) == (controller, row)
        parameter_space(controller).values_of(options)
        record = json.loads(root.joinpath(name).read_text())
        for key in ("objective", "budget", "optimiser", "commit", "command", "wall_time_s", "start", "space"):
            assert key in record, (controller, key)
        assert all(s >= TRAINING_SEED_BASE for s in record["budget"]["training_seeds"])
        assert record["command"].startswith(f"pregme tune --controller {controller} ")
        if "row" not in record:  # before issue 25: the PreGME family alone was gated
            assert (record["optimiser"]["certify_gate"] is not None) == (controller in tc.CERTIFIED_FAMILY)
        else:
            assert (record["optimiser"]["certify_gate"] is not None) == (record["row"] == "robust")
            assert record["never_worse_than_start"] and record["label"] == label


# ------------------------------------------------------------------------------------------------
# The theorem repair (issue 11 item 5: the full gate must not starve the PreGME family's search)


def _conditions(controller, values):
    from pregme.control.conditions import check_conditions
    from pregme.controllers.registry import make_controller
    from pregme.sim.plant import Plant

    info = Plant(vehicle="paper").vehicle_info
    return check_conditions(make_controller(controller, info, **parameter_space(controller).options(values)).config)


def test_the_theorem_repair_maps_candidates_around_the_start_into_the_theorem_set():
    space = parameter_space("pregme")
    repair = tc.theorem_repair("pregme")
    start = tc.fallback_start(space)[1]
    assert _conditions("pregme", start).ok and repair(start) == (start, {})  # what holds is not moved
    rng = np.random.default_rng(7)
    raw_fail = 0
    for _ in range(12):
        u = np.clip(space.to_unit(start) + 0.05 * rng.standard_normal(len(space)), 0.0, 1.0)
        raw = space.from_unit(u)
        raw_fail += not _conditions("pregme", raw).ok
        fixed, changes = repair(raw)
        assert _conditions("pregme", fixed).ok, changes
        assert all(after > before and fixed[name] == after and raw[name] == before
                   for name, (before, after) in changes.items())  # only upwards, and recorded
        for a, b in (("position.K", "position.Lambda"), ("attitude.K_xy", "attitude.Lambda_z")):
            assert fixed[a] / fixed[b] == pytest.approx(raw[a] / raw[b], rel=1e-12)  # the loop's ratios kept
        space.check(fixed)
    # the repair is exercised: measured 8 of 12 raw neighbours fail around the shipped tuned (it sits
    # near the theorems' attitude bound), 12 of 12 around the margins-only tuned before it
    assert raw_fail >= 6


def test_the_repair_raises_the_position_product_to_the_bound_of_condition_a_times_the_margin():
    """Only (a) fails (K_p Lambda_p = 3 < delta_f / rho_inf = 0.2 / 0.05 = 4): the gains move to 4 x 1.02."""
    space = parameter_space("pregme")
    start = tc.fallback_start(space)[1]
    raw = {**start, "position.K": 2.0, "position.Lambda": 1.5, "position.eps": 0.1}  # (c) holds at this ε_v
    rep = _conditions("pregme", raw)
    assert [f for f in rep.failures()] == [f"position[{a}] condition (a) fails by {0.2 / 3 - 0.05:.4g}" for a in "xyz"]
    fixed, changes = tc.theorem_repair("pregme", margin=0.02)(raw)
    assert set(changes) == {"position.K", "position.Lambda"}
    assert fixed["position.K"] * fixed["position.Lambda"] == pytest.approx(4.0 * 1.02, rel=1e-12)
    assert fixed["position.K"] / fixed["position.Lambda"] == pytest.approx(2.0 / 1.5, rel=1e-12)
    assert _conditions("pregme", fixed).ok


def test_the_repair_raises_rho0_to_the_checkers_rho0_min_where_condition_c_fails():
    space = parameter_space("pregme")
    start = tc.fallback_start(space)[1]
    raw = {**start, "position.rho0": 1.0}  # e0 = 0.8: (c) needs rho0 > (e0 + kappa_b - rho_inf) e^(l t_f) + rho_inf
    rep = _conditions("pregme", raw)
    assert not rep.ok and all(a.ok_a for a in rep.axes)
    fixed, changes = tc.theorem_repair("pregme")(raw)
    rho0_min = max(a.rho0_min for a in rep.axes if a.loop == "position")
    assert changes == {"position.rho0": [1.0, pytest.approx(1.01 * rho0_min, rel=1e-12)]}
    assert _conditions("pregme", fixed).ok


def _flat_trial(spec: TrialSpec):
    k = spec.controller_options["position"]["K"][0]
    return SyntheticResult(spec.scenario, spec.controller, spec.seed, "OK", "", 1.0, 0.0, series={"t": np.zeros(1)},
                           metrics={"mean_err_cm": 1.0 + k, "band_violation_frac": 0.0})


@pytest.mark.slow
def test_a_tiny_full_gate_tuning_of_pregme_flies_and_its_result_passes_certify(tmp_path):
    from pregme.control.certify import certify
    from pregme.controllers.registry import make_controller
    from pregme.sim.plant import Plant

    kw = dict(n_seeds=1, scenarios=("circle",), sigma0=0.05, trial_fn=_flat_trial, backend="serial", progress=False)
    record = tc.run_controller_tuning("pregme", tmp_path / "on", iterations=2, population=4, row="robust",
                                      gate_checks=tc.GATE_CHECKS, **kw)
    info = Plant(vehicle="paper").vehicle_info
    cert = certify(make_controller("pregme", info, **record["controller_options"]).config, info)
    assert cert.ok, cert.failures()
    opt = record["optimiser"]
    assert opt["certify_gate"]["checks"] == list(tc.GATE_CHECKS)
    assert opt["theorem_repair"]["name"] == "theorems" and opt["theorem_repair"]["margin"] == tc.REPAIR_MARGIN
    assert opt["repaired"] > 0 and sum(h["flown"] for h in record["history"]) > 0
    assert "repair" not in record["command"]
    # what the repair changes: without it the full gate refuses every search candidate (the starts fly)
    off = tc.run_controller_tuning("pregme", tmp_path / "off", iterations=1, population=4, repair=None, row="robust",
                                   gate_checks=tc.GATE_CHECKS, starts=[tc.fallback_start(parameter_space("pregme"))],
                                   **kw)
    assert sum(h["flown"] for h in off["history"]) == 0 and off["start"]["kept"]


def test_the_repair_is_off_where_the_gate_leaves_the_theorems_out(tmp_path):
    record = tc.run_controller_tuning("pregme", tmp_path, iterations=1, population=4, n_seeds=1,
                                      scenarios=("circle",), sigma0=0.05, trial_fn=_flat_trial, backend="serial",
                                      progress=False, row="robust", gate_checks=("margins", "feasibility"),
                                      starts=[tc.fallback_start(parameter_space("pregme"))])
    assert record["optimiser"]["theorem_repair"] is None and record["optimiser"]["repaired"] == 0
    assert tc.theorem_repair("px4") is None


@pytest.mark.parametrize("argv, message", [
    (["--repair-margin", "0.7"], "repair_margin=0.7 is not valid; expected a fraction in (0, 0.5]"),
    (["--repair-margin", "0"], "repair_margin=0.0 is not valid; expected a fraction in (0, 0.5]"),
    (["--repair-margin", "nan"], "repair_margin=nan is not valid; expected a fraction in (0, 0.5]"),
])
def test_repair_margin_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, message):
    assert main(["tune", "--controller", "px4"] + argv + ["--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    with pytest.raises(ConfigError, match=r"repair='yes' is not valid; expected 'theorems', None or a callable"):
        tune(tmp_path, repair="yes")


def test_a_candidate_that_fails_on_the_confirmation_seeds_is_not_the_result(tmp_path):
    """The search's best crashes on one further training seed: the confirmation puts the runner-up first."""
    plain = tune(tmp_path / "plain", confirm_seeds=0)
    assert plain["confirmation"]["flights"] == 0 and plain["objective_cm"] == plain["search_objective_cm"]
    fragile = plain["controller_options"]

    def trial(spec):
        if spec.controller_options == fragile and spec.seed == TRAINING_SEED_BASE + 3:
            return SyntheticResult(spec.scenario, spec.controller, spec.seed, "CRASHED", "", 1.0, 0.0,
                                   series={"t": np.zeros(1)}, metrics={})
        return bowl_trial(spec)

    record = tune(tmp_path / "confirmed", trial_fn=trial)
    conf = record["confirmation"]
    assert conf["seeds"] == [TRAINING_SEED_BASE + k for k in range(2, 2 + tc.CONFIRM_SEEDS)]
    assert conf["changed_result"] and record["controller_options"] != fragile
    first = conf["candidates"][0]  # the search's best: both scenarios fail on that seed, 2 of its 2 x 6 flights
    assert first["search_cost_cm"] == plain["objective_cm"] and first["failed_flights"] == 2
    assert first["flights"] == 2 * (2 + tc.CONFIRM_SEEDS) and first["cost_cm"] > 2 * tc.FAILURE_PENALTY_CM / 12
    assert record["objective_cm"] == min(c["cost_cm"] for c in conf["candidates"]) < first["cost_cm"]
    assert record["objective"]["best_flights"] == 2 * (2 + tc.CONFIRM_SEEDS)
    assert "--confirm-seeds" not in record["command"] and "--confirm-seeds 0" in plain["command"]


def test_the_command_records_the_repair_and_confirmation_options():
    kw = dict(iterations=2, population=4, n_seeds=1, scenarios=tc.TRAINING_SCENARIOS, scored_s=None, sigma0=0.05,
              search_seed=0)
    assert "--no-repair" in tc.tuning_command("pregme", "out", repair=None, theorems_gated=True, **kw)
    assert "repair" not in tc.tuning_command("pregme", "out", repair=None, theorems_gated=False, **kw)
    margin = {"name": "theorems", "margin": 0.05}
    assert "--repair-margin 0.05" in tc.tuning_command("pregme", "out", repair=margin, theorems_gated=True, **kw)
    line = tc.tuning_command("px4", "out", confirm_seeds=2, confirm_top=5, **kw)
    assert "--confirm-seeds 2 --confirm-top 5" in line
    from pregme.cli import build_parser

    args = build_parser().parse_args(line.split()[1:])  # the recorded line parses back to the same options
    assert (args.confirm_seeds, args.confirm_top, args.sigma, args.seeds) == (2, 5, 0.05, 1)


@pytest.mark.slow
def test_the_gate_with_scenarios_judges_their_coupling_and_refuses_what_cannot_fly_them():
    """--gate-scenarios: the margins-only tuned of the issue passes the plain gate but not the cart
    and mixology on q940 with their coupling; the shipped tuned passes both; a configuration whose
    nominal flight crashes is refused with how it ended."""
    from issue11_configs import tuned_before_coupling
    gate = tc.certify_gate("pregme", "q940", scenarios=("mixology",))
    plain = tc.certify_gate("pregme", "q940")
    before = {"config": tuned_before_coupling()}
    assert plain(before)[0]
    ok, deficit, failures = gate(before)
    assert not ok and deficit > 0 and any("scenario mixology" in f and "position envelope" in f for f in failures)
    assert gate({"preset": "tuned"})[0]


@pytest.mark.parametrize("kw, match", [
    (dict(gate_scenarios=("moon",)), "'moon' is not a scenario"),
    (dict(gate_scenarios=("cart",), gate_checks=("theorems", "margins")), "needs 'feasibility'"),
])
def test_bad_gate_scenarios_name_the_parameter(tmp_path, kw, match):
    with pytest.raises(ConfigError, match=match):
        tc.run_controller_tuning("pregme", tmp_path, iterations=1, population=2, trial_fn=lambda s: None,
                                 row="robust", **kw)


# ------------------------------------------------------------------------------------------------
# Issue 25: two rows (tuned, robust) for every controller, never worse than the start, convergence


def test_the_start_is_kept_when_the_search_does_worse(tmp_path):
    """A stub objective whose minimum is the start itself: every search candidate is worse, so the
    result is the start, with the start's own objective over the same flights."""
    start = SPACE.defaults()
    at = SPACE.to_unit(start)

    def trial(spec):
        u = SPACE.to_unit(SPACE.values_of(spec.controller_options))
        err = 1.0 + 10.0 * float(np.sum((u - at) ** 2)) + 0.01 * (spec.seed - TRAINING_SEED_BASE)
        return SyntheticResult(spec.scenario, spec.controller, spec.seed, "OK", "", 1.0, 0.0,
                               series={"t": np.zeros(1)}, metrics={"mean_err_cm": err, "band_violation_frac": 0.0})

    record = tune(tmp_path, trial_fn=trial)
    assert record["start"]["kept"] and record["values"] == start and record["never_worse_than_start"]
    assert record["objective_cm"] == record["start"]["objective_cm"]
    assert record["optimiser"]["search_best_cm"] > record["start"]["search_objective_cm"]  # the search did worse
    assert record["found_at"]["generation"] == -1


def test_the_start_is_the_best_of_the_defaults_and_shipped_presets_that_pass_the_gate(tmp_path):
    """px4: the defaults (MPC_XY_P 0.95) and the shipped tuner preset (1.72) are both starts; a gate
    refusing MPC_XY_P > 1.5 leaves the defaults; without it the bowl prefers the better one."""
    names = [n for n, _ in tc.start_candidates("px4", SPACE, SPACE.defaults())]
    assert names == ["defaults", "shipped preset presets/tuned/px4.json"]
    kw = dict(starts=None, iterations=1, population=2, confirm_seeds=0)
    gated = tune(tmp_path / "gated", reject=lambda o: (o["MPC_XY_P"] <= 1.5, max(0.0, o["MPC_XY_P"] - 1.5), []), **kw)
    cands = {c["name"]: c for c in gated["start"]["candidates"]}
    assert not cands["shipped preset presets/tuned/px4.json"]["passes_gate"] and cands["defaults"]["passes_gate"]
    assert gated["start"]["from"] == "defaults" and not gated["start"]["none_passes_gate"]
    free = tune(tmp_path / "free", **kw)
    costs = {c["name"]: c["cost_cm"] for c in free["start"]["candidates"]}
    assert free["start"]["from"] == min(costs, key=costs.get)
    assert free["budget"]["start_evaluations"] == 2


def test_the_robust_row_gates_every_controller_by_its_margins():
    reject, checks = tc.row_gate("px4", "robust")
    ok, deficit, failures = reject(SPACE.options(SPACE.defaults()))
    assert checks == ["margins"] and not ok and deficit > 0   # PX4's defaults: pitch phase margin 29.2 deg
    assert failures == ["attitude[y]: phase margin 29.2 deg < 30 deg"]
    indi = parameter_space("indi")
    reject, _ = tc.row_gate("indi", "robust")
    assert reject(indi.options(indi.defaults(tc_vehicle())))[0]
    assert tc.row_gate("px4", "tuned") == (None, []) and tc.row_gate("pregme", "tuned") == (None, [])
    assert tc.row_gate("pregme", "robust")[1] == ["margins"]
    with pytest.raises(ConfigError, match="only 'margins'"):
        tc.row_gate("px4", "robust", checks=("margins", "theorems"))
    with pytest.raises(ConfigError, match="row='tuned'"):
        tc.row_gate("pregme", "tuned", checks=("margins",))
    with pytest.raises(ConfigError, match="expected 'margins'"):
        tc.row_gate("pregme", "robust", checks=("theorems",))
    with pytest.raises(ConfigError, match="row='best' is not valid"):
        tc.row_gate("px4", "best")


def tc_vehicle():
    from pregme.sim.plant import Plant
    return Plant(vehicle="paper").vehicle_info


def test_two_search_seeds_record_their_curves_agreement_and_a_figure(tmp_path):
    record = tc.run_row("px4", tmp_path, search_seeds=(0, 1), iterations=3, population=4, n_seeds=2,
                        scenarios=("circle",), trial_fn=bowl_trial, backend="serial", progress=False,
                        starts=[("defaults", SPACE.defaults())])
    stored = json.loads((tmp_path / "px4-tuned.json").read_text())
    assert stored["agreement"] == record["agreement"] and len(stored["searches"]) == 2
    a = record["agreement"]
    objs = [s["objective_cm"] for s in record["searches"]]
    assert a["search_seeds"] == [0, 1] and a["objectives_cm"] == objs
    assert a["spread"] == pytest.approx((max(objs) - min(objs)) / min(objs)) and a["agree"] == (a["spread"] <= 0.05)
    assert record["objective_cm"] == min(objs)
    for s in record["searches"]:
        rows = np.asarray(s["curve"])
        assert len(rows) == 1 + 3 * 4 and list(rows[:, 0]) == list(range(1, 14))
        assert np.all(np.diff(rows[:, 2]) <= 0)   # the best so far never rises
    assert (tmp_path / "px4-tuned-search0.json").exists() and (tmp_path / "px4-tuned-search1.json").exists()
    assert (tmp_path / "px4-tuned-convergence.png").stat().st_size > 1000
    assert "--search-seed 0 1" in record["command"]
    with pytest.raises(ConfigError, match="search_seeds"):
        tc.run_row("px4", tmp_path, search_seeds=(1, 1), trial_fn=bowl_trial)


def test_the_robust_row_preset_loads_as_its_row(tmp_path):
    tune(tmp_path, iterations=1, population=2, confirm_seeds=0, row="robust", reject=lambda o: (True, 0.0, []))
    label, controller, _ = tc.load_preset(tmp_path / "px4-robust.json")
    assert (label, controller) == ("px4 (robust)", "px4")


@pytest.mark.parametrize("argv, message", [
    (["--search-seed", "-1"], "--search-seed=-1 is not valid; expected integers >= 0"),
    (["--search-seed", "2", "2"], "--search-seed=2 2 is not valid; expected distinct seeds"),
    (["--gate-checks", "margins"], "gate_checks=['margins'] is not valid for row='tuned'"),
    (["--row", "robust", "--gate-checks", "theorems"], "gate_checks=['theorems'] is not valid; expected 'margins'"),
    (["--row", "robust", "--gate-checks", "margins", "feasibility"], "is not valid for px4: only 'margins'"),
])
def test_row_and_search_seed_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, message):
    assert main(["tune", "--controller", "px4", "--iterations", "1"] + argv + ["--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_an_unknown_row_is_one_line_and_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["tune", "--row", "best", "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert exit_.value.code == 2 and "argument --row: invalid choice: 'best'" in err and len(err.splitlines()) == 1

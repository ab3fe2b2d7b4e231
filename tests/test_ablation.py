"""What each part of PreGME buys (issue 12 item 3): the envelope switch, the one-switch rows and the
ablation's statistics.

The envelope switch: PreGME's laws act on z = ξ̃ − β and never read ρ; ρ enters only through the
preset rate c (limits.hpp: the Lemma's lower bound (6) and the attitude-step bound (4)). The analytic
case: an initial error of 0.9 m against ρ0 = 1 m. With the envelope the Lemma asks for
c = |b| / (ρ0 − |ξ̃(0)| − μρ∞) = 0.9 / 0.075 = 12 /s; without it c is the largest the thrust bound
(1) allows, l(c + l)|ξ̃(0)| = κ(T_max/m − g), and in both the law is the one of the plain error
with the same gains and the β of that c.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from pregme.vehicle import VehicleInfo

pytest.importorskip("pregme._core")
from pregme.control.config import get_preset  # noqa: E402
from pregme.control.core import PreGMEController  # noqa: E402
from pregme.controllers.pregme import ABLATION_REGISTERED, ABLATION_SWITCHES  # noqa: E402
from pregme.controllers.registry import make_controller  # noqa: E402
from pregme.experiments import ablation as ab  # noqa: E402
from pregme.experiments.mismatch import DEFAULT_CONTROLLERS as DEFAULT_MISMATCH  # noqa: E402

E3 = np.array([0.0, 0.0, 1.0])
DT = 0.004
MASS, F_MAX, G = 7.929, 41.3, 9.81
P_D = np.array([0.0, 0.0, -1.5])
XI0 = np.array([0.9, 0.0, 0.0])
Q_LEVEL = np.array([1.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def vehicle() -> VehicleInfo:
    r = 0.45 / np.sqrt(2.0)
    return VehicleInfo(
        mass_total_kg=MASS, mass_base_kg=5.4, inertia_base_B=np.diag([0.192, 0.189, 0.305]),
        rotor_pos_B=np.array([[r, r, -0.07], [-r, -r, -0.07], [r, -r, -0.07], [-r, r, -0.07]]),
        rotor_spin=np.array([1.0, 1.0, -1.0, -1.0]), yaw_moment_coeff_m=0.025,
        thrust_min_N=0.0, thrust_max_N=F_MAX, motor_time_constant_s=0.05, gravity_mps2=G)


def _beta_ddot(t, xi0, l, c):
    """β'' of β = β0 e^{−lt} + (b/c)(1 − e^{−ct}) e^{−lt}, b = l ξ0 (at rest), independent of the core."""
    b = l * xi0
    el, elc = np.exp(-l * t), np.exp(-(l + c) * t)
    return l * l * xi0 * el + (b / c) * (l * l * el - (l + c) ** 2 * elc)


def _fly_one_tick(vehicle, **switch):
    cfg = get_preset("paper").replace(position={"rho0": (1.0, 1.0, 1.0)}, **switch)
    ctl = PreGMEController(vehicle, cfg)
    ctl.reset(P_D + XI0, np.zeros(3), Q_LEVEL, np.zeros(3), P_D)
    c_at_reset = np.array(ctl.diagnostics()["c_p"])
    ctl.update(P_D + XI0, np.zeros(3), Q_LEVEL, np.zeros(3), P_D, dt=DT, position_tick=True)
    return cfg, ctl.diagnostics(), c_at_reset


def _law_residual(d, cfg):
    """T_demand/m − g n − Δ̂_v − (Λ + K) s + Λ² z: the law of the plain error z = ξ̃ − β makes it −β''."""
    lam, k = np.array(cfg.position.Lambda), np.array(cfg.position.K)
    return d["T_vec_demand"] / MASS - G * E3 - d["delta_hat_v"] - (lam + k) * d["s_p"] + lam * lam * d["z_p"]


def test_envelope_on_gives_the_lemmas_c_and_off_the_thrust_bounds_c(vehicle):
    cfg, on, c_on = _fly_one_tick(vehicle)
    _, off, c_off = _fly_one_tick(vehicle, envelope_shaping=False)
    mu, rho_inf = cfg.preset_envelope_margin, cfg.position.rho_inf[0]
    assert c_on[0] == pytest.approx(0.9 / (1.0 - 0.9 - mu * rho_inf), rel=1e-12)  # 12 /s > the configured 5
    kappa, t_max = cfg.preset_accel_share, cfg.thrust_max_share * 4 * F_MAX
    c_thrust = kappa * (t_max / MASS - G) / (1.0 * 0.9) - 1.0  # peak |β''| = l(c + l)|ξ̃(0)| at the bound
    assert c_off[0] == pytest.approx(c_thrust, rel=1e-6) and c_off[0] < cfg.position.c[0]
    for d, c in ((on, c_on), (off, c_off)):
        np.testing.assert_allclose(d["c_p"], c, rtol=0, atol=0)  # no restart in between
        # The same law of the plain error in both; only β's rate differs.
        np.testing.assert_allclose(d["z_p"], XI0 - d["beta_p"], rtol=0, atol=1e-12)
        beta_dd = _beta_ddot(d["t_manoeuvre_p"], XI0, 1.0, c)
        np.testing.assert_allclose(_law_residual(d, cfg), -beta_dd, rtol=1e-6, atol=1e-9)
    assert not np.allclose(on["T_vec_demand"], off["T_vec_demand"])


def test_envelope_switch_changes_nothing_with_the_fixed_c_or_without_the_preset(vehicle):
    for other in ({"feasible_preset": False}, {"preset_trajectory": False}):
        _, on, _ = _fly_one_tick(vehicle, **other)
        _, off, _ = _fly_one_tick(vehicle, envelope_shaping=False, **other)
        for key in ("c_p", "beta_p", "T_vec_demand", "torque_cmd"):
            np.testing.assert_array_equal(on[key], off[key])


def test_envelope_switch_is_a_validated_boolean():
    from pregme.errors import ConfigError

    with pytest.raises(ConfigError, match="envelope_shaping=1"):
        get_preset("paper").replace(envelope_shaping=1)


def _fields_that_differ(a, b) -> set[str]:
    return {f.name for f in dataclasses.fields(a) if getattr(a, f.name) != getattr(b, f.name)}


TUNED = [("pregme-checked", "pregme", {"preset": "paper", "position": {"alpha": (0.5,) * 3, "K": (4.0,) * 3}})]


@pytest.mark.parametrize("presets", [[], TUNED])
def test_every_ablation_row_is_the_full_controller_with_one_switch(vehicle, presets):
    rows = ab.entries(presets)
    full = make_controller(rows[0].controller, vehicle, **rows[0].options).config
    base = ab.base_values(presets)
    assert rows[0].label == ("pregme-checked-shipped" if presets else "pregme") == base.label
    assert base.tuned == bool(presets)
    # every variant carries its base's full label, so a row's name says which values it flies
    assert all(r.label.startswith(base.label + "~") for r in rows[1:] if r.controller == "pregme")
    if presets:
        assert full.position.alpha == (0.5,) * 3 and full.position.K == (4.0,) * 3
    by_label = {r.label: r for r in rows}
    for suffix, (_, switch) in ABLATION_SWITCHES.items():
        row = by_label[f"{base.label}~{suffix}"]
        cfg = make_controller(row.controller, vehicle, **row.options).config
        assert _fields_that_differ(full, cfg) == set(switch)
    # the registered rows of the paper's ablation are the same switches on the paper preset
    for suffix, name in ABLATION_REGISTERED.items():
        same = make_controller("pregme", vehicle, **ABLATION_SWITCHES[suffix][1]).config
        assert _fields_that_differ(make_controller(name, vehicle).config, same) == set()


def test_a_shipped_variant_preset_is_its_own_row_and_labels_stay_distinct():
    presets = TUNED + [("gme-linear-tuned", "gme-linear", {"preset": "paper"})]
    rows = ab.entries(presets)
    assert [r.label for r in rows][-1] == "gme-linear-tuned" and rows[-1].controller == "gme-linear"
    assert ab.distinct_label("pregme-checked") == "pregme-checked-shipped"  # the registered hand-tuned preset
    assert "pregme-checked-shipped" in ab.base_values(presets).source
    row = {"label": "gme-linear-tuned", "part": rows[-1].part, "pairs": 9, "changed_pairs": 9, "significant": True,
           "median_change_pct": -5.0, "median_change_changed_pct": -5.0, "smallest_possible_p": 0.004}
    assert ab.verdict(row) == "gme-linear-tuned lower"  # a whole controller, not a part taken away


def _rec(label, seed, err, scenario="circle", status="OK"):
    return {"spec": {"label": label, "seed": seed, "scenario": scenario}, "status": status,
            "metrics": {"mean_err_cm": err, "steady_mean_err_cm": None}}


def test_rows_give_the_paired_test_against_the_full_controller_and_holm_over_the_family():
    full = [_rec("pregme", s, 1.0 + s) for s in range(6)]
    worse = [_rec("pregme~no-eso", s, 1.1 * (1.0 + s)) for s in range(6)]
    same = [_rec("pregme~no-envelope", s, 1.0 + s) for s in range(6)]
    lost = [_rec("pregme~no-preset", s, 1.0 + s + (0.1 if s % 2 else -0.1)) for s in range(5)]
    lost.append(_rec("pregme~no-preset", 5, None, status="DIVERGED"))
    result = ab.ablation_rows(full + worse + same + lost)
    cells = {c["label"]: c for c in result["cells"]}
    assert cells["pregme"]["p"] is None and cells["pregme"]["mean_cm"] == pytest.approx(3.5)
    assert cells["pregme~no-eso"]["change_pct"] == pytest.approx(10.0)
    assert cells["pregme~no-eso"]["p"] == pytest.approx(2 / 2 ** 6)  # six pairs, all worse: exact p
    assert cells["pregme~no-envelope"]["p"] == 1.0 and cells["pregme~no-preset"]["failed"] == 1
    assert cells["pregme~no-preset"]["pairs"] == 5
    overall = {r["label"]: r for r in result["overall"]}
    eso = overall["pregme~no-eso"]
    assert eso["median_change_pct"] == pytest.approx(10.0)
    # Holm over three tests: the smallest p times 3
    assert eso["p_holm"] == pytest.approx(3 * 2 / 2 ** 6) and not eso["significant"]
    assert ab.verdict(overall["pregme~no-envelope"]) == "identical flights: the part never acted"
    assert "not significant" in ab.verdict(eso)
    table = ab.overall_markdown(result)
    assert "| pregme~no-eso |" in table and "+10.0 %" in table and "1 of 6" in table
    assert "| circle | pregme~no-eso | 3.85 [" in ab.cells_markdown(result)


def test_a_part_that_pays_off_significantly_is_named_so():
    full = [_rec("pregme", s, 1.0 + 0.1 * s, scenario=sc) for s in range(6) for sc in ("circle", "grab")]
    worse = [_rec("pregme~no-eso", s, 2.0 + 0.1 * s, scenario=sc) for s in range(6) for sc in ("circle", "grab")]
    (row,) = ab.ablation_rows(full + worse)["overall"]
    assert row["pairs"] == 12 and row["significant"] and row["p_holm"] < 0.05
    assert ab.verdict(row) == "the part pays off (error higher without it)"
    assert math.isfinite(row["median_change_pct"]) and row["median_change_pct"] > 50


@pytest.mark.slow
def test_reproduce_carries_the_ablation_and_the_model_error_sections(tmp_path):
    """The section builders on synthetic trials: their tables, figures (embedded), files and words."""
    import base64
    import html
    import re

    from pregme.experiments.reproduce import ABLATION_TITLE, MISMATCH_TITLE, reproduce
    from pregme.experiments.synthetic import synthetic_trial

    report = reproduce(tmp_path, n_trials=2, quick=True, scenarios=("circle",), trial_fn=synthetic_trial,
                       backend="serial", progress=False, presets=[])
    text = report.read_text()
    drawn = {p.stem: p for p in (tmp_path / "figures").glob("*.png")}
    embedded = {base64.b64decode(e) for e in re.findall(r"<img src='data:image/png;base64,([^']+)'", text)}
    for name in ("ablation", "mismatch-circle"):
        assert drawn[name].read_bytes() in embedded
    plain = html.unescape(re.sub("<[^>]+>", "", text))
    assert ABLATION_TITLE in plain and MISMATCH_TITLE in plain
    # the ablation: the base values named (no preset shipped here), the added scenarios flown, every row
    assert "no tuned pregme preset is shipped" in plain and "circle, circle-offset, grab" in plain
    for suffix in ABLATION_SWITCHES:
        assert f"pregme~{suffix}" in plain
    stored = json.loads((tmp_path / "ablation" / "ablation.json").read_text())
    assert {c["scenario"] for c in stored["cells"]} == {"circle", "circle-offset", "grab"}
    assert all(r["p_holm"] is not None for r in stored["overall"])  # synthetic: the same made-up flights
    # the model error: every controller, the largest size of every setting, the seed count that cannot test
    mism = json.loads((tmp_path / "mismatch" / "mismatch.json").read_text())
    assert {r["controller"] for r in mism["rows"]} == set(DEFAULT_MISMATCH)
    assert "payload 1 kg" in plain and "n = 1: no interval or test" in plain

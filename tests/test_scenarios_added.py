"""The scenarios added for the fair benchmark: trajectories that start 0.3 m off the reference (where
the preset error trajectory has something to shape) and an unannounced payload grab in flight."""

import numpy as np
import pytest

from pregme.errors import ConfigError
from pregme.scenarios import PAPER_SCENARIOS, list_scenarios, load_scenario, parse_scenario
from pregme.sim.runner import run_trial


@pytest.mark.parametrize("name, base", [("circle-offset", "circle"), ("figure8-offset", "figure8")])
def test_offset_scenarios_fly_the_papers_reference_from_0_3_m_away(name, base):
    sc, ref = load_scenario(name), load_scenario(base)
    assert sc.reference_start_p_W == ref.start_p_W
    assert np.linalg.norm(np.subtract(sc.start_p_W, ref.start_p_W)) == pytest.approx(0.3)
    t = np.linspace(0.0, sc.duration_s, 211)
    np.testing.assert_array_equal(sc.trajectory().sample(t)[0], ref.trajectory().sample(t)[0])
    assert sc.window == (0.0, sc.duration_s)  # the recovery is scored
    assert (sc.arm, sc.duration_s, sc.payload) == (ref.arm, ref.duration_s, ref.payload)


def test_the_preset_trajectory_matters_only_where_the_flight_starts_off_the_reference():
    # On the paper's circle the vehicle starts on the reference (1-2 cm of perturbation) and
    # pregme and baseline-3 (no preset trajectory) fly almost the same; 0.3 m off, they do not.
    gap = {}
    for name in ("circle", "circle-offset"):
        a = run_trial(name, "pregme", seed=0, duration_s=3.0)
        b = run_trial(name, "baseline-3", seed=0, duration_s=3.0)
        assert a.status.name == b.status.name == "OK"
        gap[name] = float(np.max(np.linalg.norm(a.series["p"] - b.series["p"], axis=1)))
        if name == "circle-offset":
            assert np.linalg.norm(a.series["err"][0]) == pytest.approx(0.3, abs=0.03)
    assert gap["circle"] < 0.01     # measured 0.005 m
    assert gap["circle-offset"] > 0.05  # measured 0.11 m


def test_grab_scenario_grasps_an_unannounced_payload_mid_flight():
    sc = load_scenario("grab")
    (fault,) = sc.faults
    assert (fault.kind, fault.t_s, fault.magnitude) == ("payload_grab", 10.0, 0.5)
    assert sc.payload == "none" and sc.window == (5.0, 21.0)
    r = run_trial("grab", "pregme-checked", seed=0, duration_s=11.0)
    assert r.status.name == "OK", r.message
    held = r.series["obj_shaker_held"] > 0.5
    assert not held[r.series["t"] < 9.99].any() and held[r.series["t"] >= 10.0].all()


def test_start_offset_is_validated_with_one_line():
    base = {"name": "x", "duration_s": 2.0, "start_p_W": [0.0, 0.0, -1.5],
            "segments": [{"kind": "hold", "duration_s": 2.0}]}
    with pytest.raises(ConfigError, match=r"start_offset_m\[0\]=2\.0 is outside the valid range \[-1\.0, 1\.0\]"):
        parse_scenario({**base, "start_offset_m": [2.0, 0.0, 0.0]})
    with pytest.raises(ConfigError, match=r"start_offset_m=0\.3 must be a list of 3 numbers"):
        parse_scenario({**base, "start_offset_m": 0.3})
    plain = parse_scenario(base)
    assert plain.reference_start_p_W is None and plain.trajectory()(0.0).p_W.tolist() == [0.0, 0.0, -1.5]


def test_the_papers_six_stay_what_the_paper_comparisons_fly():
    from pregme.experiments.flight_comparison import comparison_specs

    assert set(PAPER_SCENARIOS) < set(list_scenarios())
    assert {s.scenario for s in comparison_specs(1, 0)} == set(PAPER_SCENARIOS)

"""The arm profiles on any arm (pregme.scenarios.arm_profiles.derived_profile, pregme.sim.arm_motion)."""

from pathlib import Path

import numpy as np
import pytest

from pregme.errors import ConfigError
from pregme.scenarios import arm_profiles as ap
from pregme.sim import arm_motion as am
from pregme.sim import model_builder as mb

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "vehicles"
HEXA, QUAD = str(EXAMPLES / "hexa_arm3.toml"), str(EXAMPLES / "quad_plus_arm4.toml")


@pytest.mark.parametrize("vehicle", ["paper", "q940"])
def test_the_shipped_arms_fly_the_papers_profiles_as_written(vehicle):
    params = mb.load_parameters(vehicle)
    for name in ap.list_profiles():
        assert am.profile_for_arm(name, params) is ap.get_profile(name)


@pytest.mark.parametrize("vehicle", [HEXA, QUAD])
def test_a_derived_swing_reaches_the_papers_end_effector_speed_inside_the_joint_ranges(vehicle):
    params = mb.load_parameters(vehicle)
    lo, hi = np.array([link["range"] for link in params["arm"]["links"]]).T
    for name in ("fast_swing", "shake"):
        prof = am.profile_for_arm(name, params)
        assert len(prof.q_offset) == len(lo)
        assert am.reference_ee_speed(params, prof) == pytest.approx(ap.DERIVED_PEAK_EE_SPEED_MPS[name], rel=1e-3)
        t = np.linspace(0.0, 20.0, 2001)
        q = np.array([prof.reference(x)[0] for x in t])
        assert np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12)
        np.testing.assert_array_equal(prof.reference(0.0)[0], 0.0)  # starts at rest in the zero pose


def test_the_reference_speed_of_one_swinging_joint_is_amplitude_times_rate_times_lever():
    # Only the hexa's shoulder swings: the end effector turns rigidly about the shoulder axis, at
    # |qd| times its distance from the axis (0.13 m upper arm + 0.14 m to the grasp point).
    params = mb.load_parameters(HEXA)
    amp, omega = 0.3, 4.0
    prof = ap.ArmProfile("one", q_offset=(0.0, 0.0, 0.0), terms=(ap.Sinusoid(1, amp, omega),))
    assert am.reference_ee_speed(params, prof) == pytest.approx(amp * omega * 0.27, rel=1e-3)


@pytest.mark.parametrize("seed", range(5))
def test_derived_profiles_stay_inside_any_ranges(seed):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 9))
    lo = -rng.uniform(0.05, 3.0, k)
    hi = rng.uniform(0.05, 3.0, k)
    for name in ap.list_profiles():
        prof = ap.derived_profile(name, lo, hi, float(rng.uniform(0.0, 1.0)))
        q = np.array([prof.reference(x)[0] for x in np.linspace(0.0, 30.0, 3001)])
        assert np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12), name


@pytest.mark.parametrize("kwargs, words", [
    (dict(name="nope", lo=[-1.0], hi=[1.0]), "arm profile='nope' is unknown"),
    (dict(name="hold", lo=[1.0], hi=[-1.0]), "must be one [low, high] per joint, low < high"),
    (dict(name="shake", lo=[-1.0], hi=[1.0], scale=1.5), "scale=1.5 is out of range; valid: [0, 1]"),
])
def test_bad_input_to_the_rule_names_it(kwargs, words):
    with pytest.raises(ConfigError) as err:
        ap.derived_profile(**kwargs)
    assert words in str(err.value)


# ---- Grasping scenarios, payload margin, what a vehicle cannot fly -----------------------------

@pytest.mark.parametrize("vehicle", ["paper", "q940"])
def test_the_shipped_vehicles_fly_the_grasping_scenarios_as_written(vehicle):
    from pregme.scenarios import load_scenario

    params = mb.load_parameters(vehicle)
    for name in ("mixology", "cart", "setpoint"):
        sc = load_scenario(name)
        assert am.scenario_for_vehicle(sc, params) is sc


def test_a_shorter_arm_flies_the_grasp_lower_by_the_difference_of_the_hang():
    from pregme.scenarios import GRASP_HANG_M, load_scenario

    params = mb.load_parameters(HEXA)
    hang = am.grasp_hang_m(params)
    assert hang == pytest.approx(0.0500 + 0.045 + 0.035 + 0.13 + 0.14 + 0.0043, abs=2e-3)  # mount, links, grasp
    sc = load_scenario("mixology")
    moved = am.scenario_for_vehicle(sc, params)
    dz = GRASP_HANG_M - hang
    assert moved.start_p_W[2] == pytest.approx(sc.start_p_W[2] + dz)
    for a, b in zip(sc.segments, moved.segments):
        if a.to is not None:
            assert b.to[:2] == a.to[:2] and b.to[2] == pytest.approx(a.to[2] + dz)
    assert moved.payload_start_p_W == sc.payload_start_p_W  # the objects stay put
    assert am.scenario_for_vehicle(load_scenario("circle"), params).segments == load_scenario("circle").segments


def test_what_a_vehicle_cannot_fly_is_one_line_and_a_heavy_payload_is_refused(tmp_path):
    from pregme.scenarios import load_scenario

    assert am.scenario_unfit(load_scenario("setpoint"), QUAD) is None
    why = am.scenario_unfit(load_scenario("staff"), QUAD)
    assert why.startswith("staff: ") and "needs the vehicle file's [payloads.staff] table" in why and "\n" not in why
    heavy = tmp_path / "heavy.toml"
    heavy.write_text(Path(HEXA).read_text().replace("mass = 0.220\nradius", "mass = 2.5\nradius").replace(
        'urdf = "hexa_arm3.urdf"', f'urdf = "{EXAMPLES / "hexa_arm3.urdf"}"'))
    why = am.scenario_unfit(load_scenario("mixology"), str(heavy))
    assert "payload='shaker' makes it carry 2.500 kg: thrust-to-weight 0.92; valid: >= 1.2" in why

"""``pregme vehicle``: the summary's numbers against hand-derived cases, the strike check, the CLI."""

import re
from importlib import resources

import numpy as np
import pytest

from pregme.cli import main
from pregme.sim.vehicle_summary import summarize

SAMPLES = 300  # few: the tests check the rules, not the search's reach


@pytest.fixture(scope="module")
def paper():
    return summarize("paper", samples=SAMPLES)


def test_thrust_to_weight_and_hover_share_follow_from_mass_and_rotor_limit(paper):
    weight = paper.mass_total_kg * 9.81
    assert paper.thrust_to_weight == pytest.approx(4 * 41.3 / weight, rel=1e-12)
    np.testing.assert_allclose(paper.hover_fraction, weight / 4 / 41.3, rtol=1e-9)


def test_authority_at_hover_is_the_hand_derived_quad_x_bound(paper):
    # Hover per rotor h = mg/4 is below f_max/2 and f_min = 0, so the largest roll torque empties one
    # side and doubles the other: tau = a * 4h = a m g, a = the rotors' lateral arm (0.3182 m). The
    # largest yaw torque empties one spin direction: tau = kappa m g (kappa = 0.025 m).
    weight = paper.mass_total_kg * 9.81
    assert paper.authority_Nm["roll"] == pytest.approx(0.31820 * weight, rel=2e-3)
    assert paper.authority_Nm["pitch"] == pytest.approx(0.31820 * weight, rel=2e-3)
    assert paper.authority_Nm["yaw"] == pytest.approx(0.025 * weight, rel=1e-6)
    assert paper.authority_radps2["roll"] == pytest.approx(paper.authority_Nm["roll"] / paper.inertia_total_B[0, 0])


def test_the_whole_vehicles_centre_of_mass_hangs_below_the_base(paper):
    # FRD: the arm hangs underneath, so the common centre of mass is below (+z) the base's.
    assert 0.05 < paper.com_total_B[2] < 0.3
    assert abs(paper.com_total_B[0]) < 0.01
    assert np.all(np.linalg.eigvalsh(paper.inertia_total_B) > 0)


def _with_ranges(tmp_path, ranges: dict[int, float], name: str = "paper"):
    text = resources.files("pregme.models").joinpath(f"vehicle_{name}.toml").read_text()
    starts = [m.start() for m in re.finditer(r"^range = ", text, re.M)]
    for j in sorted(ranges, reverse=True):
        end = text.index("\n", starts[j])
        text = text[:starts[j]] + f"range = [{-ranges[j]}, {ranges[j]}]" + text[end:]
    path = tmp_path / f"{name}_ranges.toml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("name, depth_cm", [("paper", 3.2), ("q940", 3.7)])
def test_the_datasheet_joint_limits_are_refused_at_load_and_the_flight_limits_clear_the_rotors(name, depth_cm, tmp_path):
    # The Ti5's datasheet ranges (j2 +-1.9, j3 +-2.86 rad) let the gripper into a rotor disc: the file
    # is refused in one line naming the link, the rotor and the joints. The shipped flight limits
    # (+-1.0, +-1.2 rad) clear every rotor (measured: paper 8.9 cm, q940 4.3 cm).
    from pregme.errors import ConfigError
    from pregme.sim import model_builder as mb

    path = _with_ranges(tmp_path, {1: 1.9, 2: 2.86}, name)
    with pytest.raises(ConfigError, match=rf"the arm can strike rotor [1-4]: gripper reaches {depth_cm} cm into its "
                                          r"disc at joints \(([+-]\d\.\d\d, ){5}[+-]\d\.\d\d\) rad") as err:
        mb.load_parameters(path)
    assert "\n" not in str(err.value)
    shipped = summarize(name, samples=SAMPLES).clearance
    assert shipped.clearance_m > 0.04
    assert np.all(np.abs(shipped.joint_pos[1:3]) <= [1.0 + 1e-9, 1.2 + 1e-9])


def test_pregme_vehicle_prints_one_screen_and_writes_the_views(tmp_path, capsys):
    png = tmp_path / "v.png"
    assert main(["vehicle", "q940", "--png", str(png), "--samples", str(SAMPLES)]) == 0
    out = capsys.readouterr().out
    assert len(out.splitlines()) <= 24
    for words in ("thrust-to-weight 1.47", "authority at hover", "arm reach", "rotor clearance   4.3 cm", "three views"):
        assert words in out
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize("argv, words", [
    (["vehicle", "paper", "--samples", "-1"], "--samples=-1 is out of range; valid: [0, 1000000]"),
    (["vehicle", "nope.toml"], "vehicle='nope.toml': no such file"),
    (["vehicle", "nope"], "vehicle='nope' is not a known vehicle"),
])
def test_bad_input_is_one_line_and_exit_2(argv, words, capsys):
    assert main(argv) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and words in err[0], err


EXAMPLES = __import__("pathlib").Path(__file__).resolve().parents[1] / "examples" / "vehicles"


@pytest.mark.parametrize("file, rotors, joints, mass", [("hexa_arm3.toml", 6, 3, 2.07), ("quad_plus_arm4.toml", 4, 4, 1.54)])
def test_the_example_vehicles_load_clear_their_rotors_and_have_thrust_to_weight_about_2(file, rotors, joints, mass):
    s = summarize(str(EXAMPLES / file), samples=SAMPLES)
    assert s.rotors == rotors and len(s.clearance.joint_pos) == joints
    assert s.mass_total_kg == pytest.approx(mass, abs=0.005)
    assert 1.9 < s.thrust_to_weight < 2.2 and s.clearance.clearance_m > 0.01
    # hover: equal shares on the symmetric layouts, every rotor below its maximum
    np.testing.assert_allclose(s.hover_fraction, s.hover_fraction[0], rtol=1e-3)
    assert np.all(s.hover_fraction < 0.55)

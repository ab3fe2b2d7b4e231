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


def _with_ranges(tmp_path, ranges: dict[int, float]):
    text = resources.files("pregme.models").joinpath("vehicle_paper.toml").read_text()
    starts = [m.start() for m in re.finditer(r"^range = ", text, re.M)]
    for j in sorted(ranges, reverse=True):
        end = text.index("\n", starts[j])
        text = text[:starts[j]] + f"range = [{-ranges[j]}, {ranges[j]}]" + text[end:]
    path = tmp_path / "paper_limited.toml"
    path.write_text(text)
    return str(path)


def test_the_datasheet_joint_limits_let_the_gripper_into_a_rotor_disc_and_tighter_ones_do_not(paper, tmp_path):
    # Measured: with the Ti5's ranges (j2 +-1.9, j3 +-2.86 rad) the gripper reaches about 3 cm into a
    # disc; with j2 +-1.0 and j3 +-1.2 rad (every scenario's arm motion lies within +-0.65 and +-0.6)
    # it stays clear. Narrowing the joint box can only raise the clearance.
    assert paper.strikes
    limited = summarize(_with_ranges(tmp_path, {1: 1.0, 2: 1.2}), samples=SAMPLES)
    assert not limited.strikes and limited.clearance_m > paper.clearance_m
    assert np.all(np.abs(limited.clearance_joint_pos[1:3]) <= [1.0 + 1e-9, 1.2 + 1e-9])


def test_pregme_vehicle_prints_one_screen_and_writes_the_views(tmp_path, capsys):
    png = tmp_path / "v.png"
    assert main(["vehicle", "q940", "--png", str(png), "--samples", str(SAMPLES)]) == 0
    out = capsys.readouterr().out
    assert len(out.splitlines()) <= 24
    for words in ("thrust-to-weight 1.47", "authority at hover", "arm reach", "three views"):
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

"""The vehicle file (pregme.sim.vehicle_file): the shipped vehicles' format, read from a path, and
every validation rule as one line naming the key and its value (exit 2 on the command line)."""

import re
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from pregme.errors import ConfigError
from pregme.sim import model_builder as mb
from pregme.sim import vehicle_file

DOCS = Path(__file__).resolve().parents[1] / "docs" / "vehicles.md"


def _shipped_text(name: str) -> str:
    return resources.files("pregme.models").joinpath(f"vehicle_{name}.toml").read_text()


def _shipped(name: str = "paper") -> dict:
    return tomllib.loads(_shipped_text(name))


def _write(tmp_path: Path, params: dict, name: str = "mine.toml") -> Path:
    """A vehicle file written from a table (a small TOML writer: tables, arrays of tables, values)."""
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v + '"'
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        return repr(v)

    lines = []

    def table(prefix: str, t: dict):
        scalars = {k: v for k, v in t.items() if not isinstance(v, dict)
                   and not (isinstance(v, list) and v and isinstance(v[0], dict) and k == "links")}
        if prefix:
            lines.append(f"[{prefix}]")
        lines.extend(f"{k} = {value(v)}" for k, v in scalars.items())
        for k, v in t.items():
            if isinstance(v, dict):
                table(f"{prefix}.{k}" if prefix else k, v)
            elif k == "links":
                for item in v:
                    lines.append(f"[[{prefix}.{k}]]")
                    lines.extend(f"{kk} = {value(x)}" for kk, x in item.items())

    table("", params)
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("name", mb.available_vehicles())
def test_the_shipped_vehicles_pass_the_file_checks(name):
    vehicle_file.validate(_shipped(name), where=name)


def test_a_vehicle_file_flies_the_same_model_as_its_shipped_name(tmp_path):
    from pregme.sim.plant import Plant

    path = tmp_path / "copy_of_paper.toml"
    path.write_text(_shipped_text("paper"))
    a, b = Plant(vehicle="paper").vehicle_info, Plant(vehicle=str(path)).vehicle_info
    assert a.mass_total_kg == b.mass_total_kg
    np.testing.assert_array_equal(a.inertia_base_B, b.inertia_base_B)
    np.testing.assert_array_equal(a.rotor_pos_B, b.rotor_pos_B)
    # A model-error suffix works on a path as on a name: the plant changes, vehicle_info does not.
    c = Plant(vehicle=f"{path}:arm-mass=1.2")
    assert c.vehicle_info.mass_total_kg == a.mass_total_kg
    assert c.model.body_subtreemass[1] > Plant(vehicle="paper").model.body_subtreemass[1]


def test_the_writer_used_below_round_trips(tmp_path):
    params = _shipped("paper")
    assert tomllib.loads(_write(tmp_path, params).read_text()) == params


def _broken(mutate) -> dict:
    params = _shipped("paper")
    mutate(params)
    return params


# (what is broken, the mutation, the words the one-line message must carry)
BAD = [
    ("unknown key", lambda p: p["rotors"].update(thrust_max_n=41.3), r"rotors\.thrust_max_n = 41\.3 is not a known key"),
    ("missing mass", lambda p: p["arm"]["links"][2].pop("mass"), r"arm\.links\[2\]\.mass is missing"),
    ("negative mass", lambda p: p["base"]["components"][0].update(mass=-1.0),
     r"base\.components\[0\]\.mass = -1\.0 is out of range; valid: \(0, 100\] kg"),
    ("non-positive-definite inertia", lambda p: p["arm"]["links"][0].update(cad_inertia=[1e-4, 1e-4, -1e-4, 0, 0, 0]),
     r"arm\.links\[0\]\.cad_inertia = .* is not positive definite"),
    ("impossible inertia", lambda p: p["arm"]["links"][0].update(cad_inertia=[1e-4, 1e-4, 5e-4, 0, 0, 0]),
     r"arm\.links\[0\]\.cad_inertia = .* breaks the triangle inequality"),
    ("rotor outside the frame", lambda p: p["base"]["components"][3].update(pos=[1.5, -1.5, 0.03]),
     r"rotors\.motor_components\[0\] = 'motor1' sits at \[1\.5, -1\.5, 0\.03\] m, outside the frame"),
    ("rotor on no component", lambda p: p["rotors"].update(motor_components=["motor1", "motor2", "motor3", "nope"]),
     r"rotors\.motor_components\[3\] = 'nope' is not a base component"),
    ("six rotors", lambda p: p["rotors"].update(motor_components=["motor1"] * 6, spin=[1, -1] * 3),
     r"rotors\.motor_components = .* has 6 rotors; this version flies 4-rotor layouts"),
    ("spin not +-1", lambda p: p["rotors"].update(spin=[1, 1, -1, 0]), r"rotors\.spin\[3\] = 0 must be \+1 or -1"),
    ("one gain per joint", lambda p: p["arm_pid"].update(kp=[1.0, 2.0]),
     r"arm_pid\.kp = \[1\.0, 2\.0\] must have 6 entries \(one per arm joint\)"),
    ("thrust limits", lambda p: p["rotors"].update(thrust_min_N=50.0),
     r"rotors\.thrust_min_N = 50\.0 must be below rotors\.thrust_max_N = 41\.3"),
    ("joint range", lambda p: p["arm"]["links"][1].update(range=[1.0, -1.0]),
     r"arm\.links\[1\]\.range = \[1\.0, -1\.0\] must be \[low, high\] with low < high"),
    ("a string for a number", lambda p: p["scene"].update(gravity_mps2="9.81"),
     r"scene\.gravity_mps2 = '9\.81' must be a number"),
    ("not finite", lambda p: p["rotors"].update(motor_time_constant_s=float("nan")),
     r"rotors\.motor_time_constant_s = nan must be finite"),
]


@pytest.mark.parametrize("what, mutate, words", BAD, ids=[b[0] for b in BAD])
def test_each_validation_rule_names_the_key_and_its_value(what, mutate, words, tmp_path):
    path = _write(tmp_path, _broken(mutate))
    with pytest.raises(ConfigError, match=words) as err:
        mb.load_parameters(str(path))
    assert "\n" not in str(err.value) and str(path) in str(err.value)


def test_a_missing_file_and_bad_toml_are_one_line(tmp_path):
    with pytest.raises(ConfigError, match=r"vehicle='.*nowhere\.toml': no such file"):
        mb.load_parameters(str(tmp_path / "nowhere.toml"))
    bad = tmp_path / "bad.toml"
    bad.write_text("[rotors\nspin = 1\n")
    with pytest.raises(ConfigError, match=r"bad\.toml' is not valid TOML"):
        mb.load_parameters(str(bad))


@pytest.mark.parametrize("verb", [["check-params", "--checks", "theorems"], ["run", "setpoint", "--controller", "pregme", "--duration", "0.1"]])
def test_the_command_line_gives_one_line_and_exit_2_for_a_bad_vehicle_file(verb, tmp_path, capsys):
    from pregme.cli import main

    path = _write(tmp_path, _broken(lambda p: p["arm"]["links"][2].pop("mass")))
    assert main([*verb, "--vehicle", str(path)]) == 2
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "arm.links[2].mass is missing" in lines[0], lines


def test_every_key_is_documented_with_its_unit_and_range():
    text = DOCS.read_text()
    for key, kind, unit, rng, _ in vehicle_file.schema_rows():
        row = re.search(r"^\| `" + re.escape(key) + r"` \|([^\n]*)$", text, re.M)
        assert row, f"docs/vehicles.md lacks the key {key}"
        cells = [c.strip() for c in row.group(1).split("|")]
        assert cells[:3] == [kind, unit, rng], (key, cells[:3], (kind, unit, rng))

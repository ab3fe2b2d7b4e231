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


# ---- An arm from URDF or MJCF (pregme.sim.arm_import) ----------------------------------------

def _arm_as_urdf(arm: dict) -> str:
    """The paper's arm table written as URDF (our own writer: links, revolute joints, inertials)."""
    def inertial(t):
        ixx, iyy, izz, ixy, ixz, iyz = (v * t["mass"] / t["cad_mass"] for v in t["cad_inertia"])
        x, y, z = t["com"]
        return (f'<inertial><origin xyz="{x!r} {y!r} {z!r}"/><mass value="{t["mass"]!r}"/>'
                f'<inertia ixx="{ixx!r}" iyy="{iyy!r}" izz="{izz!r}" ixy="{ixy!r}" ixz="{ixz!r}" iyz="{iyz!r}"/>'
                "</inertial>")

    def capsule(t):
        return (f'<collision><geometry><cylinder radius="{t["capsule_radius"]!r}" length="0.01"/></geometry>'
                "</collision>")

    out = ['<robot name="ti5">', f'<link name="base_link">{inertial(arm["base_link"])}{capsule(arm["base_link"])}</link>']
    parent = "base_link"
    for link in arm["links"]:
        out.append(f'<link name="{link["name"]}">{inertial(link)}{capsule(link)}</link>')
        (x, y, z), (r, p, w), (lo, hi) = link["pos"], link["rpy"], link["range"]
        out.append(f'<joint name="{link["joint"]}" type="revolute"><parent link="{parent}"/>'
                   f'<child link="{link["name"]}"/><origin xyz="{x!r} {y!r} {z!r}" rpy="{r!r} {p!r} {w!r}"/>'
                   f'<axis xyz="0 0 1"/><limit lower="{lo!r}" upper="{hi!r}" effort="10" velocity="5"/></joint>')
        parent = link["name"]
    return "\n".join(out + ["</robot>"])


def _vehicle_with_arm_file(tmp_path, arm_key: str, arm_file: str, arm_text: str) -> Path:
    params = _shipped("paper")
    params["arm"] = {arm_key: arm_file, "drive": params["arm"]["drive"]}
    (tmp_path / arm_file).write_text(arm_text)
    return _write(tmp_path, params, "urdf_vehicle.toml")


def test_an_arm_from_urdf_gives_the_controllers_the_same_vehicle_as_the_table(tmp_path):
    from pregme.sim.plant import Plant

    path = _vehicle_with_arm_file(tmp_path, "urdf", "ti5.urdf", _arm_as_urdf(_shipped("paper")["arm"]))
    a, b = Plant(vehicle="paper"), Plant(vehicle=str(path))
    assert b.vehicle_info.mass_total_kg == pytest.approx(a.vehicle_info.mass_total_kg, rel=1e-12)
    np.testing.assert_allclose(b.vehicle_info.inertia_base_B, a.vehicle_info.inertia_base_B, rtol=1e-12)
    for la, lb in zip(a.vehicle_info.arm.links, b.vehicle_info.arm.links):
        assert la.joint == lb.joint
        np.testing.assert_allclose(lb.origin_pos, la.origin_pos, atol=1e-12)
        np.testing.assert_allclose(lb.axis, la.axis, atol=1e-12)
        assert lb.mass_kg == pytest.approx(la.mass_kg, rel=1e-12)
        np.testing.assert_allclose(lb.com, la.com, atol=1e-12)
    # The same multibody: equal body masses and inertias in MuJoCo's compiled model.
    np.testing.assert_allclose(b.model.body_mass, a.model.body_mass, rtol=1e-12)
    np.testing.assert_allclose(np.sort(b.model.body_inertia, axis=1), np.sort(a.model.body_inertia, axis=1),
                               rtol=1e-9, atol=1e-15)


_INERTIAL = '<inertial><mass value="1"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>'
ARM_BAD = [
    ("no such file", None, r"arm file '.*missing\.urdf': no such file"),
    ("a branch", '<robot name="b"><link name="base"/><link name="a">' + _INERTIAL + '</link><link name="c">'
     + _INERTIAL + '</link>'
     '<joint name="ja" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>'
     '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
     '<joint name="jc" type="revolute"><parent link="base"/><child link="c"/><axis xyz="0 0 1"/>'
     '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>', r"arm body 'base' has 2 children"),
    ("a prismatic joint", '<robot name="p"><link name="base"/><link name="a"><inertial><mass value="1"/>'
     '<inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial></link>'
     '<joint name="ja" type="prismatic"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/>'
     '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>', r"arm joint 'ja' is not revolute"),
]


@pytest.mark.parametrize("what, urdf, words", ARM_BAD, ids=[b[0] for b in ARM_BAD])
def test_an_arm_file_that_is_not_a_chain_of_revolute_joints_is_refused_in_one_line(what, urdf, words, tmp_path):
    if urdf is None:
        params = _shipped("paper")
        params["arm"] = {"urdf": "missing.urdf", "drive": params["arm"]["drive"]}
        path = _write(tmp_path, params)
    else:
        path = _vehicle_with_arm_file(tmp_path, "urdf", "arm.urdf", urdf)
    with pytest.raises(ConfigError, match=words) as err:
        mb.load_parameters(str(path))
    assert "\n" not in str(err.value)


def test_an_arm_given_twice_is_refused(tmp_path):
    params = _shipped("paper")
    params["arm"]["urdf"] = "ti5.urdf"
    (tmp_path / "ti5.urdf").write_text(_arm_as_urdf(_shipped("paper")["arm"]))
    with pytest.raises(ConfigError, match=r"give the arm either as arm\.urdf or arm\.mjcf, or as arm\.base_link"):
        mb.load_parameters(str(_write(tmp_path, params)))


def test_an_arm_from_mjcf_equals_the_same_arm_from_urdf(tmp_path):
    import mujoco

    from pregme.sim.arm_import import import_arm

    urdf = tmp_path / "ti5.urdf"
    urdf.write_text(_arm_as_urdf(_shipped("paper")["arm"]))
    spec = mujoco.MjSpec.from_file(str(urdf))
    spec.compiler.fusestatic = False
    spec.compile()
    mjcf = tmp_path / "ti5.xml"
    mjcf.write_text(spec.to_xml())  # MuJoCo's own MJCF of the same arm
    a, b = import_arm(urdf), import_arm(mjcf)
    assert [l["joint"] for l in a["links"]] == [l["joint"] for l in b["links"]]
    for ta, tb in zip([a["base_link"], *a["links"]], [b["base_link"], *b["links"]]):
        for key in ("mass", "com", "cad_inertia", "pos", "capsule_to"):
            if key in ta:
                # to_xml prints about 7 significant digits: the two agree to that, not to the bit
                np.testing.assert_allclose(tb[key], ta[key], rtol=1e-5, atol=1e-9, err_msg=key)

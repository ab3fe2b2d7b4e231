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
    ("five rotors", lambda p: p["rotors"].update(motor_components=["motor1", "motor2", "motor3", "motor4", "hub"],
                                                 spin=[1, 1, -1, -1, 1]),
     r"rotors\.motor_components = .* has 5 rotors; valid: 4, 6, 8"),
    ("three rotors on one component", lambda p: p["rotors"].update(
        motor_components=["motor1", "motor1", "motor1", "motor2", "motor3", "motor4"], spin=[1, -1, 1, 1, -1, -1]),
     r"names 'motor1' 3 times; a component carries one rotor, or two \(a coaxial pair\)"),
    ("a coaxial pair spinning the same way", lambda p: p["rotors"].update(
        motor_components=["motor1", "motor1", "motor2", "motor2", "motor3", "motor3", "motor4", "motor4"],
        spin=[1, 1, 1, -1, -1, 1, -1, 1]),
     r"rotors\.spin\[1\] = 1 must be opposite to rotors\.spin\[0\] \(rotors 1 and 2 are a coaxial pair"),
    ("tilt per rotor", lambda p: p["rotors"].update(tilt_rad=[0.1, -0.1]),
     r"rotors\.tilt_rad = \[0\.1, -0\.1\] must have 4 entries \(one per rotor\)"),
    ("tilt out of range", lambda p: p["rotors"].update(tilt_rad=[0.0, 0.0, 2.0, 0.0]),
     r"rotors\.tilt_rad\[2\] = 2\.0 is out of range; valid: \(-1\.5708, 1\.5708\) rad"),
    ("a per-rotor list of the wrong length", lambda p: p["rotors"].update(thrust_max_N=[41.3, 41.3, 41.3]),
     r"rotors\.thrust_max_N = .* must have 4 entries \(one per rotor, or one number for all\)"),
    ("a per-rotor entry out of range", lambda p: p["rotors"].update(motor_time_constant_s=[0.05, 0.05, 0.0, 0.05]),
     r"rotors\.motor_time_constant_s\[2\] = 0\.0 is out of range; valid: \(0, 1\] s"),
    ("per-rotor thrust limits", lambda p: p["rotors"].update(thrust_min_N=[0.0, 0.0, 0.0, 45.0]),
     r"rotors\.thrust_min_N\[3\] = 45\.0 must be below rotors\.thrust_max_N = 41\.3"),
    ("no independent yaw", lambda p: p["rotors"].update(spin=[1, 1, 1, 1]),
     r"cannot make roll, pitch, yaw and thrust independently: yaw torque - 0\.025 thrust is zero"),
    ("too weak to lift", lambda p: p["rotors"].update(thrust_max_N=15.0),
     r"rotors\.thrust_max_N = 15\.0 lifts 60\.0 N with every rotor at its maximum; the vehicle weighs 77\.8 N"),
    ("centre of mass outside the rotors", lambda p: (p["rotors"].update(thrust_max_N=200.0),
                                                    p["base"]["components"][1].update(mass=20.0, pos=[0.6, 0, 0.065])),
     r"cannot hover: no rotor thrusts within their limits give zero torque and the weight"),
    ("too many joints", lambda p: p["arm"]["links"].extend(
        [dict(p["arm"]["links"][-1], name=f"x{i}", joint=f"jx{i}") for i in range(3)]),
     r"arm\.links = .* has 9 joints; valid: 1 to 8 \(no \[arm\] at all for none\)"),
    ("a servo gain without an arm", lambda p: (p.pop("arm"), p.pop("gripper"), p["base"].pop("arm_mount_pos"),
                                               p["base"].pop("arm_mount_rpy")),
     r"arm_pid = '\{\.\.\.\}' is given without an \[arm\]"),
    ("an arm without servo gains", lambda p: p.pop("arm_pid"),
     r"arm_pid is missing \(a vehicle with an arm needs it"),
    ("an arm without a mount", lambda p: p["base"].pop("arm_mount_rpy"),
     r"base\.arm_mount_rpy is missing \(a vehicle with an arm needs it"),
    ("a grasp site twice", lambda p: p["arm"].update(grasp_site_pos=[0.0, 0.0, 0.1]),
     r"arm\.grasp_site_pos = \[0\.0, 0\.0, 0\.1\] is given beside a \[gripper\] block"),
    ("a grasp site name without an arm file", lambda p: p["arm"].update(grasp_site="tool"),
     r"arm\.grasp_site = 'tool' names a site of an arm file"),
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


@pytest.mark.parametrize("verb", [["check-params", "--checks", "theorems"], ["run", "setpoint", "--controller", "pregme", "--duration", "0.1"],
                                  ["tune"], ["mismatch"], ["faults"]])
def test_the_command_line_gives_one_line_and_exit_2_for_a_bad_vehicle_file(verb, tmp_path, capsys):
    from pregme.cli import main

    path = _write(tmp_path, _broken(lambda p: p["arm"]["links"][2].pop("mass")))
    out = ["--out", str(tmp_path / "out")] if verb[0] in ("tune", "mismatch", "faults") else []
    assert main([*verb, *out, "--vehicle", str(path)]) == 2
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


# ---- Layouts and arms the contract allows (N = 4, 6, 8; coaxial; tilted; k = 0..8) -----------

def _layout(n_arms: int, *, coax: bool = False, tilt: float | None = None, radius: float = 0.45) -> dict:
    """The paper vehicle with its base rebuilt as a hub and ``n_arms`` booms with a motor each
    (PX4-like alternating spins; ``coax``: two rotors per motor, opposite spins)."""
    import math

    p = _shipped("paper")
    comps = [c for c in p["base"]["components"] if not c["name"].startswith(("motor", "boom"))]
    motors, spin = [], []
    for i in range(n_arms):
        a = math.pi / n_arms + 2 * math.pi * i / n_arms
        c, s = math.cos(a), math.sin(a)
        comps.append({"name": f"m{i}", "mass": 0.28, "size": [0.07, 0.07, 0.06], "pos": [radius * c, radius * s, 0.03]})
        comps.append({"name": f"b{i}", "mass": 0.09, "size": [radius, 0.03, 0.03],
                      "pos": [radius / 2 * c, radius / 2 * s, 0.0], "yaw": a})
        motors += [f"m{i}", f"m{i}"] if coax else [f"m{i}"]
        spin += [1, -1] if coax else [1 if i % 2 == 0 else -1]
    p["base"]["components"] = comps
    p["rotors"].update(motor_components=motors, spin=spin)
    if tilt is not None:
        p["rotors"]["tilt_rad"] = [tilt * (1 if i % 2 == 0 else -1) for i in range(len(motors))]
    return p


def _no_arm(p: dict) -> dict:
    for key in ("arm", "arm_pid", "gripper"):
        p.pop(key)
    p["base"].pop("arm_mount_pos"), p["base"].pop("arm_mount_rpy")
    return p


LAYOUTS = {
    "quad-x without an arm": lambda: _no_arm(_shipped("paper")),
    "hexa": lambda: _layout(6),
    "tilted hexa": lambda: _layout(6, tilt=0.35),
    "octo": lambda: _layout(8),
    "coaxial octo (X8)": lambda: _layout(4, coax=True),
    "per-rotor numbers": lambda: _shipped("paper") | {"rotors": dict(
        _shipped("paper")["rotors"], thrust_max_N=[41.3, 40.0, 41.3, 42.0], motor_time_constant_s=[0.05, 0.05, 0.06, 0.05])},
    "a 3-joint arm": lambda: _shipped("paper") | {
        "arm": dict(_shipped("paper")["arm"], links=_shipped("paper")["arm"]["links"][:3],
                    drive={k: v[:3] for k, v in _shipped("paper")["arm"]["drive"].items()}),
        "arm_pid": {k: v[:3] for k, v in _shipped("paper")["arm_pid"].items()}},
}


@pytest.mark.parametrize("name", LAYOUTS)
def test_the_layouts_and_arms_of_the_contract_pass_the_checks(name):
    vehicle_file.validate(LAYOUTS[name](), where=name)


def test_the_checks_wrench_matrix_is_the_controllers_on_a_tilted_hexa():
    # vehicle_file's own wrench matrix (for the allocation checks) against pregme.vehicle's formula
    # with the same rotor positions and axes, and the tilt's sideways thrust cancelling at hover.
    from pregme.vehicle import VehicleInfo, rotor_wrench_matrix

    p = _layout(6, tilt=0.35)
    r, a = vehicle_file.rotor_geometry_B(p)
    np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1.0, rtol=1e-12)
    np.testing.assert_allclose(a[:, 2], -np.cos(0.35), rtol=1e-12)          # FRD: thrust up is -z
    np.testing.assert_allclose(np.einsum("ij,ij->i", a[:, :2], r[:, :2]), 0.0, atol=1e-12)  # tilt about the radial line
    info = VehicleInfo(mass_total_kg=1.0, mass_base_kg=1.0, inertia_base_B=np.eye(3), rotor_pos_B=r,
                       rotor_spin=np.array(p["rotors"]["spin"]), yaw_moment_coeff_m=0.025, thrust_min_N=0.0,
                       thrust_max_N=41.3, motor_time_constant_s=0.05, rotor_axis_B=a)
    np.testing.assert_allclose(vehicle_file.wrench_matrix_B(p), rotor_wrench_matrix(info), atol=1e-15)
    assert abs((a.T @ np.ones(6))[0]) < 1e-12 and abs((a.T @ np.ones(6))[1]) < 1e-12


def test_check_params_reads_a_tune_result_and_refuses_a_file_that_is_not_one(tmp_path, capsys):
    # pregme tune writes <controller>-<row>.json; check-params --config takes it as the tuned options.
    import json

    from pregme.cli import main
    from pregme.control.certify import certify
    from pregme.controllers.registry import make_controller
    from pregme.sim.plant import Plant

    shipped = resources.files("pregme.experiments").joinpath("presets/tuned/pregme.json").read_text()
    result = tmp_path / "pregme-robust.json"
    result.write_text(shipped)
    code = main(["check-params", "--config", str(result), "--checks", "theorems"])
    out = capsys.readouterr().out
    info = Plant(vehicle="paper").vehicle_info
    cfg = make_controller("pregme", info, **json.loads(shipped)["controller_options"]).config
    assert code == (0 if certify(cfg, info, checks=("theorems",)).ok else 1)
    assert "config 'pregme (pregme-robust)'" in out
    bad = tmp_path / "bad.json"
    bad.write_text('{"controller": "pregme"}')
    assert main(["check-params", "--config", str(bad)]) == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1 and "is not a pregme tune result" in err[0]


def test_pregme_vehicle_of_a_plain_multirotor_says_it_has_no_arm(tmp_path, capsys):
    from pregme.cli import main

    path = _write(tmp_path, _no_arm(_shipped("paper")), "plain.toml")
    assert main(["vehicle", str(path), "--png", str(tmp_path / "plain.png"), "--samples", "0"]) == 0
    out = capsys.readouterr().out
    assert "  arm               none" in out and "thrust-to-weight 3.12" in out and "rotor clearance" not in out

"""The shipped model: its numbers are the paper's, the MJCF files match the parameter table."""

import xml.etree.ElementTree as ET
from importlib import resources

import numpy as np
import pytest

from pregme.errors import ConfigError
from pregme.sim import model_builder as mb
from pregme.sim.plant import Plant


def _numbers_or_text(value: str):
    try:
        return np.array([float(x) for x in value.split()])
    except ValueError:
        return value


def _assert_same_mjcf(shipped: str, generated: str, name: str) -> None:
    """Same elements, attributes and text; numbers equal to 1e-12 relative (derived numbers such as
    inertias are sums whose last bit depends on numpy's summation order, which changes between releases)."""
    a, b = ET.fromstring(shipped), ET.fromstring(generated)
    ea, eb = list(a.iter()), list(b.iter())
    assert [e.tag for e in ea] == [e.tag for e in eb], f"{name} is stale: run python -m pregme.sim.model_builder"
    for x, y in zip(ea, eb):
        assert x.attrib.keys() == y.attrib.keys(), f"{name} <{x.tag}> attributes differ: stale"
        for k, va in x.attrib.items():
            na, nb = _numbers_or_text(va), _numbers_or_text(y.attrib[k])
            if isinstance(na, str) or isinstance(nb, str):
                assert na == nb, f"{name} <{x.tag} {k}>: {va!r} vs {y.attrib[k]!r}: stale"
            else:
                assert na.shape == nb.shape and np.allclose(na, nb, rtol=1e-12, atol=1e-15), (
                    f"{name} <{x.tag} {k}>: {va!r} vs {y.attrib[k]!r}: stale")


def test_shipped_mjcf_files_are_generated_from_the_parameter_table(tmp_path):
    written = mb.write_model_files(tmp_path)
    shipped = resources.files("pregme.models")
    for path in written:
        _assert_same_mjcf(shipped.joinpath(path.name).read_text(), path.read_text(), path.name)


def test_the_mjcf_comparison_catches_a_changed_number(tmp_path):
    path = mb.write_model_files(tmp_path)[0]
    text = path.read_text()
    changed = text.replace('mass="5.4"', 'mass="5.41"', 1)
    assert changed != text
    with pytest.raises(AssertionError, match="stale"):
        _assert_same_mjcf(text, changed, path.name)


def test_vehicle_numbers_match_the_paper_and_the_reference():
    info = Plant().vehicle_info
    assert info.mass_base_kg == pytest.approx(5.40, abs=1e-12)
    arm_and_gripper = info.mass_total_kg - info.mass_base_kg
    assert arm_and_gripper == pytest.approx(2.323 + 0.206, abs=1e-12)
    # Wheelbase: motor-to-motor diagonal 0.90 m (rotors 1 and 2 are diagonal, as are 3 and 4).
    r = info.rotor_pos_B
    assert np.linalg.norm(r[0, :2] - r[1, :2]) == pytest.approx(0.90, abs=1e-4)
    assert np.linalg.norm(r[2, :2] - r[3, :2]) == pytest.approx(0.90, abs=1e-4)
    # PX4 quad-X: 1 front-right, 2 rear-left, 3 front-left, 4 rear-right (FRD: y right).
    assert np.all(np.sign(r[:, :2]) == [[1, 1], [-1, -1], [1, -1], [-1, 1]])
    np.testing.assert_array_equal(info.rotor_spin, [1, 1, -1, -1])
    np.testing.assert_allclose(np.diag(info.inertia_base_B), [0.19, 0.18, 0.29], rtol=0.06)
    assert info.thrust_max_N * 4 / (info.mass_total_kg * 9.81) == pytest.approx(2.1, abs=0.05)
    assert info.motor_time_constant_s == 0.05
    assert info.arm_joint_names == ("j1", "j2", "j3", "j4", "j5", "j6")


def test_arm_hangs_below_the_base_and_its_workspace_radius_is_the_papers():
    plant = Plant()
    tr = plant.truth()
    assert tr.ee_pos_rel_B[2] > 0.5  # FRD: the end effector is 0.5+ m below the base's CoM
    # Reach from J2's origin to the wrist centre (J5's origin) with the arm straight: 0.402 m (R: 0.40 m).
    m, d = plant.model, plant.data
    import mujoco

    mujoco.mj_kinematics(m, d)
    reach = np.linalg.norm(d.xpos[m.body("link_e").id] - d.xpos[m.body("link_b").id])
    assert reach == pytest.approx(0.40, abs=0.005)


def test_base_body_frame_is_at_its_centre_of_mass():
    plant = Plant()
    assert np.allclose(plant.model.body_ipos[plant.model.body("base").id], 0.0, atol=1e-15)


@pytest.mark.parametrize("kwargs,name", [({"scene": "moon"}, "scene"), ({"payload": "cake"}, "payload"),
                                         ({"vehicle": "x"}, "vehicle"), ({"physics_dt": 0.1}, "physics_dt")])
def test_bad_plant_arguments_name_the_parameter(kwargs, name):
    with pytest.raises(ConfigError, match=name):
        Plant(**kwargs)


def test_reset_pose_is_reported_back_in_ned_and_yaw_turns_the_nose_east():
    plant = Plant()
    plant.reset(p_W=[1.0, 2.0, -3.0], yaw=0.5)
    d = plant.data
    np.testing.assert_allclose(d.qpos[0:3], [1.0, -2.0, 3.0])  # MuJoCo: y left, z up
    # The base's forward axis in MuJoCo's world: north component cos, west component -sin.
    import mujoco

    mujoco.mj_kinematics(plant.model, d)
    fwd = d.xmat[plant.model.body("base").id].reshape(3, 3)[:, 0]
    np.testing.assert_allclose(fwd, [np.cos(0.5), -np.sin(0.5), 0.0], atol=1e-12)
    plant.step()
    tr = plant.truth()
    np.testing.assert_allclose(tr.p_W, [1.0, 2.0, -3.0], atol=1e-5)
    np.testing.assert_allclose(tr.q_WB, [np.cos(0.25), 0.0, 0.0, np.sin(0.25)], atol=1e-5)
    # The arm hangs down: the end effector is below the base (NED z larger).
    assert tr.ee_pos_rel_B[2] > 0.7


def test_rpy_is_urdf_fixed_axis_roll_then_pitch_then_yaw():
    import mujoco

    rng = np.random.default_rng(4)
    for rpy in rng.uniform(-np.pi, np.pi, size=(5, 3)):
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, mb.rpy_to_quat(rpy))
        r, p, y = rpy
        Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
        Ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
        Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
        np.testing.assert_allclose(R.reshape(3, 3), Rz @ Ry @ Rx, atol=1e-12)


def test_box_build_up_matches_the_analytic_inertia():
    # One box: m/12 (b² + c²) etc. Two equal boxes 2d apart along x: + 2 m d² about y and z.
    box = {"mass": 2.0, "size": [0.3, 0.2, 0.1], "pos": [0.0, 0.0, 0.0], "yaw": 0.0}
    one = mb.box_components_mass_properties([box])
    np.testing.assert_allclose(np.diag(one.inertia), 2.0 / 12 * np.array([0.05, 0.10, 0.13]), rtol=1e-12)
    d = 0.4
    pair = mb.box_components_mass_properties([dict(box, pos=[d, 0.0, 0.5]), dict(box, pos=[-d, 0.0, 0.5])])
    np.testing.assert_allclose(pair.com, [0.0, 0.0, 0.5], atol=1e-15)
    np.testing.assert_allclose(np.diag(pair.inertia), 2 * np.diag(one.inertia) + 2 * 2.0 * d * d * np.array([0, 1, 1]),
                               rtol=1e-12)
    # A quarter-turn yaw swaps the x and y moments.
    turned = mb.box_components_mass_properties([dict(box, yaw=np.pi / 2)])
    np.testing.assert_allclose(np.diag(turned.inertia), np.diag(one.inertia)[[1, 0, 2]], rtol=1e-12)
    # And MuJoCo agrees with the base's build-up.
    plant = Plant()
    m = plant.model
    props = mb.base_mass_properties(plant.params)
    np.testing.assert_allclose(np.sort(m.body_inertia[m.body("base").id]), np.sort(np.linalg.eigvalsh(props.inertia)),
                               rtol=1e-9)

"""N rotors and k arm joints through the simulator: hexa (upright and tilted) and octo models built
from tables written here, 3- and 0-joint arms; the model's rotor wrench against the controllers'
wrench matrix and the vehicle file's geometry, hover and free-fall equilibria, the rule for rotors
that differ, faults and a wrong thrust shape in one line, both runners flying the same trial (and
the example vehicles' files), the ULog and PX4 parameters of N rotors, the rigid-body plant
against MuJoCo's."""

import copy
import math
import sys

import mujoco

import numpy as np
import pytest

from pregme.controllers.base import Command
from pregme.errors import ConfigError
from pregme.sim import model_builder as mb
from pregme.sim import vehicle_file
from pregme.sim.plant import Plant
from pregme.vehicle import rotor_wrench_matrix

from hover_controller import quat_to_rot

_PAPER = mb.load_parameters("paper")
_FLIP = np.array([1.0, -1.0, -1.0])  # FLU <-> FRD


def _table(n_rotors: int, n_joints: int, tilt: float = 0.0, *, coeffs_per_rotor: bool = False) -> dict:
    """A multirotor of ``n_rotors`` on a ring (radius 0.3 m, rotor 1 at 30 deg for a hexa, alternating
    spins, tilts ``+tilt, -tilt, ...``) carrying the paper's arm cut to its first ``n_joints`` links."""
    p = copy.deepcopy(_PAPER)
    comps = [{"name": "hub", "mass": 1.2, "size": [0.2, 0.2, 0.05], "pos": [0.0, 0.0, 0.0]},
             {"name": "battery", "mass": 0.6, "size": [0.15, 0.08, 0.05], "pos": [0.0, 0.0, 0.05]}]
    motors = []
    for i in range(n_rotors):
        a = math.pi / n_rotors + 2.0 * math.pi * i / n_rotors
        c, s = math.cos(a), math.sin(a)
        comps.append({"name": f"m{i}", "mass": 0.1, "size": [0.05, 0.05, 0.04], "pos": [0.3 * c, 0.3 * s, 0.03]})
        comps.append({"name": f"boom{i}", "mass": 0.04, "size": [0.25, 0.02, 0.02], "pos": [0.17 * c, 0.17 * s, 0.0],
                      "yaw": a})
        motors.append(f"m{i}")
    p["base"]["components"] = comps
    spin = [1 if i % 2 == 0 else -1 for i in range(n_rotors)]
    rot = {"motor_components": motors, "spin": spin, "thrust_site_height": 0.03, "propeller_radius_m": 0.12,
           "thrust_max_N": 25.0, "thrust_min_N": 0.0, "yaw_moment_coeff_m": 0.02, "motor_time_constant_s": 0.03}
    if coeffs_per_rotor:  # rotors that differ: the plant flies each, the controllers get the contract's rule
        rot["thrust_max_N"] = [25.0 + i for i in range(n_rotors)]
        rot["thrust_min_N"] = [0.1 * i for i in range(n_rotors)]
        rot["yaw_moment_coeff_m"] = [0.02 + 0.001 * i for i in range(n_rotors)]
        rot["motor_time_constant_s"] = [0.03 + 0.002 * i for i in range(n_rotors)]
    if tilt:
        rot["tilt_rad"] = [tilt if i % 2 == 0 else -tilt for i in range(n_rotors)]
    p["rotors"] = rot
    if n_joints == 0:
        for key in ("arm", "arm_pid", "gripper", "payloads", "cart"):
            p.pop(key)
        del p["base"]["arm_mount_pos"], p["base"]["arm_mount_rpy"]
    else:
        p["arm"]["links"] = p["arm"]["links"][:n_joints]
        for table in (p["arm"]["drive"], p["arm_pid"]):
            for key in table:
                table[key] = table[key][:n_joints]
    return p


TABLES = {
    "hexa3": lambda: _table(6, 3),
    "hexa0": lambda: _table(6, 0),
    "hexa-tilt0": lambda: _table(6, 0, tilt=0.2),
    "hexa-tilt3": lambda: _table(6, 3, tilt=0.2),
    "octo0": lambda: _table(8, 0),
    "octo-mixed3": lambda: _table(8, 3, coeffs_per_rotor=True),
    "quad3": lambda: dict(_table(4, 3), rotors=dict(_PAPER["rotors"]), base=copy.deepcopy(_PAPER["base"])),
    "quad0": lambda: dict(_table(4, 0), rotors=dict(_PAPER["rotors"]),
                          base={"components": copy.deepcopy(_PAPER["base"]["components"])}),
    "quad-tilt0": lambda: dict(_table(4, 0), rotors=dict(_PAPER["rotors"], tilt_rad=[0.1, 0.1, -0.1, -0.1]),
                               base={"components": copy.deepcopy(_PAPER["base"]["components"])}),
}


@pytest.fixture(autouse=True)
def layouts(monkeypatch):
    """The tables above as vehicle names (the plant and the runner load vehicles by name)."""
    load = mb.load_parameters

    def load_parameters(vehicle="paper"):
        from pregme.sim.model_error import split_model_error

        name = vehicle.split(":")[0]
        if name not in TABLES:
            return load(vehicle)
        params = TABLES[name]()
        split_model_error(vehicle)[1].apply(params)  # model-error suffixes, as load_parameters does
        return params

    monkeypatch.setattr(mb, "load_parameters", load_parameters)


def _model_wrench_frd(plant: Plant, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo's own force and torque on the base (FRD, about its centre of mass) of rotor thrusts f:
    the thrust actuators' generalised force on the free joint, with the lag at rest (act = ctrl = f)."""
    m, d = plant.model, plant.data
    d.ctrl[plant._rotor_act] = f
    d.act[m.actuator_actadr[plant._rotor_act]] = f
    d.ctrl[plant._joint_act] = d.qpos[plant._qadr]
    mujoco.mj_forward(m, d)
    act = d.qfrc_actuator  # the free joint's share is the rotors' (the arm's actuators move only its joints)
    R = d.xmat[plant._base].reshape(3, 3)
    force_frd = (R.T @ act[0:3]) * _FLIP  # the free joint's translational dofs: world frame
    torque_frd = act[3:6] * _FLIP         # its rotational dofs: body frame, about the body origin (its CoM)
    return force_frd, torque_frd


@pytest.mark.parametrize("name", ["hexa0", "hexa-tilt3", "octo-mixed3", "quad-tilt0"])
def test_the_models_rotor_wrench_is_the_wrench_matrix(name):
    plant = Plant(vehicle=name)
    v = plant.vehicle_info
    assert v.n_rotors == plant.n_rotors == len(TABLES[name]()["rotors"]["motor_components"])
    rng = np.random.default_rng(3)
    W = rotor_wrench_matrix(v)
    for _ in range(3):
        f = rng.uniform(1.0, 20.0, v.n_rotors)
        force, torque = _model_wrench_frd(plant, f)
        if "mixed" in name:  # per-rotor κ: the plant's own torque map (VehicleInfo has their mean)
            np.testing.assert_allclose(torque, plant.rotor_torque_B(f), atol=1e-9)
            kappa = np.asarray(TABLES[name]()["rotors"]["yaw_moment_coeff_m"])
            W = W.copy()
            W[2] = v.rotor_spin * kappa
        np.testing.assert_allclose(torque, W[:3] @ f, atol=1e-9)
        np.testing.assert_allclose(-force[2], W[3] @ f, atol=1e-9)
        axes = np.tile([0.0, 0.0, -1.0], (v.n_rotors, 1)) if v.rotor_axis_B is None else v.rotor_axis_B
        np.testing.assert_allclose(force, axes.T @ f, atol=1e-9)  # the tilted rotors' side force too
    # The geometry the vehicle file's checks compute from the table (an independent implementation).
    pos, axes = vehicle_file.rotor_geometry_B(TABLES[name]())
    np.testing.assert_allclose(v.rotor_pos_B, pos, atol=1e-12)
    if "tilt" in name:  # +z turned about the outward radial line by the table's tilt, right-handed
        np.testing.assert_allclose(v.rotor_axis_B, axes, atol=1e-12)
        t = TABLES[name]()["rotors"]["tilt_rad"][0]
        c = TABLES[name]()["base"]["components"]
        e = np.array(next(x["pos"] for x in c if x["name"] == TABLES[name]()["rotors"]["motor_components"][0])[:2])
        e = e / np.linalg.norm(e)  # FLU radial of rotor 1; its axis (sin t e_y, -sin t e_x, cos t) FLU, in FRD:
        np.testing.assert_allclose(v.rotor_axis_B[0], [math.sin(t) * e[1], math.sin(t) * e[0], -math.cos(t)],
                                   atol=1e-12)
    else:
        assert v.rotor_axis_B is None


def test_differing_rotors_reach_the_controllers_by_the_contracts_rule():
    rot = TABLES["octo-mixed3"]()["rotors"]
    v = Plant(vehicle="octo-mixed3").vehicle_info
    assert v.thrust_min_N == max(rot["thrust_min_N"]) and v.thrust_max_N == min(rot["thrust_max_N"])
    assert v.yaw_moment_coeff_m == pytest.approx(np.mean(rot["yaw_moment_coeff_m"]), abs=1e-15)
    assert v.motor_time_constant_s == pytest.approx(np.mean(rot["motor_time_constant_s"]), abs=1e-15)
    np.testing.assert_array_equal(v.rotor_spin, [1, -1] * 4)
    plant = Plant(vehicle="octo-mixed3")  # the plant clips each rotor to its own limits
    plant.set_rotor_commands(np.full(8, 100.0))
    np.testing.assert_array_equal(plant._thrust_cmd, rot["thrust_max_N"])
    slow = Plant(vehicle="octo-mixed3:motor-tau=2")  # model error on per-rotor lags: the plant's only
    np.testing.assert_allclose(slow._tau_motor, 2.0 * np.asarray(rot["motor_time_constant_s"]), rtol=1e-15)
    assert slow.vehicle_info.motor_time_constant_s == v.motor_time_constant_s
    with pytest.raises(ConfigError, match="payload=0.3 kg needs a grasp point"):
        Plant(vehicle="hexa0:payload=0.3")


@pytest.mark.parametrize("name", ["hexa0", "hexa-tilt0", "octo0"])
def test_hover_is_an_equilibrium_and_without_thrust_the_vehicle_falls_freely(name):
    plant = Plant(vehicle=name)
    v = plant.vehicle_info
    table = TABLES[name]()
    assert v.mass_total_kg == pytest.approx(sum(c["mass"] for c in table["base"]["components"]), abs=1e-12)
    plant.reset(p_W=[0.0, 0.0, -2.0])
    f = plant.truth().rotor_thrust_N
    tilt = np.asarray(table["rotors"].get("tilt_rad", 0.0))
    np.testing.assert_allclose(f * np.cos(tilt), v.mass_total_kg * 9.81 / v.n_rotors, rtol=1e-12)
    plant.set_rotor_commands(f)
    plant.step(20)
    tr = plant.truth()
    np.testing.assert_allclose(tr.a_W, 0.0, atol=1e-9)
    np.testing.assert_allclose(tr.omega_dot_B, 0.0, atol=1e-9)
    assert tr.thrust_N == pytest.approx(v.mass_total_kg * 9.81, rel=1e-12)
    np.testing.assert_allclose(tr.delta_v_W, 0.0, atol=1e-9)
    plant.reset(p_W=[0.0, 0.0, -2.0])
    plant._thrust[:] = 0.0  # motors off, no lag left: free fall
    plant.set_rotor_commands(np.zeros(v.n_rotors))
    plant.step(1)
    tr = plant.truth()
    np.testing.assert_allclose(tr.a_W, [0.0, 0.0, 9.81], atol=1e-12)
    np.testing.assert_allclose(tr.specific_force_B, 0.0, atol=1e-12)


def test_the_lab_plant_draws_per_rotor_effects_for_n_rotors():
    # (flown with them in both runners: test_both_runners_fly_n_rotors_and_k_joints_the_same)
    plant = Plant(vehicle="hexa3", effects="lab")
    plant.draw_trial(np.random.default_rng(0))
    assert plant._gain0.shape == (6,) and len(set(plant._gain0.tolist())) == 6  # each rotor its own
    assert plant.rotor_hz().shape == (6,)


def test_a_three_joint_arm():
    plant = Plant(vehicle="hexa3")
    v = plant.vehicle_info
    table = TABLES["hexa3"]()
    assert plant.joint_names == v.arm_joint_names == ("j1", "j2", "j3") and len(v.arm.links) == 3
    mass = (sum(c["mass"] for c in table["base"]["components"]) + table["arm"]["base_link"]["mass"]
            + sum(link["mass"] for link in table["arm"]["links"]) + sum(c["mass"] for c in table["gripper"]["components"]))
    assert v.mass_total_kg == pytest.approx(mass, abs=1e-12)
    plant.reset(p_W=[0.0, 0.0, -2.0], joint_pos=[0.1, -0.2, 0.3])
    plant.set_arm_reference([0.2, -0.1, 0.4], [0.0, 0.1, 0.0])
    plant.step(50)
    tr = plant.truth()
    assert tr.joint_pos.shape == tr.joint_vel.shape == tr.joint_ref.shape == (3,)
    assert tr.rotor_thrust_N.shape == (6,) and np.all(np.isfinite(tr.ee_vel_rel_B))
    with pytest.raises(ConfigError, match="must be 3 finite numbers"):
        plant.set_arm_reference(np.zeros(6))


def test_a_vehicle_without_an_arm():
    plant = Plant(vehicle="hexa0")
    v = plant.vehicle_info
    assert v.arm is None and v.arm_joint_names == () and plant.n_joints == 0 and not plant.has_arm
    plant.set_arm_reference(np.zeros(0))
    plant.step(5)
    tr = plant.truth()
    assert tr.joint_pos.shape == (0,) and np.all(np.isnan(tr.ee_vel_rel_B))
    with pytest.raises(ConfigError, match="needs a grasp point.*has no arm"):
        Plant(vehicle="hexa0", payload="shaker")
    with pytest.raises(ConfigError, match="has no arm"):
        plant.gripper_grasp_point_W()
    from pregme.sim.runner import run_trial

    r = run_trial("setpoint", _NRotorHover(v), seed=0, vehicle="hexa0", duration_s=0.5, runner="python")
    assert r.status.name == "OK" and r.series["joint_pos"].shape == (51, 0)  # the scenario's arm swing: no arm


class _NRotorHover:
    """The tests' geometric hover controller (tests/hover_controller.py) with an N-rotor allocation:
    the least-squares rotor thrusts of the wanted thrust and torque through rotor_wrench_matrix."""

    name = "test-hover-n"

    def __init__(self, vehicle, rate_hz=250.0, kp=6.0, kd=4.5, bw=15.0, wrong_shape=False):
        self.v, self.rate_hz, self.kp, self.kd = vehicle, rate_hz, kp, kd
        Id = np.diag(vehicle.inertia_base_B)
        self.K_R, self.K_w = Id * bw**2, Id * 2 * 0.8 * bw
        self.W = rotor_wrench_matrix(vehicle)
        self.W_pinv = np.linalg.pinv(self.W)
        self.wrong_shape = wrong_shape

    def reset(self, sensors, ref):
        pass

    def update(self, s, ref, dt):
        v, n = self.v, np.array([0.0, 0.0, 1.0])
        a_c = ref.a_W + self.kp * (ref.p_W - s.p_W) + self.kd * (ref.v_W - s.v_W)
        t_vec = v.mass_total_kg * (v.gravity_mps2 * n - a_c)
        T = float(np.linalg.norm(t_vec))
        b3 = t_vec / T
        b2 = np.cross(b3, [math.cos(ref.yaw), math.sin(ref.yaw), 0.0])
        b2 /= np.linalg.norm(b2)
        R_d = np.column_stack([np.cross(b2, b3), b2, b3])
        R = quat_to_rot(s.q_WB)
        E = 0.5 * (R_d.T @ R - R.T @ R_d)
        w = s.omega_B
        tau = -self.K_R * np.array([E[2, 1], E[0, 2], E[1, 0]]) - self.K_w * w
        f = np.clip(self.W_pinv @ np.concatenate([tau, [T / (-v.rotor_axis_B[:, 2].mean() if v.rotor_axis_B is not None else 1.0)]]),
                    v.thrust_min_N, v.thrust_max_N)
        if self.wrong_shape:
            f = f[:4]
        u = self.W @ f if not self.wrong_shape else np.zeros(4)
        return Command(rotor_thrust_N=f, thrust_N=float(u[3]), torque_B=u[:3])


def _holding(name="setpoint"):
    """A shipped scenario with the arm held still (where the arm's motion is not what is tested)."""
    import dataclasses

    from pregme.scenarios import ArmPhase, load_scenario

    return dataclasses.replace(load_scenario(name), arm=(ArmPhase(0.0, "hold"),))


def test_the_python_runner_flies_a_hexa_with_a_three_joint_arm():
    from pregme.sim.runner import run_trial

    plant = Plant(vehicle="hexa-tilt3")
    r = run_trial("setpoint", _NRotorHover(plant.vehicle_info), seed=0, vehicle="hexa-tilt3", duration_s=6.0,
                  runner="python")  # the arm swings (the profile derived for its 3 joints)
    assert r.status.name == "OK", r.message
    s = r.series
    assert s["rotor_thrust"].shape[1] == s["rotor_cmd"].shape[1] == 6
    assert s["joint_pos"].shape[1] == s["joint_ref"].shape[1] == 3
    assert np.ptp(s["joint_ref"], axis=0).max() > 0.1  # the arm does swing
    assert np.max(np.abs(s["err"][-50:])) < 0.3  # settled after the step at 2 s (no integral: the arm offsets it)
    with pytest.raises(ConfigError, match=r"shape \(4,\).*expected \(6,\)"):
        run_trial(_holding(), _NRotorHover(plant.vehicle_info, wrong_shape=True), seed=0, vehicle="hexa-tilt3",
                  duration_s=0.1, runner="python")


def test_faults_name_the_vehicles_rotors_and_joints():
    from pregme.scenarios.faults import make_fault
    from pregme.sim.runner import run_trial

    import dataclasses

    v = Plant(vehicle="hexa3").vehicle_info
    sc = _holding()
    for fault, match in ((make_fault("f", "motor_loss", 0.5, target=7), r"valid: a rotor number in \[1, 6\]"),
                         (make_fault("f", "joint_stuck", 0.5, target=3), r"valid: a joint index in \[0, 2\]")):
        with pytest.raises(ConfigError, match=match):
            run_trial(dataclasses.replace(sc, faults=(fault,)), _NRotorHover(v), seed=0, vehicle="hexa3",
                      duration_s=0.1, runner="python")
    with pytest.raises(ConfigError, match=r"rotor number .* in \[1, 8\]"):
        make_fault("f", "motor_loss", 0.5, target=9)


@pytest.mark.parametrize("name,controller,plant", [
    ("hexa3", "pregme", "ideal"), ("hexa-tilt3", "px4", "ideal"), ("octo-mixed3", "indi", "ideal"),
    ("hexa0", "pregme-flight", "ideal"), ("hexa-tilt3", "pregme", "lab"), ("octo0", "pregme", "lab"),
    ("quad3", "pregme", "ideal"), ("quad0", "px4", "ideal"), ("quad-tilt0", "pregme", "lab")])
def test_both_runners_fly_n_rotors_and_k_joints_the_same(name, controller, plant):
    """The compiled loop with N = 4, 6, 8 rotors (tilted, differing), k = 3 and 0 joints, the lab
    plant's per-rotor effects: the Python runner's flight, bit for bit (test_sim_compiled's rule)."""
    from pregme.sim import compiled

    from test_sim_compiled import _both, assert_same_trial

    if compiled._module()[0] is None:
        pytest.skip(compiled._module()[1])
    a, b = _both("circle", controller, seed=1, duration_s=0.3, vehicle=name, plant_profile=plant)
    assert a.status.name == "OK", a.message
    assert a.series["joint_pos"].shape[1] == (3 if name.endswith("3") else 0)
    assert_same_trial(a, b)


@pytest.mark.parametrize("name", ["hexa0", "octo-mixed3"])
def test_a_ulog_of_n_rotors(name, tmp_path):
    pyulog = pytest.importorskip("pyulog")
    from pregme.sim.runner import run_trial
    from pregme.sim.ulog import write_trial_ulog

    v = Plant(vehicle=name).vehicle_info
    r = run_trial(_holding(), _NRotorHover(v), seed=0, vehicle=name, duration_s=0.2, runner="python")
    u = pyulog.ULog(str(write_trial_ulog(r, tmp_path / "t.ulg", vehicle=v)))
    n = v.n_rotors
    assert u.initial_parameters["MAV_TYPE"] == {6: 13, 8: 14}[n]
    motors = u.get_dataset("actuator_motors").data
    got = np.column_stack([motors[f"control[{i}]"] for i in range(12)])
    cmd = r.series["rotor_cmd"] / v.thrust_max_N
    np.testing.assert_allclose(got[:, :n], cmd.astype(np.float32), rtol=1e-6)
    assert np.all(np.isnan(got[:, n:]))  # PX4's unused motor slots
    out = u.get_dataset("actuator_outputs").data
    assert np.all(out["noutputs"] == n)
    np.testing.assert_allclose(out["output[0]"], 1000.0 + 1000.0 * cmd[:, 0], rtol=1e-6)
    ours = u.get_dataset("pregme_trial").data
    assert f"rotor_cmd_N[{n - 1}]" in ours and f"rotor_cmd_N[{n}]" not in ours
    assert ("joint_pos[0]" in ours) == bool(v.arm_joint_names)


def test_the_rigid_body_plant_agrees_with_mujoco_on_a_tilted_hexa():
    """The checker's other plant (pregme.sim.rigid_body) with tilted rotors: the same specific force
    and angular acceleration as MuJoCo's model for the same rotor thrusts, hover at rest."""
    from pregme.sim.rigid_body import RigidBodyPlant

    plant = Plant(vehicle="hexa-tilt0")
    v = plant.vehicle_info
    rb = RigidBodyPlant(v, motor_tau_s=0.0)
    f0 = rb.rotor_thrust.copy()
    rb.step(f0, 0.01)
    np.testing.assert_allclose(rb.state.v_W, 0.0, atol=1e-12)  # the hover thrust holds it
    f = np.array([9.0, 11.0, 10.0, 12.0, 8.0, 10.5])
    rb.reset()
    h = 1e-4
    rb.step(f, h)
    plant.reset(p_W=[0.0, 0.0, -2.0])
    plant._thrust[:] = f
    plant.set_rotor_commands(f)
    plant.step(1)
    tr = plant.truth()  # MuJoCo's accelerations at the start of the step, the thrust f applied
    np.testing.assert_allclose(rb.state.f_B, tr.specific_force_B, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(rb.state.omega_B / h, tr.omega_dot_B, rtol=1e-3, atol=1e-6)


def test_px4_parameters_of_a_tilted_hexa():
    from pregme.sim.px4_params import px4_parameters

    rows = {name: value for name, value, _ in px4_parameters("hexa-tilt3")}
    v = Plant(vehicle="hexa-tilt3").vehicle_info
    assert rows["CA_ROTOR_COUNT"] == 6 and "CA_ROTOR5_PX" in rows and "CA_ROTOR6_PX" not in rows
    assert [rows[f"PWM_MAIN_FUNC{i}"] for i in range(1, 7)] == list(range(101, 107))
    for i in range(6):
        np.testing.assert_allclose([rows[f"CA_ROTOR{i}_A{c}"] for c in "XYZ"], v.rotor_axis_B[i], atol=1e-6)
    assert "CA_ROTOR0_AX" not in {name for name, _, _ in px4_parameters("paper")}  # upright: PX4's default axis


def test_px4_sim_writes_the_parameters_of_a_vehicle_file_without_pymavlink(tmp_path, monkeypatch, capsys):
    """--write-params only writes a file: it needs no MAVLink (pymavlink made unimportable here)."""
    from pathlib import Path

    from pregme.cli import main

    monkeypatch.setitem(sys.modules, "pymavlink", None)
    hexa = Path(__file__).resolve().parents[1] / "examples" / "vehicles" / "hexa_arm3.toml"
    out = tmp_path / "hexa.params"
    assert main(["px4-sim", "setpoint", "--vehicle", str(hexa), "--write-params", str(out)]) == 0
    rows = dict(line.split()[2:4] for line in out.read_text().splitlines() if line.startswith("param set "))
    assert rows["CA_ROTOR_COUNT"] == "6" and "CA_ROTOR5_PX" in rows and "CA_ROTOR6_PX" not in rows


@pytest.mark.parametrize("path,controller", [("hexa_arm3.toml", "pregme"), ("quad_plus_arm4.toml", "px4")])
def test_the_example_vehicles_fly_the_same_in_both_runners(path, controller):
    """The issue's test vehicles from their files (examples/vehicles: a URDF arm, an MJCF arm)."""
    from pathlib import Path

    from pregme.sim import compiled

    from test_sim_compiled import _both, assert_same_trial

    if compiled._module()[0] is None:
        pytest.skip(compiled._module()[1])
    vehicle = str(Path(__file__).resolve().parents[1] / "examples" / "vehicles" / path)
    a, b = _both("setpoint", controller, seed=0, duration_s=0.3, vehicle=vehicle)
    assert a.status.name == "OK", a.message
    assert_same_trial(a, b)

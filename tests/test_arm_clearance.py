"""The strike rule's check (pregme.sim.arm_clearance) against MuJoCo's own kinematics of the built model."""

import mujoco
import numpy as np
import pytest

from pregme.sim import arm_clearance as ac
from pregme.sim import model_builder as mb
from pregme.sim.plant import Plant


def _mujoco_frames(name: str, Q: np.ndarray):
    """Mount, link, ee and rotor-site poses in the base frame (FLU) from mj_kinematics."""
    plant = Plant(vehicle=name)
    m, d = plant.model, mujoco.MjData(plant.model)
    plant.reset(p_W=np.array([0.3, -0.2, -2.0]), yaw=0.4)
    d.qpos[:] = plant.data.qpos
    mujoco.mj_kinematics(m, d)
    base = m.body("base").id
    pb, Rb = d.xpos[base].copy(), d.xmat[base].reshape(3, 3).copy()
    qadr = [m.jnt_qposadr[m.joint(j).id] for j in plant.joint_names]
    bodies = ["arm_base"] + [link["name"] for link in plant.params["arm"]["links"]]
    out = []
    for q in Q:
        d.qpos[qadr] = q
        mujoco.mj_kinematics(m, d)
        poses = [((d.xpos[m.body(b).id] - pb) @ Rb, Rb.T @ d.xmat[m.body(b).id].reshape(3, 3)) for b in bodies]
        out.append((poses, (d.site_xpos[m.site("ee").id] - pb) @ Rb))
    discs = [(d.site_xpos[m.site(f"rotor{i}").id] - pb) @ Rb for i in range(1, 5)]
    return out, np.array(discs)


@pytest.mark.parametrize("name", ["paper", "q940"])
def test_the_tables_kinematics_are_the_built_models(name):
    params = mb.load_parameters(name)
    g = ac._ArmGeometry(params)
    Q = g.lo + (g.hi - g.lo) * np.random.default_rng(3).random((20, len(g.lo)))
    p, R = g.frames(Q)
    ref, discs = _mujoco_frames(name, Q)
    for i, (poses, ee) in enumerate(ref):
        for j, (pm, Rm) in enumerate(poses):
            np.testing.assert_allclose(p[j][i], pm, atol=1e-12)
            np.testing.assert_allclose(R[j][i], Rm, atol=1e-12)
        np.testing.assert_allclose(p[-1][i] + R[-1][i] @ g.ee, ee, atol=1e-12)
    np.testing.assert_allclose(g.disc_c, discs, atol=1e-12)


def test_a_capsule_under_a_rotor_is_its_depth_below_the_disc_minus_its_radius():
    # One point-like capsule (capsule_to = 0) at a known place: the measure is the analytic distance.
    params = mb.load_parameters("paper")
    g = ac._ArmGeometry(params)
    c, n, r = g.disc_c[0], g.disc_n[0], g.disc_r
    below = c - 0.1 * n
    beside = c + (r + 0.05) * np.array([c[0], c[1], 0.0]) / np.hypot(c[0], c[1])  # in the rotor plane (upright)
    for point, expected in ((below, 0.1 - 0.01), (beside, 0.05 - 0.01)):
        g.caps = [(0, g.mount_R.T @ (point - g.mount_p), g.mount_R.T @ (point - g.mount_p), 0.01, "probe")]
        d = g.measure(np.zeros((1, len(g.lo))))[0]
        assert d[0] == pytest.approx(expected, abs=1e-12)


def test_narrower_ranges_never_bring_the_arm_closer_and_the_load_check_is_cached():
    params = mb.load_parameters("paper")
    wide = ac.arm_rotor_clearance(params, samples=200)
    for link in params["arm"]["links"]:
        link["range"] = [0.5 * link["range"][0], 0.5 * link["range"][1]]
    narrow = ac.arm_rotor_clearance(params, samples=200)
    assert narrow.clearance_m >= wide.clearance_m
    assert ac.load_clearance(params) is ac.load_clearance(mb.load_parameters("paper") | {"arm": params["arm"]})

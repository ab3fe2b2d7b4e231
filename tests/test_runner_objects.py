"""The runner records where the scene's objects are (payload, cart) and which one the gripper holds."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import pregme.sim.plant as plant_module
from pregme.sim import frames
from pregme.sim.runner import _SERIES, ExitStatus, run_trial

RECORD_DT = 0.01  # run_trial's default record_hz = 100


class _WatchedPlant(plant_module.Plant):
    """The runner's plant, kept for the test: the state (qpos) at every recorded instant, and how
    often the object poses were asked for."""

    last = None

    def __init__(self, *args, **kwargs):
        self.qpos_at = {}
        self.pose_calls = 0
        super().__init__(*args, **kwargs)
        _WatchedPlant.last = self

    def reset(self, **kwargs):
        super().reset(**kwargs)
        self.qpos_at = {0: self.data.qpos.copy()}

    def place_object(self, *args, **kwargs):
        super().place_object(*args, **kwargs)
        if self.data.time == 0.0:
            self.qpos_at[0] = self.data.qpos.copy()

    def step(self, n=1):
        super().step(n)
        k = self.data.time / RECORD_DT
        if abs(k - round(k)) < 1e-6:
            self.qpos_at[round(k)] = self.data.qpos.copy()

    def object_poses_W(self):
        self.pose_calls += 1
        return super().object_poses_W()


def _fly(monkeypatch, scenario, duration_s, controller="pregme"):
    monkeypatch.setattr(plant_module, "Plant", _WatchedPlant)
    result = run_trial(scenario, controller, seed=1, duration_s=duration_s)
    assert result.status is ExitStatus.OK, result.message
    return result, _WatchedPlant.last


@pytest.fixture(scope="module")
def mixology():
    """The whole mixology flight (grasp at 5.5 s, shaking from 9 s, release at 26.5 s)."""
    with pytest.MonkeyPatch.context() as mp:
        return _fly(mp, "mixology", None)


def _at(series, t_s):
    return int(np.argmin(np.abs(series["t"] - t_s)))


def _site_W(p_obj, q_obj, site_pos_mj):
    """A site of an object in NED from the recorded pose (NED) and the site's position in the
    MuJoCo body frame (the object's NED-side frame is flipped as the base's: C p)."""
    w, x, y, z = q_obj
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                  [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    return p_obj + R @ frames.vec_mj_to_ned(site_pos_mj)


def test_recorded_object_pose_is_mujocos_body_pose(mixology):
    result, plant = mixology
    s = result.series
    m = plant.model
    body = m.body("shaker").id
    adr = m.jnt_qposadr[m.joint("shaker_free").id]
    scratch = mujoco.MjData(m)
    samples = [0, _at(s, 4.0), _at(s, 12.3), _at(s, 20.0), len(s["t"]) - 1]
    for i in samples:
        qpos = plant.qpos_at[round(s["t"][i] / RECORD_DT)]
        scratch.qpos[:] = qpos
        mujoco.mj_kinematics(m, scratch)
        np.testing.assert_allclose(s["obj_shaker_p"][i], frames.vec_mj_to_ned(scratch.xpos[body]), atol=1e-12)
        np.testing.assert_allclose(s["obj_shaker_q"][i], frames.quat_mj_to_ned(scratch.xquat[body]), atol=1e-12)
        # a free joint's coordinates are the body's pose: the same numbers by another route
        np.testing.assert_allclose(s["obj_shaker_p"][i], frames.vec_mj_to_ned(qpos[adr:adr + 3]), atol=1e-12)
        np.testing.assert_allclose(s["obj_shaker_q"][i], frames.quat_mj_to_ned(qpos[adr + 3:adr + 7]), atol=1e-12)
        # and in the same instant as the base's recorded pose
        np.testing.assert_allclose(s["p"][i], frames.vec_mj_to_ned(qpos[0:3]), atol=1e-12)
    # the shaker is no body at rest in these samples: the check could fail
    assert np.ptp(s["obj_shaker_p"][samples], axis=0).max() > 0.5


def test_objects_are_recorded_at_the_recording_rate_only(mixology):
    result, plant = mixology
    n = len(result.series["t"])
    assert {k for k in result.series if k.startswith("obj_")} == {"obj_shaker_p", "obj_shaker_q", "obj_shaker_held"}
    for k, shape in (("obj_shaker_p", (n, 3)), ("obj_shaker_q", (n, 4)), ("obj_shaker_held", (n,))):
        assert result.series[k].shape == shape and np.isfinite(result.series[k]).all()
    assert plant.pose_calls == n + 1  # one per recorded sample, one to learn the names


def test_the_shaker_waits_on_the_floor_moves_with_the_gripper_while_held_and_stays_where_placed(mixology):
    result, plant = mixology
    s = result.series
    t, held = s["t"], s["obj_shaker_held"]
    # (an event at a sample's instant acts after that sample: grasp at 5.5 s, release at 26.5 s)
    np.testing.assert_array_equal(held, ((t > 5.5 + 1e-9) & (t < 26.5 + 1e-9)).astype(float))
    before = t < 5.5
    np.testing.assert_allclose(s["obj_shaker_p"][before], np.tile([0.0, 0.0, -0.10], (before.sum(), 1)), atol=2e-3)
    # While held, its grasp point is the gripper's (from the recorded base pose and joint angles).
    m = plant.model
    d = mujoco.MjData(m)
    grip = m.site("grasp").id
    shaker_site = m.site_pos[m.site("shaker_grasp").id]
    gaps, travel = [], []
    for i in np.flatnonzero(held)[::25]:
        d.qpos[0:3] = frames.vec_ned_to_mj(s["p"][i])
        d.qpos[3:7] = frames.quat_ned_to_mj(s["q"][i])
        d.qpos[[m.jnt_qposadr[m.joint(n).id] for n in plant.joint_names]] = s["joint_pos"][i]
        mujoco.mj_kinematics(m, d)
        gripper_W = frames.vec_mj_to_ned(d.site_xpos[grip])
        gaps.append(np.linalg.norm(_site_W(s["obj_shaker_p"][i], s["obj_shaker_q"][i], shaker_site) - gripper_W))
        travel.append(gripper_W)
    assert max(gaps) < 0.01  # a soft weld: millimetres
    assert np.ptp(np.array(travel), axis=0).max() > 2.0  # it went along from (0, 0) to (2, 1)
    # After the release the base climbs away; the shaker stays where it was set down.
    after = t > 27.0
    assert np.ptp(s["p"][after, 2]) > 0.2
    np.testing.assert_allclose(s["obj_shaker_p"][after], np.tile(s["obj_shaker_p"][after][0], (after.sum(), 1)),
                               atol=5e-3)
    np.testing.assert_allclose(s["obj_shaker_p"][-1], [2.0, 1.0, -0.10], atol=0.1)


def test_the_cart_is_pulled_about_3_2_m_in_minus_y(monkeypatch):
    result, plant = _fly(monkeypatch, "cart", 22.0)
    s = result.series
    assert {k for k in s if k.startswith("obj_")} == {"obj_cart_p", "obj_cart_q", "obj_cart_held"}
    t = s["t"]
    np.testing.assert_array_equal(s["obj_cart_held"], (t > 5.5 + 1e-9).astype(float))
    p0, p1 = s["obj_cart_p"][_at(s, 5.5)], s["obj_cart_p"][-1]
    assert abs((p1 - p0)[1] + 3.2) < 0.15, p1 - p0
    assert abs((p1 - p0)[0]) < 0.05 and abs((p1 - p0)[2]) < 0.01
    spec = plant.params["cart"]  # where the model puts it (MuJoCo frame), at rest until grasped
    np.testing.assert_allclose(s["obj_cart_p"][0], frames.vec_mj_to_ned([*spec["position"], spec["chassis_height"]]),
                               atol=1e-3)
    np.testing.assert_allclose(np.linalg.norm(s["obj_cart_q"], axis=1), 1.0, atol=1e-12)
    # The handle from the recorded chassis pose is where the runner found it at the end.
    m = plant.model
    handle_mj = m.body_pos[m.body("cart_handle").id] + m.site_pos[m.site("cart_grasp").id]
    np.testing.assert_allclose(_site_W(p1, s["obj_cart_q"][-1], handle_mj),
                               result.info["object_grasp_point_final_W"]["cart"], atol=1e-9)


def test_scenes_without_objects_record_no_object_series(monkeypatch):
    result, plant = _fly(monkeypatch, "setpoint", 0.5)
    assert set(result.series) == set(_SERIES)
    assert plant.object_poses_W() == {}

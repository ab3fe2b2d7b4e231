"""Offscreen video of a stored flight (rendering needs an OpenGL backend: EGL or OSMesa; posing does not)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from pregme.errors import ConfigError
from pregme.experiments.synthetic import synthetic_series
from pregme.experiments.video import (_series_and_scenario, gl_backend, recorded_objects, render_video,
                                      replay_plant, set_object_pose, set_replay_frame)
from pregme.sim import frames
from pregme.sim.runner import run_trial


class _OldFlight:
    """A result recorded before object poses were: no ``obj_*`` series."""

    def __init__(self, scenario="staff"):
        self.scenario = scenario
        self.series = synthetic_series("pregme", 0, 1.0)


@pytest.fixture(scope="module")
def cart_flight():
    """The cart grasped at 5.5 s and pulled from 8 s: at 10 s it has moved."""
    return run_trial("cart", "pregme", seed=2, duration_s=10.0)


def _quat_yaw_tilt(yaw, tilt):
    """NED attitude: yaw about down, then a tilt about the body's x axis (scalar-first)."""
    qz = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    qx = np.array([np.cos(tilt / 2), np.sin(tilt / 2), 0.0, 0.0])
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, qz, qx)
    return out


def _assert_body_at(m, d, name, p_W, q_WO):
    b = m.body(name).id
    np.testing.assert_allclose(frames.vec_mj_to_ned(d.xpos[b]), p_W, atol=1e-9)
    q = frames.quat_mj_to_ned(d.xquat[b])
    np.testing.assert_allclose(q * np.sign(q @ q_WO), q_WO, atol=1e-9)  # q and -q: the same attitude


def test_bad_video_options_name_the_parameter(tmp_path):
    with pytest.raises(ConfigError, match="--video='.*out.avi'"):
        render_video(_OldFlight(), tmp_path / "out.avi")
    with pytest.raises(ConfigError, match="width=100"):
        render_video(_OldFlight(), tmp_path / "out.mp4", width=100)
    with pytest.raises(ConfigError, match="no series.npz"):
        render_video(tmp_path, tmp_path / "out.mp4")


def test_replay_puts_the_cart_base_and_arm_at_the_recorded_pose(cart_flight):
    s = cart_flight.series
    assert recorded_objects(s) == ("cart",)
    plant, held = replay_plant(s, "cart")
    assert held is None
    m, d = plant.model, plant.data
    i = len(s["t"]) - 1
    assert s["obj_cart_p"][i][1] < s["obj_cart_p"][0][1] - 0.1  # pulled: not the start pose
    assert set_replay_frame(plant, s, i)
    _assert_body_at(m, d, "cart", s["obj_cart_p"][i], s["obj_cart_q"][i])
    _assert_body_at(m, d, "base", s["p"][i], s["q"][i])
    np.testing.assert_allclose(d.qpos[[m.jnt_qposadr[m.joint(n).id] for n in plant.joint_names]], s["joint_pos"][i])
    # The gripper holds the handle in the replay as in the flight (a few millimetres of soft constraint).
    handle, grip = d.site_xpos[m.site("cart_grasp").id], d.site_xpos[m.site("grasp").id]
    assert np.linalg.norm(handle - grip) < 0.01
    # Any pose of the cart's joints (slides x, y, z, yaw hinge), not only the recorded ones.
    series = {k: v.copy() for k, v in s.items()}
    p_new, q_new = np.array([1.5, -2.5, -0.3]), _quat_yaw_tilt(0.7, 0.0)
    series["obj_cart_p"][i], series["obj_cart_q"][i] = p_new, q_new
    set_replay_frame(plant, series, i)
    _assert_body_at(m, d, "cart", p_new, q_new)


def test_replay_puts_a_free_payload_at_any_recorded_pose():
    result = run_trial("mixology", "pregme", seed=0, duration_s=0.2)
    s = {k: v.copy() for k, v in result.series.items()}
    plant, held = replay_plant(s, "mixology")
    assert held is None and recorded_objects(s) == ("shaker",)
    p_new, q_new = np.array([0.4, -0.3, -0.8]), _quat_yaw_tilt(-1.1, 0.9)
    s["obj_shaker_p"][3], s["obj_shaker_q"][3] = p_new, q_new
    set_replay_frame(plant, s, 3)
    _assert_body_at(plant.model, plant.data, "shaker", p_new, q_new)
    set_replay_frame(plant, s, 2)  # the next frame moves it back: nothing sticks from the last
    _assert_body_at(plant.model, plant.data, "shaker", s["obj_shaker_p"][2], s["obj_shaker_q"][2])


def test_set_object_pose_refuses_a_body_it_cannot_pose():
    plant = replay_plant(_OldFlight("setpoint").series, "setpoint")[0]
    m = plant.model
    link = int(m.jnt_bodyid[m.joint(plant.joint_names[0]).id])  # a hinge on a body that hangs from the base
    with pytest.raises(ConfigError, match="set_object_pose: body .* has joints"):
        set_object_pose(m, plant.data, link, [0, 0, 0], [1, 0, 0, 0])


def test_old_results_replay_as_before_with_the_payload_held_or_at_its_start():
    plant, held = replay_plant(_OldFlight("staff").series, "staff")
    assert held == "staff"
    s = _OldFlight("staff").series
    set_replay_frame(plant, s, 5, held)
    m, d = plant.model, plant.data
    np.testing.assert_allclose(d.site_xpos[m.site("staff_grasp").id], d.site_xpos[m.site("grasp").id], atol=1e-9)
    plant, held = replay_plant(_OldFlight("mixology").series, "mixology")
    assert held is None
    set_replay_frame(plant, _OldFlight("mixology").series, 5, held)
    np.testing.assert_allclose(frames.vec_mj_to_ned(plant.data.xpos[plant.model.body("shaker").id]),
                               [0.0, 0.0, -0.10], atol=1e-9)


def test_old_results_warn_that_objects_are_drawn_at_their_start_pose(tmp_path):
    with pytest.warns(UserWarning, match="no object poses.*staff"):
        try:
            render_video(_OldFlight("staff"), tmp_path / "old.gif", fps=2, width=64, height=64)
        except ConfigError as err:  # no OpenGL here: the warning came first
            assert "OpenGL" in str(err)


def test_a_stored_trial_replays_on_its_vehicle(tmp_path, cart_flight):
    cart_flight.save(tmp_path / "trial")
    series, scenario, vehicle = _series_and_scenario(tmp_path / "trial")
    assert (scenario, vehicle) == ("cart", "paper") and recorded_objects(series) == ("cart",)
    np.testing.assert_array_equal(series["obj_cart_p"], cart_flight.series["obj_cart_p"])
    assert _series_and_scenario(cart_flight)[2] == "paper"


def test_video_of_a_flight_is_an_mp4_with_one_frame_per_tick(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    if gl_backend() is None:
        pytest.skip("no OpenGL backend here (EGL or OSMesa): install libosmesa6 or run on a GPU machine")
    flight = run_trial("staff", "pregme", seed=0, duration_s=1.0)
    out = render_video(flight, tmp_path / "flight.mp4", fps=10, width=160, height=128)
    data = out.read_bytes()
    assert len(data) > 1000 and data[4:8] == b"ftyp"
    import imageio_ffmpeg

    n_frames, _ = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert n_frames == 10  # 1 s of flight at 10 frames/s
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    first = next(reader)
    reader.close()
    assert tuple(meta["size"]) == (160, 128)
    assert len(first) == 160 * 128 * 3 and len(set(first[::97])) > 5  # not a blank image

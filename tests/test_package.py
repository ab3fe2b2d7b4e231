"""The package imports cleanly and its contract types are what the docs say."""

import numpy as np

import pregme
from pregme.controllers import CONTROLLERS, Controller
from pregme.sim import frames


def test_version_is_a_string():
    assert isinstance(pregme.__version__, str)


def test_registry_names_every_paper_controller():
    for name in ("pregme", "baseline-2", "baseline-3", "px4"):
        assert name in CONTROLLERS


def test_frame_conversion_round_trips_and_is_a_rotation():
    rng = np.random.default_rng(0)
    v = rng.normal(size=(5, 3))
    np.testing.assert_array_equal(frames.vec_ned_to_mj(frames.vec_mj_to_ned(v)), v)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    np.testing.assert_array_equal(frames.quat_ned_to_mj(frames.quat_mj_to_ned(q)), q)
    # up in MuJoCo is -down in NED
    np.testing.assert_array_equal(frames.vec_mj_to_ned([0, 0, 1.0]), [0, 0, -1.0])


def test_quaternion_and_matrix_conversions_agree():
    import mujoco

    rng = np.random.default_rng(1)
    q_mj = rng.normal(size=4)
    q_mj /= np.linalg.norm(q_mj)
    R_mj = np.zeros(9)
    mujoco.mju_quat2Mat(R_mj, q_mj)
    R_ned = np.zeros(9)
    mujoco.mju_quat2Mat(R_ned, frames.quat_mj_to_ned(q_mj))
    np.testing.assert_allclose(R_ned.reshape(3, 3), frames.rot_mj_to_ned(R_mj.reshape(3, 3)), atol=1e-12)
    assert np.isclose(np.linalg.det(R_ned.reshape(3, 3)), 1.0)


def test_controller_protocol_is_runtime_checkable():
    class Dummy:
        name = "dummy"
        rate_hz = 250.0

        def reset(self, sensors, ref):
            pass

        def update(self, sensors, ref, dt):
            pass

    assert isinstance(Dummy(), Controller)

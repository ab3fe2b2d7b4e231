"""Every scene runs under random controls without MuJoCo warnings, bit for bit reproducibly; the cart resists with its rolling friction."""

import numpy as np
import pytest

from pregme.scenarios.arm_profiles import get_profile, list_profiles
from pregme.sim.plant import Plant

SCENES = [("default", None), ("default", "shaker"), ("default", "staff"), ("cart", None)]


def _random_run(scene, payload, seed, seconds=1.0):
    """Random rotor commands (hover ± 20 %) and random in-range arm references, changed every 50 ms."""
    rng = np.random.default_rng(seed)
    plant = Plant(scene=scene, payload=payload)
    plant.reset(p_W=[0.0, 0.0, -1.5])
    hover = plant.vehicle_info.mass_total_kg * 9.81 / 4
    lo, hi = plant._jrange[:, 0], plant._jrange[:, 1]
    states = []
    for k in range(int(seconds / plant.physics_dt)):
        if k % 50 == 0:
            plant.set_rotor_commands(hover * rng.uniform(0.8, 1.2, size=4))
            plant.set_arm_reference(rng.uniform(0.5 * lo, 0.5 * hi), rng.uniform(-1.0, 1.0, size=6))
        plant.step()
        states.append(np.concatenate([plant.data.qpos, plant.data.qvel, plant.truth().delta_v_W]))
    return plant, np.array(states)


@pytest.mark.parametrize("scene,payload", SCENES)
def test_scene_steps_one_second_of_random_controls_without_warnings(scene, payload):
    plant, states = _random_run(scene, payload, seed=11)
    assert plant.warnings() == {}
    assert np.all(np.isfinite(states))


@pytest.mark.parametrize("scene,payload", [("default", "shaker"), ("cart", None)])
def test_same_seed_gives_bit_identical_results(scene, payload):
    _, a = _random_run(scene, payload, seed=5, seconds=0.5)
    _, b = _random_run(scene, payload, seed=5, seconds=0.5)
    _, c = _random_run(scene, payload, seed=6, seconds=0.5)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_cart_rolls_only_when_pushed_beyond_its_rolling_resistance():
    plant = Plant(scene="cart")
    m, d = plant.model, plant.data
    cart = m.body("cart").id
    spec = plant.params["cart"]
    resistance = spec["rolling_resistance_coeff"] * (spec["mass_chassis"] + spec["mass_handle"]) * 9.81
    plant.hold_base(True)
    y0 = d.qpos[m.jnt_qposadr[m.joint("cart_y").id]]
    jy = m.jnt_qposadr[m.joint("cart_y").id]
    for push, moves in ((0.5 * resistance, False), (3.0 * resistance, True)):
        d.qpos[jy] = y0
        d.qvel[:] = 0.0
        d.xfrc_applied[cart] = [0.0, push, 0.0, 0.0, 0.0, 0.0]
        for _ in range(500):
            plant.step()
        moved = abs(d.qpos[jy] - y0)
        assert (moved > 5e-3) == moves, (push, moved)
        if moves:  # F - F_roll = m a (small damping aside): distance ≈ ½ a t²
            a = (push - resistance) / (spec["mass_chassis"] + spec["mass_handle"])
            assert moved == pytest.approx(0.5 * a * 0.5**2, rel=0.1)
    assert plant.warnings() == {}


def test_the_cart_can_be_grasped_at_its_handle():
    plant = Plant(scene="cart")
    handle = plant.object_grasp_point_W("cart")
    # Put the base so that the gripper's grasp point is at the handle, arm hanging straight down.
    plant.reset(p_W=[0.0, 0.0, -1.5])
    offset = plant.gripper_grasp_point_W() - np.array([0.0, 0.0, -1.5])
    plant.reset(p_W=handle - offset)
    plant.attach("cart")
    assert plant.attached == "cart"
    plant.hold_base(True)
    q_ref = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])  # turn the wrist: the cart yaws along
    plant.set_arm_reference(q_ref)
    for _ in range(1000):
        plant.step()
    assert abs(plant.truth().joint_pos[5] - 1.0) < 0.02
    assert np.linalg.norm(plant.object_grasp_point_W("cart") - plant.gripper_grasp_point_W()) < 0.005
    assert plant.warnings() == {}
    # The handle pivots in the fingers: a ball joint, 3 constraint rows (force only), not a 6-row weld.
    import mujoco

    m, d = plant.model, plant.data
    eq = m.equality("grasp_cart").id
    rows = (d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (d.efc_id == eq)
    assert m.eq_type[eq] == mujoco.mjtEq.mjEQ_CONNECT and rows.sum() == 3
    plant.release()
    assert plant.attached is None


def test_profiles_start_at_rest_and_their_rate_is_the_derivative_of_the_angle():
    for name in list_profiles():
        prof = get_profile(name)
        q0, qd0 = prof.reference(0.0)
        np.testing.assert_array_equal(q0, 0.0)
        np.testing.assert_array_equal(qd0, 0.0)
        for t in (0.37, 1.5, 4.2):  # inside the ramp and after it
            h = 1e-6
            fd = (prof.reference(t + h)[0] - prof.reference(t - h)[0]) / (2 * h)
            np.testing.assert_allclose(prof.reference(t)[1], fd, atol=1e-6)


@pytest.mark.parametrize("name,seconds", [("fast_swing", 8.0), ("staff_twirl", 8.0), ("shake", 3.0)])
def test_profile_peaks_are_within_7_percent_of_the_paper(name, seconds):
    from pregme.sim.arm_peaks import measure_peaks

    peaks = measure_peaks(name, duration_s=seconds)
    assert peaks["warnings"] == {}
    for key, paper in get_profile(name).paper_peaks.items():
        assert peaks[key] == pytest.approx(paper, rel=0.07), (key, peaks[key], paper)

"""Scripted grasps meet the plant's geometry, and the arm schedule is continuous across switches."""

import numpy as np
import pytest

from pregme.scenarios import list_scenarios, load_scenario
from pregme.sim.plant import Plant
from pregme.sim.runner import ARM_BLEND_S, ArmSchedule

ATTACHES = [(name, ev) for name in list_scenarios() for ev in load_scenario(name).events
            if ev.action == "attach"]


def test_the_grasping_scenarios_have_attach_events():
    assert {name for name, _ in ATTACHES} >= {"mixology", "cart"}


@pytest.mark.parametrize("name,event", ATTACHES, ids=[f"{n}@{e.t_s}" for n, e in ATTACHES])
def test_gripper_is_on_the_object_where_the_reference_grasps_it(name, event):
    sc = load_scenario(name)
    plant = Plant(payload=None if sc.payload == "none" else sc.payload, scene=sc.scene)
    q, _ = ArmSchedule(sc).reference(event.t_s)
    plant.reset(p_W=sc.trajectory()(event.t_s).p_W, yaw=sc.yaw_rad, joint_pos=q,
                payload_attached=sc.payload_start_p_W is None)
    if sc.payload_start_p_W is not None:
        plant.place_object(sc.payload, sc.payload_start_p_W)
    gap = np.linalg.norm(plant.gripper_grasp_point_W() - plant.object_grasp_point_W(event.object))
    assert gap < 0.01  # m; the plant accepts up to 5 cm, leaving 4 cm for the tracking error


@pytest.mark.parametrize("name", list_scenarios())
def test_arm_references_are_continuous_and_rates_are_derivatives(name):
    sc = load_scenario(name)
    arm = ArmSchedule(sc, time_shift_s=0.013)
    h = 1e-5
    times = np.concatenate([np.linspace(0.0, sc.duration_s, 400),
                            [ph.t_s + dt for ph in sc.arm for dt in (1e-4, 0.5 * ARM_BLEND_S)]])
    for t in times[(times > h) & (times < sc.duration_s - h)]:
        q_hi, _ = arm.reference(t + h)
        q_lo, _ = arm.reference(t - h)
        _, qd = arm.reference(t)
        np.testing.assert_allclose(qd, (q_hi - q_lo) / (2 * h), atol=1e-4, err_msg=f"t={t}")
    for ph in sc.arm[1:]:  # no jump at a switch
        q_before, _ = arm.reference(ph.t_s - 1e-9)
        q_after, _ = arm.reference(ph.t_s + 1e-9)
        np.testing.assert_allclose(q_before, q_after, atol=1e-6)

"""Reference trajectories: v = dp/dt and a = dv/dt, smooth starts, and each path's geometry."""

import math

import numpy as np
import pytest

from pregme.scenarios import list_scenarios, load_scenario
from pregme.scenarios.trajectories import (Circle, Cruise, FigureEight, MinJerkMove, TimeWarp,
                                     build_trajectory)

H = 1e-5  # s, central-difference step


def central_diff(traj, t):
    p_hi, v_hi, _ = traj.sample(t + H)
    p_lo, v_lo, _ = traj.sample(t - H)
    return (p_hi - p_lo) / (2 * H), (v_hi - v_lo) / (2 * H)


def grid_without_jumps(traj, n=2000):
    t = np.linspace(H * 10, traj.duration_s - H * 10, n)
    jumps = np.array(traj.manoeuvre_start_times())
    if jumps.size:
        t = t[np.min(np.abs(t[:, None] - jumps[None, :]), axis=1) > 1e-3]
    return t


@pytest.mark.parametrize("name", list_scenarios())
def test_scenario_reference_velocity_and_acceleration_are_derivatives(name):
    traj = load_scenario(name).trajectory()
    t = grid_without_jumps(traj)
    _, v, a = traj.sample(t)
    dp, dv = central_diff(traj, t)
    np.testing.assert_allclose(v, dp, atol=1e-6)
    np.testing.assert_allclose(a, dv, atol=1e-4)


@pytest.mark.parametrize("spec", [
    dict(kind="cruise", to=[0.0, -3.2, -1.0], speed_mps=0.25, ramp_s=2.0),
    dict(kind="circle", radius_m=1.5, period_s=16.0, duration_s=20.0, ramp_in_s=4.0, ramp_out_s=3.0),
    dict(kind="circle", radius_m=1.0, period_s=8.0, duration_s=9.0, ramp_in_s=1.0, direction=-1),
    dict(kind="figure8", amp_x_m=0.65, amp_y_m=1.3, period_s=16.0, duration_s=20.0, ramp_in_s=4.0,
         ramp_out_s=2.0),
    dict(kind="move", to=[1.0, 2.0, -3.0], duration_s=3.0),
])
def test_every_segment_kind_has_consistent_derivatives_and_starts_at_rest(spec):
    traj = build_trajectory([0.0, 0.0, -1.0], [dict(kind="hold", duration_s=1.0), spec])
    t = grid_without_jumps(traj)
    _, v, a = traj.sample(t)
    dp, dv = central_diff(traj, t)
    np.testing.assert_allclose(v, dp, atol=1e-6)
    np.testing.assert_allclose(a, dv, atol=1e-4)
    # a smooth start: position, velocity and acceleration continuous where the segment begins
    p0, v0, a0 = traj.sample(np.array([1.0 - 1e-9, 1.0 + 1e-9]))
    np.testing.assert_allclose(p0[0], p0[1], atol=1e-8)
    np.testing.assert_allclose(v0, 0.0, atol=1e-8)
    np.testing.assert_allclose(a0, 0.0, atol=1e-6)


def test_time_warp_rate_ramps_from_zero_to_one_and_back():
    w = TimeWarp(10.0, 2.0, 3.0)
    assert w(0.0) == (0.0, 0.0, 0.0)
    s, ds, dds = w(5.0)
    assert (ds, dds) == (1.0, 0.0) and s == pytest.approx(4.0)
    s_end, ds_end, _ = w(10.0)
    assert ds_end == 0.0 and s_end == pytest.approx(10.0 - 2.5)
    with pytest.raises(ValueError, match="ramps"):
        TimeWarp(1.0, 0.8, 0.8)


def test_circle_keeps_its_radius_and_reaches_the_nominal_speed():
    seg = Circle([0.0, 0.0, -1.5], 1.5, 16.0, TimeWarp(20.0, 4.0))
    for tau in np.linspace(0.0, 20.0, 41):
        p, v, a = seg.evaluate(tau)
        assert np.linalg.norm(p[:2] - seg.centre[:2]) == pytest.approx(1.5)
        assert p[2] == -1.5
    _, v, a = seg.evaluate(10.0)
    assert np.linalg.norm(v) == pytest.approx(2 * math.pi * 1.5 / 16.0)
    assert np.linalg.norm(a) == pytest.approx(1.5 * (2 * math.pi / 16.0) ** 2)  # centripetal


def test_figure8_at_full_speed_is_the_papers_curve():
    seg = FigureEight([0.0, 0.0, -1.5], 0.65, 1.3, 16.0, TimeWarp(20.0, 4.0))
    T = 16.0
    for tau in (5.0, 7.3, 12.0, 19.9):
        s = tau - 2.0  # the 4 s ramp costs 2 s of path time
        p, _, _ = seg.evaluate(tau)
        np.testing.assert_allclose(p, [0.65 * math.sin(4 * math.pi * s / T),
                                       1.3 * math.sin(2 * math.pi * s / T), -1.5], atol=1e-12)


def test_cruise_covers_its_distance_at_its_speed():
    seg = Cruise([0.0, 0.0, -1.0], [0.0, -3.2, -1.0], 0.25, 1.0)
    assert seg.duration_s == pytest.approx(3.2 / 0.25 + 1.0)
    np.testing.assert_allclose(seg.end, [0.0, -3.2, -1.0], atol=1e-12)
    _, v, a = seg.evaluate(6.0)
    np.testing.assert_allclose(v, [0.0, -0.25, 0.0])
    np.testing.assert_allclose(a, 0.0)


def test_min_jerk_move_ends_at_rest_on_target():
    seg = MinJerkMove([0.0, 0.0, 0.0], [1.0, -2.0, 0.5], 2.0)
    p, v, a = seg.evaluate(2.0)
    np.testing.assert_allclose(p, [1.0, -2.0, 0.5])
    np.testing.assert_allclose(v, 0.0, atol=1e-12)
    np.testing.assert_allclose(a, 0.0, atol=1e-12)
    _, v_mid, _ = seg.evaluate(1.0)
    np.testing.assert_allclose(v_mid, 1.875 / 2.0 * np.array([1.0, -2.0, 0.5]))  # peak 15/8 per unit time


def test_setpoint_step_is_a_new_manoeuvre_and_jumps_to_the_target():
    sc = load_scenario("setpoint")
    traj = sc.trajectory()
    assert traj.manoeuvre_start_times() == (2.0,)
    np.testing.assert_allclose(traj(1.99).p_W, [0.0, 0.0, -2.5])
    np.testing.assert_allclose(traj(2.0).p_W, [0.8, -0.8, -1.7])
    np.testing.assert_allclose(traj(100.0).p_W, [0.8, -0.8, -1.7])  # held after the end


@pytest.mark.parametrize("name", list_scenarios())
def test_reference_is_continuous_at_the_end_of_the_trial(name):
    sc = load_scenario(name)
    traj = sc.trajectory()
    before, at = traj(sc.duration_s - 1e-6), traj(sc.duration_s)
    np.testing.assert_allclose(at.v_W, before.v_W, atol=1e-4)
    np.testing.assert_allclose(at.a_W, before.a_W, atol=1e-3)

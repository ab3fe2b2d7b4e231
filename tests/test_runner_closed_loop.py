"""The closed-loop runner: reproducibility, multi-rate timing, what the controller sees, exit statuses."""

import math

import numpy as np
import pytest
from hover_controller import ConstantController, HoverController

from pregme.errors import ConfigError
from pregme.sim.plant import Plant
from pregme.sim.runner import ExitStatus, TrialResult, run_trial
from pregme.scenarios.sensors import SensorConfig


@pytest.fixture(scope="module")
def vehicle():
    return Plant().vehicle_info


class Spy(HoverController):
    """The hover controller, remembering every call it got."""

    def __init__(self, vehicle, **kw):
        super().__init__(vehicle, **kw)
        self.calls = []
        self.resets = 0

    def reset(self, sensors, ref):
        self.resets += 1

    def update(self, s, ref, dt):
        self.calls.append((s, ref, dt))
        return super().update(s, ref, dt)


def test_same_seed_is_bit_identical_and_another_seed_differs(vehicle):
    a = run_trial("circle", HoverController(vehicle), seed=3, duration_s=0.6)
    b = run_trial("circle", HoverController(vehicle), seed=3, duration_s=0.6)
    c = run_trial("circle", HoverController(vehicle), seed=4, duration_s=0.6)
    assert a.status is ExitStatus.OK
    assert set(a.series) == set(b.series)
    for k in a.series:
        np.testing.assert_array_equal(a.series[k], b.series[k], err_msg=k)
    assert not np.array_equal(a.series["p"], c.series["p"])
    assert not np.array_equal(a.series["p_meas"], c.series["p_meas"])


def test_hover_holds_the_reference_with_perfect_sensors(vehicle):
    r = run_trial("circle", HoverController(vehicle), seed=0, duration_s=1.0,
                  sensors=SensorConfig.noiseless(), perturb=False)
    assert r.status is ExitStatus.OK
    # the arm swings: the PD controller without integral holds within a few cm
    assert np.max(np.linalg.norm(r.series["err"], axis=1)) < 0.05
    np.testing.assert_allclose(r.series["p"][0], [0.0, 0.0, -1.5], atol=1e-12)


def test_controller_runs_at_its_rate_and_sees_delayed_mocap(vehicle):
    cfg = SensorConfig.noiseless(mocap_latency_s=0.02)
    spy = Spy(vehicle, rate_hz=200.0)
    r = run_trial("circle", spy, seed=0, duration_s=0.5, sensors=cfg, record_hz=1000.0, perturb=False)
    assert spy.resets == 1
    assert len(spy.calls) == 0.5 * 200 + 1
    assert all(dt == pytest.approx(1 / 200) for _, _, dt in spy.calls)
    times = np.array([s.t for s, _, _ in spy.calls])
    np.testing.assert_allclose(np.diff(times), 1 / 200, atol=1e-12)
    t_rec, p_true = r.series["t"], r.series["p"]
    for s, _, _ in spy.calls[10:]:
        age = s.t - s.mocap_stamp
        assert 0.02 - 1e-9 <= age <= 0.02 + 0.01 + 1e-9  # latency plus at most one frame period
        i = int(np.argmin(np.abs(t_rec - s.mocap_stamp)))
        np.testing.assert_allclose(s.p_W, p_true[i], atol=1e-12)  # the truth at the stamp, not now
    fresh = [s.mocap_new for s, _, _ in spy.calls[1:]]
    assert 0.4 < np.mean(fresh) < 0.6  # 100 Hz frames at a 200 Hz controller


def test_velocity_estimate_tracks_the_truth(vehicle):
    r = run_trial("circle", HoverController(vehicle), seed=1, duration_s=1.0)
    err = r.series["v_est"][20:] - r.series["v"][20:]
    assert np.sqrt(np.mean(err**2)) < 0.03  # m/s with default sensor noise while the arm swings


def test_new_manoeuvre_is_flagged_once_at_the_setpoint_step(vehicle):
    spy = Spy(vehicle)
    run_trial("setpoint", spy, seed=0, duration_s=2.2, sensors=SensorConfig.noiseless())
    flagged = [(s.t, ref.p_W) for s, ref, _ in spy.calls if ref.new_manoeuvre]
    assert len(flagged) == 1
    assert flagged[0][0] == pytest.approx(2.0)
    np.testing.assert_allclose(flagged[0][1], [0.8, -0.8, -1.7])


def test_mocap_outage_is_reported_to_the_controller(vehicle):
    cfg = SensorConfig(mocap_outages=((0.3, 0.6),), mocap_max_age_s=0.1)
    spy = Spy(vehicle)
    run_trial("circle", spy, seed=0, duration_s=0.8, sensors=cfg)
    valid = {round(s.t, 3): s.mocap_valid for s, _, _ in spy.calls}
    assert valid[0.2] and not valid[0.5] and valid[0.7]
    assert not any(s.mocap_new for s, _, _ in spy.calls if 0.33 < s.t < 0.6)


@pytest.mark.parametrize("thrust,status", [
    ([math.nan] * 4, ExitStatus.NAN),
    ([0.0] * 4, ExitStatus.CRASHED),
    ([41.3] * 4, ExitStatus.FLYAWAY),
    ([25.0, 15.0, 15.0, 25.0], ExitStatus.DIVERGED),  # right rotors stronger: rolls over
])
def test_bad_controllers_end_with_the_right_status_without_raising(thrust, status):
    r = run_trial("circle", ConstantController(thrust), seed=0, duration_s=4.0)
    assert r.status is status, r.message
    assert r.message
    assert r.sim_time_s < 4.0
    assert len(r.series["t"]) == 0 or np.all(np.isfinite(r.series["p"]))


def test_rate_that_does_not_divide_the_physics_rate_is_a_config_error(vehicle):
    with pytest.raises(ConfigError, match="controller.rate_hz=300"):
        run_trial("circle", HoverController(vehicle, rate_hz=300.0), seed=0, duration_s=0.1)
    with pytest.raises(ConfigError, match="seed=-1"):
        run_trial("circle", HoverController(vehicle), seed=-1, duration_s=0.1)
    with pytest.raises(ConfigError, match="not known"):
        run_trial("circle", "no-such-controller", seed=0, duration_s=0.1)


def test_result_round_trips_through_save_and_load(vehicle, tmp_path):
    r = run_trial("setpoint", HoverController(vehicle), seed=2, duration_s=0.3)
    r.save(tmp_path)
    back = TrialResult.load(tmp_path)
    assert back.status is r.status and back.seed == 2 and back.scenario == "setpoint"
    for k in r.series:
        np.testing.assert_array_equal(back.series[k], r.series[k])
    assert back.summary()["metrics"].keys() == r.summary()["metrics"].keys()


def test_seeds_perturb_the_initial_state_and_timing_by_the_configured_amounts(vehicle):
    sc_p0 = np.array([0.0, 0.0, -1.5])
    starts, phases, shifts = [], [], []
    for seed in range(12):
        info = run_trial("circle", HoverController(vehicle), seed=seed, duration_s=0.02).info
        starts.append(np.array(info["initial_p_W"]) - sc_p0)
        phases.append(info["mocap_phase_s"])
        shifts.append(info["arm_time_shift_s"])
    starts = np.array(starts)
    assert 0.003 < starts.std() < 0.03          # p0_sd_m = 0.01 per axis
    assert all(0.0 <= ph < 0.01 for ph in phases) and len(set(phases)) == 12
    assert 0.005 < np.std(shifts) < 0.06         # arm_time_sd_s = 0.02
    still = run_trial("circle", HoverController(vehicle), seed=5, duration_s=0.02, perturb=False).info
    assert still["initial_p_W"] == [0.0, 0.0, -1.5] and still["mocap_phase_s"] == 0.0


def test_flying_past_a_reference_that_ends_moving_is_a_config_error(vehicle):
    with pytest.raises(ConfigError, match="duration_s=25.0 is longer than the reference"):
        run_trial("circle", HoverController(vehicle), seed=0, duration_s=25.0)


def test_mocap_noise_reaching_the_controller_has_the_configured_sd(vehicle):
    cfg = SensorConfig(mocap_pos_noise_sd_m=5e-4, mocap_drop_prob=0.0)
    spy = Spy(vehicle)
    r = run_trial("circle", spy, seed=2, duration_s=2.0, sensors=cfg, record_hz=1000.0)
    t_rec, p_true = r.series["t"], r.series["p"]
    seen = {}
    for s, _, _ in spy.calls[1:]:
        seen[s.mocap_stamp] = s.p_W - p_true[int(np.argmin(np.abs(t_rec - s.mocap_stamp)))]
    noise = np.array(list(seen.values()))
    assert len(noise) > 150
    np.testing.assert_allclose(noise.std(axis=0), 5e-4, rtol=0.2)
    np.testing.assert_allclose(noise.mean(axis=0), 0.0, atol=1.5e-4)


def test_a_non_finite_plant_state_ends_the_trial_as_nan_before_the_controller_sees_it(vehicle, monkeypatch):
    original = Plant.step
    calls = {"n": 0}

    def poisoned(self, n=1):  # Plant.step(n): n physics steps in one call
        original(self, n)
        calls["n"] += n
        if calls["n"] - n < 250 <= calls["n"]:
            self.data.qvel[0] = math.nan

    monkeypatch.setattr(Plant, "step", poisoned)
    spy = Spy(vehicle)
    r = run_trial("circle", spy, seed=0, duration_s=1.0)
    assert r.status is ExitStatus.NAN and "non-finite" in r.message
    assert r.sim_time_s == pytest.approx(0.252, abs=0.004)
    assert all(np.isfinite(s.v_W).all() and np.isfinite(s.p_W).all() for s, _, _ in spy.calls)

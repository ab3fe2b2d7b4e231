"""Faults in flight (pregme.scenarios.faults): each kind does what it says, the controller flags what it
can detect, the command stays finite, and the trial ends with the expected status."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pregme.cli import main
from pregme.experiments.faults import recovery_time
from pregme.scenarios import load_scenario, parse_scenario
from pregme.scenarios.faults import FAULT_KINDS, Fault, make_fault, parse_fault_spec
from pregme.sim.runner import run_trial

POSITION_STALE = 1 << 10
T_FAULT = 2.0        # s
DURATION = 4.0       # s
HOVER = {"name": "hover_swing", "duration_s": DURATION, "start_p_W": [0.0, 0.0, -2.5],
         "segments": [{"kind": "hold", "duration_s": DURATION}],
         "arm": [{"t_s": 0.0, "profile": "fast_swing"}]}


def fly(*faults, controller="pregme-checked", seed=0, duration=DURATION):
    data = dict(HOVER, duration_s=duration, segments=[{"kind": "hold", "duration_s": duration}])
    if faults:
        data["faults"] = [dict(f) for f in faults]
    return run_trial(parse_scenario(data), controller, seed=seed)


def window(r, t0, t1):
    t = r.series["t"]
    return (t >= t0) & (t < t1)


def test_every_kind_raises_fault_active_and_keeps_the_command_finite():
    for kind in FAULT_KINDS:
        r = fly({"kind": kind, "t_s": T_FAULT})
        assert r.status.name == "OK", (kind, r.message)
        assert np.all(np.isfinite(r.series["rotor_cmd"][1:])), kind
        active = r.series["fault_active"]
        assert not np.any(active[window(r, 0.0, T_FAULT - 0.02)]), kind
        assert np.any(active[window(r, T_FAULT, T_FAULT + 0.02)]), kind
        assert r.info["faults"] == [make_fault("f", kind, T_FAULT).spec()]


@pytest.mark.parametrize("kind", ["mocap_dropout", "latency_spike"])
def test_stale_position_is_flagged_during_the_fault_only(kind):
    r = fly({"kind": kind, "t_s": T_FAULT, "duration_s": 0.5})
    status = np.nan_to_num(r.series["ctrl_status"]).astype(np.int64)
    stale = (status & POSITION_STALE) != 0
    assert not stale[window(r, 1.0, T_FAULT)].any()
    # Stale from at most max age (0.1 s) + latency after the start until the fault's last frame is too old.
    assert stale[window(r, T_FAULT + 0.15, T_FAULT + 0.45)].all()
    assert not stale[window(r, T_FAULT + 1.5, DURATION)].any()
    # The mocap sample the controller saw stopped changing while stale (held, not garbage).
    p_meas = r.series["p_meas"][window(r, T_FAULT + 0.15, T_FAULT + 0.45)]
    if kind == "mocap_dropout":
        assert np.ptp(p_meas, axis=0).max() == 0.0


def test_a_long_dropout_ends_with_a_status_and_a_finite_command_for_every_pregme_variant():
    for ctrl in ("pregme", "pregme-checked", "baseline-2", "baseline-3"):
        r = fly({"kind": "mocap_dropout", "t_s": 1.0, "duration_s": 2.5}, controller=ctrl)
        assert r.status.name in ("OK", "FLYAWAY", "CRASHED", "DIVERGED"), ctrl  # never NAN
        assert np.all(np.isfinite(r.series["rotor_cmd"][1:])), ctrl
        status = np.nan_to_num(r.series["ctrl_status"]).astype(np.int64)
        assert np.any(status & POSITION_STALE), ctrl


def test_motor_loss_scales_one_rotors_thrust():
    r = fly({"kind": "motor_loss", "t_s": T_FAULT, "magnitude": 0.3, "target": 2})
    assert r.status.name == "OK", r.message
    late = window(r, T_FAULT + 1.0, DURATION)
    ratio = r.series["rotor_thrust"][late].mean(axis=0) / r.series["rotor_cmd"][late].mean(axis=0)
    assert ratio[1] == pytest.approx(0.7, abs=0.03)          # rotor 2 (PX4 order) gives 70 %
    np.testing.assert_allclose(ratio[[0, 2, 3]], 1.0, atol=0.03)
    before = window(r, 1.0, T_FAULT)
    ratio0 = r.series["rotor_thrust"][before].mean(axis=0) / r.series["rotor_cmd"][before].mean(axis=0)
    np.testing.assert_allclose(ratio0, 1.0, atol=0.03)


def test_a_stuck_joint_stays_where_it_was_while_the_others_swing():
    r = fly({"kind": "joint_stuck", "t_s": T_FAULT, "target": 1})
    w = window(r, T_FAULT + 0.05, DURATION)
    ref = r.series["joint_ref"][w]
    assert np.ptp(ref[:, 1]) == 0.0                            # the reference is held
    assert np.ptp(r.series["joint_pos"][w][:, 1]) < 0.02       # and the joint with it (rad)
    assert np.ptp(ref[:, [0, 2, 3, 4, 5]], axis=0).max() > 0.1  # the others keep swinging
    before = window(r, 0.5, T_FAULT)
    assert np.ptp(r.series["joint_ref"][before][:, 1]) > 0.1    # joint 1 swung before


def test_payload_grab_puts_the_shaker_in_the_gripper_and_release_drops_it():
    grab = fly({"kind": "payload_grab", "t_s": T_FAULT})
    assert grab.status.name == "OK", grab.message
    held = np.array(grab.info["object_grasp_point_final_W"]["shaker"])
    assert np.linalg.norm(held - grab.series["p"][-1]) < 1.0     # near the vehicle, not parked at 10 m
    # The extra weight shows in the thrust needed to hover.
    T = grab.series["T"]
    assert T[window(grab, DURATION - 1.0, DURATION)].mean() > T[window(grab, 1.0, T_FAULT)].mean() + 1.0

    drop = fly({"kind": "payload_release", "t_s": T_FAULT})
    assert drop.status.name == "OK", drop.message
    dropped = np.array(drop.info["object_grasp_point_final_W"]["shaker"])
    assert dropped[2] - drop.series["p"][-1][2] > 1.0           # fallen well below the base (NED z)
    T = drop.series["T"]
    assert T[window(drop, DURATION - 1.0, DURATION)].mean() < T[window(drop, 1.0, T_FAULT)].mean() - 1.0


def test_imu_noise_burst_shakes_the_torque_command_and_is_reproducible():
    a = fly({"kind": "imu_noise", "t_s": T_FAULT, "duration_s": 0.5, "magnitude": 0.3}, seed=3)
    tau = a.series["tau_cmd"]
    burst = np.std(tau[window(a, T_FAULT, T_FAULT + 0.5)], axis=0)
    calm = np.std(tau[window(a, T_FAULT - 0.6, T_FAULT - 0.1)], axis=0)
    assert np.all(burst > 3.0 * calm)
    b = fly({"kind": "imu_noise", "t_s": T_FAULT, "duration_s": 0.5, "magnitude": 0.3}, seed=3)
    np.testing.assert_array_equal(a.series["p"], b.series["p"])  # same seed, same trial


def test_faults_leave_a_trial_without_them_unchanged():
    base = load_scenario("setpoint")
    assert base.faults == ()
    r1 = run_trial(base, "pregme", seed=1, duration_s=1.0)
    r2 = run_trial(dataclasses.replace(base, faults=(make_fault("f", "motor_loss", 2.0),)), "pregme", seed=1,
                   duration_s=1.0)
    np.testing.assert_array_equal(r1.series["p"], r2.series["p"])  # the fault starts after the end


def test_recovery_time_is_measured_from_the_faults_end():
    t = np.arange(0.0, 10.0, 0.01)
    err = np.zeros((t.size, 3))
    err[(t >= 3.0) & (t < 4.2), 1] = 0.2       # out of the band until 4.2 s
    err[(t >= 5.0) & (t < 5.5), 0] = -0.06     # and once more
    assert recovery_time(t, err, 4.0, 0.05) == pytest.approx(1.5)
    assert recovery_time(t, np.zeros_like(err), 4.0, 0.05) == 0.0
    err[-1, 2] = 0.1
    assert recovery_time(t, err, 4.0, 0.05) is None


def test_fault_specs_parse_with_defaults():
    f = parse_fault_spec("motor_loss:8::0.5:3")
    assert f == Fault("motor_loss", 8.0, float("inf"), 0.5, 3)
    assert f.end_s == 8.0
    assert parse_fault_spec("mocap_dropout") == Fault("mocap_dropout", 5.0, 0.5, None, None)
    assert parse_fault_spec("latency_spike:1:0.2:0.3").end_s == pytest.approx(1.2)
    assert parse_fault_spec(f.spec()) == f


def test_a_scenario_file_with_faults_loads(tmp_path):
    text = (load_scenario.__globals__["_scenario_dir"]() / "setpoint.toml").read_text()
    path = tmp_path / "faulty.toml"
    path.write_text(text + '\n[[faults]]\nkind = "joint_stuck"\nt_s = 3.0\ntarget = 4\n'
                    '\n[[faults]]\nkind = "mocap_dropout"\nt_s = 5.0\nduration_s = 0.25\n')
    sc = load_scenario(str(path))
    assert sc.faults == (Fault("joint_stuck", 3.0, float("inf"), None, 4), Fault("mocap_dropout", 5.0, 0.25))


def test_pregme_run_with_a_fault_and_pregme_faults_write_their_results(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", "setpoint", "--controller", "pregme", "--duration", "2", "--out", str(out),
                 "--fault", "mocap_dropout:1:0.3"])
    assert code == 0
    assert "mocap_dropout:1:0.3" in (out / "summary.json").read_text()
    code = main(["faults", "--trials", "1", "--controllers", "pregme", "px4", "--kinds", "mocap_dropout",
                 "--duration", "3", "--at", "1.5", "--out", str(tmp_path / "faults")])
    assert code == 0
    table = (tmp_path / "faults" / "faults.md").read_text()
    assert "| mocap_dropout | pregme | 1 | OK 1 |" in table
    assert "| none | px4 | 1 | OK 1 |" in table
    printed = capsys.readouterr().out
    assert "mocap_dropout" in printed


def test_an_imu_dropout_is_flagged_as_attitude_stale_and_the_vehicle_flies_on():
    r = fly({"kind": "imu_dropout", "t_s": T_FAULT, "duration_s": 0.1})
    assert r.status.name == "OK", r.message
    assert np.all(np.isfinite(r.series["rotor_cmd"][1:]))
    status = np.nan_to_num(r.series["ctrl_status"]).astype(np.int64)
    stale = (status & (1 << 11)) != 0  # attitude_stale
    assert stale[window(r, T_FAULT, T_FAULT + 0.1)].all()
    assert not stale[window(r, 0.5, T_FAULT)].any() and not stale[window(r, T_FAULT + 0.2, DURATION)].any()
    # The command is held while the IMU is out.
    cmd = r.series["rotor_cmd"][window(r, T_FAULT + 0.01, T_FAULT + 0.1)]
    assert np.ptp(cmd, axis=0).max() == 0.0

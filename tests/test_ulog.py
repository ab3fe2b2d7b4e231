"""ULog out: our writer (pregme.sim.ulog) read back with pyulog, the PX4 tools' own parser."""

from __future__ import annotations

import numpy as np
import pytest

pyulog = pytest.importorskip("pyulog")

from pregme.cli import main  # noqa: E402
from pregme.sim import ulog as U  # noqa: E402


def _read(path):
    return pyulog.ULog(str(path))


def test_writer_round_trip(tmp_path):
    path = tmp_path / "w.ulg"
    with U.ULogWriter(path) as w:
        w.info("sys_name", "pregme")
        w.info("ver_sw_release", 0x010203FF)
        w.info("time_ref_utc", -3600)
        w.parameter("MC_ROLL_P", 6.5)
        w.parameter("MAV_TYPE", 2)
        a = w.add_topic("vehicle_attitude", [("uint64_t", "timestamp"), ("float[4]", "q")])
        b = w.add_topic("mine", [("uint64_t", "timestamp"), ("uint8_t", "flag"), ("double", "x"), ("int32_t", "n")])
        for k in range(5):
            w.write(a, timestamp=1000 * k, q=[1.0, 0.1 * k, -0.2, 0.3])
            w.write(b, timestamp=1000 * k + 7, flag=k % 2, x=np.pi * k, n=-k)
        w.log(6, 4000, "done")
        with pytest.raises(RuntimeError):
            w.parameter("TOO_LATE", 1.0)
    u = _read(path)
    assert not u.file_corruption
    assert u.msg_info_dict["sys_name"] == "pregme"
    assert u.msg_info_dict["ver_sw_release"] == 0x010203FF
    assert u.msg_info_dict["time_ref_utc"] == -3600
    assert u.initial_parameters["MC_ROLL_P"] == pytest.approx(6.5)
    assert u.initial_parameters["MAV_TYPE"] == 2 and isinstance(u.initial_parameters["MAV_TYPE"], int)
    d = u.get_dataset("vehicle_attitude").data
    np.testing.assert_array_equal(d["timestamp"], [0, 1000, 2000, 3000, 4000])
    np.testing.assert_array_equal(d["q[1]"], np.float32(0.1 * np.arange(5)))
    m = u.get_dataset("mine").data
    np.testing.assert_array_equal(m["x"], np.pi * np.arange(5))  # doubles stay doubles
    np.testing.assert_array_equal(m["n"], -np.arange(5))
    np.testing.assert_array_equal(m["flag"], [0, 1, 0, 1, 0])
    assert [x.message for x in u.logged_messages] == ["done"]


def test_writer_rejects_a_topic_without_timestamp(tmp_path):
    with U.ULogWriter(tmp_path / "x.ulg") as w, pytest.raises(ValueError, match="timestamp"):
        w.add_topic("bad", [("float", "x")])


def _quat_mul(a, b):
    return U._quat_mul(np.atleast_2d(a), np.atleast_2d(b))


@pytest.fixture(scope="module")
def pregme_trial(tmp_path_factory):
    from pregme.sim.runner import run_trial

    result = run_trial("circle", "pregme", seed=0, duration_s=1.0)
    path = tmp_path_factory.mktemp("ulog") / "trial.ulg"
    U.trial_ulog(result, path)
    return result, _read(path)


PX4_TOPICS = ("vehicle_local_position", "vehicle_attitude", "vehicle_angular_velocity", "trajectory_setpoint",
              "vehicle_attitude_setpoint", "vehicle_thrust_setpoint", "vehicle_torque_setpoint", "actuator_motors")


def test_trial_log_has_px4_topics_and_ours(pregme_trial):
    result, u = pregme_trial
    names = {d.name for d in u.data_list}
    assert set(PX4_TOPICS) | {U.PREGME_TOPIC, "vehicle_status", "vehicle_local_position_groundtruth",
                              "vehicle_attitude_groundtruth"} <= names
    for key in ("sys_name", "ver_hw", "ver_sw", "ver_sw_release", "time_ref_utc", "sys_uuid"):
        assert key in u.msg_info_dict
    assert u.msg_info_dict["pregme_controller"] == "pregme"


def test_px4_helpers_of_pyulog_read_it(pregme_trial):
    """pyulog.px4 (what Flight Review uses): vehicle type, Euler angles from our quaternions."""
    from pyulog.px4 import PX4ULog

    result, u = pregme_trial
    px4 = PX4ULog(u)
    assert px4.get_mav_type() == "Quadrotor"
    px4.add_roll_pitch_yaw()
    att = u.get_dataset("vehicle_attitude").data
    q = result.series["q"]
    yaw = np.arctan2(2 * (q[:, 0] * q[:, 3] + q[:, 1] * q[:, 2]), 1 - 2 * (q[:, 2] ** 2 + q[:, 3] ** 2))
    np.testing.assert_allclose(att["yaw"], yaw, atol=1e-6)
    assert np.all(np.isfinite(u.get_dataset("vehicle_attitude_setpoint").data["roll_d"]))


def test_trial_log_values_and_timestamps_match_the_series(pregme_trial):
    result, u = pregme_trial
    s = result.series
    ts = np.round(s["t"] * 1e6).astype(np.int64)
    f32 = lambda a: np.asarray(a, dtype=np.float32)  # noqa: E731
    lp = u.get_dataset("vehicle_local_position").data
    np.testing.assert_array_equal(lp["timestamp"], ts)
    for i, c in enumerate("xyz"):
        np.testing.assert_array_equal(lp[c], f32(s["p_meas"][:, i]))
        np.testing.assert_array_equal(lp["v" + c], f32(s["v_est"][:, i]))
    gt = u.get_dataset("vehicle_local_position_groundtruth").data
    np.testing.assert_array_equal(gt["z"], f32(s["p"][:, 2]))
    att = u.get_dataset("vehicle_attitude").data
    for i in range(4):
        np.testing.assert_array_equal(att[f"q[{i}]"], f32(s["q"][:, i]))
    av = u.get_dataset("vehicle_angular_velocity").data
    np.testing.assert_array_equal(av["xyz[2]"], f32(s["omega"][:, 2]))
    tr = u.get_dataset("trajectory_setpoint").data
    np.testing.assert_array_equal(tr["position[0]"], f32(s["p_d"][:, 0]))
    np.testing.assert_array_equal(tr["acceleration[1]"], f32(s["a_d"][:, 1]))
    ours = u.get_dataset(U.PREGME_TOPIC).data
    np.testing.assert_array_equal(ours["timestamp"], ts)
    np.testing.assert_array_equal(ours["rho_p[0]"], f32(s["rho_p"][:, 0]))
    np.testing.assert_array_equal(ours["delta_hat_w[1]"], f32(s["delta_hat_w"][:, 1]))
    np.testing.assert_array_equal(ours["delta_w[1]"], f32(s["delta_w"][:, 1]))
    np.testing.assert_array_equal(ours["thrust_cmd_N"], f32(s["T_cmd"]))
    np.testing.assert_array_equal(ours["status_flags"], s["ctrl_status"].astype(np.uint32))


def test_setpoints_are_normalised_as_px4(pregme_trial):
    from pregme.controllers.px4 import control_effectiveness
    from pregme.sim.plant import Plant

    result, u = pregme_trial
    s = result.series
    v = Plant().vehicle_info
    # The unit torque agrees with the px4 adapter's control effectiveness times the (diagonal) inertia.
    inertia = np.diag(np.asarray(v.inertia_base_B))
    np.testing.assert_allclose(U.unit_torque_Nm(v), control_effectiveness(v) * inertia, rtol=1e-5)
    tau = u.get_dataset("vehicle_torque_setpoint").data
    np.testing.assert_allclose(tau["xyz[0]"] * U.unit_torque_Nm(v)[0], s["tau_cmd"][:, 0], rtol=1e-6, atol=1e-9)
    thr = u.get_dataset("vehicle_thrust_setpoint").data
    np.testing.assert_allclose(-thr["xyz[2]"] * 4 * v.thrust_max_N, s["T_cmd"], rtol=1e-6)
    assert np.all(thr["xyz[2]"] < 0)  # NED body z: thrust points up
    mot = u.get_dataset("actuator_motors").data
    np.testing.assert_allclose(mot["control[3]"] * v.thrust_max_N, s["rotor_cmd"][:, 3], rtol=1e-6)
    assert np.all(np.isnan(mot["control[4]"]))


def test_attitude_setpoint_reproduces_the_logged_attitude_error(pregme_trial):
    """q_d from q and q_err: conj(q_d) ⊗ q must give back the controller's q_err vector."""
    result, u = pregme_trial
    sp = u.get_dataset("vehicle_attitude_setpoint").data
    qd = np.column_stack([sp[f"q_d[{i}]"] for i in range(4)]).astype(float)
    q = result.series["q"]
    err = _quat_mul(qd * np.array([1, -1, -1, -1]), q)
    err *= np.sign(err[:, :1])
    np.testing.assert_allclose(err[:, 1:], result.series["q_err_v"], atol=2e-6)


def test_parameters_are_the_controllers(pregme_trial, tmp_path):
    from pregme.control.config import get_preset

    _, u = pregme_trial
    p = u.initial_parameters
    cfg = get_preset("paper")
    assert p["position.K[0]"] == pytest.approx(cfg.position.K[0])
    assert p["attitude.eps[2]"] == pytest.approx(cfg.attitude.eps[2], rel=1e-7)
    assert p["w"] == pytest.approx(cfg.w) and p["eso_compensation"] == 1
    # The px4 baseline carries PX4's own parameter names.
    from pregme.sim.runner import run_trial

    result = run_trial("setpoint", "px4", seed=0, duration_s=0.3)
    path = U.trial_ulog(result, tmp_path / "px4.ulg")
    q = _read(path).initial_parameters
    assert q["MC_ROLLRATE_P"] == pytest.approx(0.15) and q["MPC_XY_P"] == pytest.approx(0.95)
    assert 0.1 <= q["MPC_THR_HOVER"] <= 0.9 and q["PGM_RATE_SCALE_R"] > 0


def test_run_cli_writes_the_ulog(tmp_path, capsys):
    path = tmp_path / "f.ulg"
    assert main(["run", "setpoint", "--controller", "pregme", "--duration", "0.3", "--out", str(tmp_path / "r"),
                 "--ulog", str(path)]) == 0
    u = _read(path)
    assert len(u.get_dataset("vehicle_attitude").data["timestamp"]) >= 30
    assert main(["run", "setpoint", "--controller", "pregme", "--duration", "0.3", "--ulog", "x.csv"]) == 2
    assert "--ulog" in capsys.readouterr().err


def test_stored_trials_get_a_ulog_each(tmp_path):
    from pregme.sim.runner import run_trial

    for seed in (0, 1):
        run_trial("setpoint", "pregme", seed=seed, duration_s=0.2).save(tmp_path / "trials" / f"seed-{seed}")
    assert U.write_stored_ulogs(tmp_path) == 2
    u = _read(tmp_path / "trials" / "seed-1" / "trial.ulg")
    assert u.msg_info_dict["pregme_seed"] == 1


def test_table_ulog_option_writes_every_trial(tmp_path):
    out = tmp_path / "t"
    assert main(["table", "--trials", "1", "--duration", "0.3", "--extra", "--out", str(out), "--ulog",
                 "--workers", "1", "--no-progress"]) == 0
    logs = sorted(out.rglob("trial.ulg"))
    assert len(logs) == len(sorted(out.rglob("series.npz"))) >= 12  # 3 scenarios x the paper's 4 controllers
    assert _read(logs[0]).initial_parameters["MAV_TYPE"] == 2

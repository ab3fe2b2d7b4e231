"""pregme px4-sim against PX4's side of the protocol played by tests/px4_peer.py (pymavlink): the
frames, the message set, rates, units, fields_updated, monotonic time, a lockstep hover, the
offboard sequence, and every link fault (each ends with its named status, keeps the data and
frees the port)."""

from __future__ import annotations

import json
import math
import random
import socket

import numpy as np
import pytest

pytest.importorskip("pymavlink")

from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from pregme.scenarios import load_scenario  # noqa: E402
from pregme.sim import mavlink_frames as mf  # noqa: E402
from pregme.sim.px4_sitl import HIL_SENSOR_FIELDS, Px4SimOptions, fly_px4  # noqa: E402
from pregme.sim.runner import ExitStatus  # noqa: E402
from px4_peer import OffboardEndpoint, Px4Peer  # noqa: E402

START = np.array(load_scenario("setpoint").start_p_W)
HOVER = START + [0.0, 0.0, -0.03]   # the peer's hover point: 3 cm above the stand, inside the settle band


def _vehicle():
    from pregme.sim.plant import Plant

    return Plant(vehicle="paper").vehicle_info


def _port_free(kind, port) -> bool:
    """Nobody listens on it (a server may take it again: SO_REUSEADDR, as ours)."""
    s = socket.socket(socket.AF_INET, kind)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        s.bind(("127.0.0.1", port))
        return True
    except OSError:
        return False
    finally:
        s.close()


def free_instance() -> int:
    """An instance whose simulator (TCP 4560+N) and offboard (UDP 14540+N) ports are free."""
    for _ in range(200):
        n = random.randint(100, 999)
        if _port_free(socket.SOCK_STREAM, 4560 + n) and _port_free(socket.SOCK_DGRAM, 14540 + n):
            return n
    raise RuntimeError("no free PX4 instance ports")


def fly(peer_kw=None, duration_s=0.5, **opt):
    inst = free_instance()
    peer = Px4Peer(4560 + inst, _vehicle(), HOVER, **(peer_kw or {}))
    peer.start()
    kw = dict(instance=inst, offboard=False, settle_s=0.2, connect_timeout_s=20.0, stall_timeout_s=5.0) | opt
    r = fly_px4("setpoint", duration_s=duration_s, options=Px4SimOptions(**kw), perturb=False)
    peer.join(10.0)
    return r, peer, inst


# ---- framing, against pymavlink byte for byte

def test_crc_is_mavlinks_x25():
    rng = np.random.default_rng(0)
    for n in (0, 1, 7, 81, 255):
        data = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
        assert mf.crc_mcrf4xx(data) == mavlink.x25crc(data).crc


def test_packed_frames_are_pymavlinks():
    packer = mf.Packer()
    mav = mavlink.MAVLink(None, srcSystem=packer.sysid, srcComponent=packer.compid)
    cov = [float(i) for i in range(21)]
    cases = [
        (mf.HIL_SENSOR, (123456, 0.1, -0.2, -9.8, 0.01, 0.02, -0.03, 0.2, 0.0, 0.4, 955.0, 0.0, 490.0, 12.0, 7167, 0),
         mavlink.MAVLink_hil_sensor_message(123456, 0.1, -0.2, -9.8, 0.01, 0.02, -0.03, 0.2, 0.0, 0.4, 955.0, 0.0,
                                            490.0, 12.0, 7167, 0)),
        (mf.ODOMETRY, (5, 1.0, 2.0, -3.0, 1.0, 0.0, 0.0, 0.0, *[math.nan] * 6, *cov, *cov, 1, 12, 0, 2, 100),
         mavlink.MAVLink_odometry_message(
             time_usec=5, x=1.0, y=2.0, z=-3.0, q=[1.0, 0.0, 0.0, 0.0], vx=math.nan, vy=math.nan, vz=math.nan,
             rollspeed=math.nan, pitchspeed=math.nan, yawspeed=math.nan, pose_covariance=cov,
             velocity_covariance=cov, frame_id=1, child_frame_id=12, reset_counter=0, estimator_type=2, quality=100)),
        (mf.HIL_STATE_QUATERNION, (9, 1.0, 0.0, 0.0, 0.0, 0.1, 0.2, 0.3, 473977420, 85455940, 490000, 1, -2, 3,
                                   4, 4, -5, 6, -1000),
         mavlink.MAVLink_hil_state_quaternion_message(
             time_usec=9, attitude_quaternion=[1.0, 0.0, 0.0, 0.0], rollspeed=0.1, pitchspeed=0.2, yawspeed=0.3,
             lat=473977420, lon=85455940, alt=490000, vx=1, vy=-2, vz=3, ind_airspeed=4, true_airspeed=4,
             xacc=-5, yacc=6, zacc=-1000)),
    ]
    for d, values, msg in cases:
        mav.seq = packer.seq  # (pymavlink counts its sequence in send(), not in pack())
        assert packer.pack(d, *values) == msg.pack(mav), d.name


def test_parser_reads_pymavlinks_frames_v1_and_v2_split_anywhere():
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    controls = [0.5, 0.25, 0.0, 1.0] + [0.0] * 12
    v2 = mavlink.MAVLink_hil_actuator_controls_message(4000, controls, 129, 1).pack(mav)
    v1 = mavlink.MAVLink_hil_actuator_controls_message(8000, controls, 0, 0).pack(mav, force_mavlink1=True)
    hb = mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 0, 3).pack(mav)
    stream = v2 + hb + v1
    p = mf.Parser()
    got = []
    for i in range(len(stream)):
        got += p.feed(stream[i:i + 1])
    assert [g[0] for g in got] == [93, 0, 93]
    assert got[0][3][0] == 4000 and list(got[0][3][2:6]) == controls[:4] and got[0][3][18] == 129
    assert got[2][3][0] == 8000 and got[2][3][18] == 0


def test_parser_rejects_bad_checksum_and_junk_on_tcp_and_skips_them_on_serial():
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    good = mavlink.MAVLink_hil_actuator_controls_message(4000, [0.5] * 16, 129, 1).pack(mav)
    bad = bytearray(good)
    bad[-1] ^= 0xFF
    with pytest.raises(mf.FrameError, match="checksum"):
        mf.Parser(strict=True).feed(bytes(bad))
    with pytest.raises(mf.FrameError, match="start no MAVLink frame"):
        mf.Parser(strict=True).feed(b"\x00\x01" + good)
    lax = mf.Parser(strict=False)
    got = lax.feed(bytes(bad) + b"\x00\x01" + good)
    assert [g[0] for g in got] == [93] and lax.bad_frames == 1 and lax.junk_bytes >= 2


def test_thrust_from_controls_is_the_vehicles_esc_curve():
    from pregme.controllers.base import motor_thrust_N
    from pregme.sim.plant import Plant
    from pregme.sim.px4_sitl import thrust_from_controls

    c = [-0.5, 0.0, 0.37, 1.2]
    for name in ("paper", "q940"):
        v = Plant(vehicle=name).vehicle_info
        assert np.allclose(thrust_from_controls(c, v.thrust_max_N, v.esc_omega_min_ratio), motor_thrust_N(c, v),
                           rtol=1e-15, atol=0.0)
    assert thrust_from_controls(c, 10.0, 0.15)[2] == pytest.approx(10.0 * (0.15 + 0.85 * 0.37) ** 2)


def test_sensor_messages_rotate_and_place_the_right_way():
    """Yaw 0.5 rad (nose east of north): the north field appears at -0.5 rad in the body; 10 m north
    and 20 m east of home raise latitude and longitude; 5 m up raises altitude, lowers pressure."""
    from pregme.scenarios.sensors import SensorConfig
    from pregme.sim.px4_sitl import HOME_ALT_M, HOME_LAT_DEG, HOME_LON_DEG, SensorStream

    cfg = SensorConfig().replace(gyro_noise_sd_rad_s=0.0, accel_noise_sd_mps2=0.0)
    stream = SensorStream(cfg, np.random.default_rng(0), mf.Packer())
    mav = mavlink.MAVLink(None)
    yaw = 0.5
    q = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    s = mav.parse_buffer(stream.hil_sensor(4000, q, [0.1, -0.2, 0.3], [0.0, 0.0, -9.81], (10.0, 20.0, -5.0)))[0]
    assert s.xmag == pytest.approx(0.21 * math.cos(yaw), abs=0.01) and s.ymag == pytest.approx(-0.21 * math.sin(yaw), abs=0.01)
    assert s.zmag == pytest.approx(0.43, abs=0.01)
    assert (s.xgyro, s.ygyro, s.zgyro) == pytest.approx((0.1, -0.2, 0.3), abs=1e-3)
    assert s.pressure_alt == pytest.approx(HOME_ALT_M + 5.0, abs=0.3)
    low = mav.parse_buffer(stream.hil_sensor(8000, q, [0.0] * 3, [0.0, 0.0, -9.81], (10.0, 20.0, 0.0)))[0]
    assert s.abs_pressure < low.abs_pressure                      # higher up, lower pressure
    st = mav.parse_buffer(stream.state(4000, q, [0.0] * 3, (10.0, 20.0, -5.0), (1.0, -2.0, 0.5), [0.0, 0.0, -9.81]))[0]
    m_per_deg = math.radians(1.0) * 6378137.0
    assert (st.lat * 1e-7 - HOME_LAT_DEG) * m_per_deg == pytest.approx(10.0, abs=0.02)
    assert (st.lon * 1e-7 - HOME_LON_DEG) * m_per_deg * math.cos(math.radians(HOME_LAT_DEG)) == pytest.approx(20.0, abs=0.02)
    assert st.alt == pytest.approx(1000 * (HOME_ALT_M + 5.0), abs=1) and (st.vx, st.vy, st.vz) == (100, -200, 50)
    assert st.zacc == pytest.approx(-1000, abs=1)                 # mG
    w, x, y, z = st.attitude_quaternion
    assert math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)) == pytest.approx(yaw, abs=1e-6)


# ---- one lockstep hover, checked from PX4's side

@pytest.fixture(scope="module")
def hover(tmp_path_factory):
    r, peer, inst = fly(duration_s=1.0)
    out = tmp_path_factory.mktemp("px4")
    r.save(out)
    return r, peer, inst, out


def test_message_set_time_and_rates(hover):
    r, peer, _, _ = hover
    assert peer.error is None and peer.problems == []
    assert set(peer.counts) == {"HIL_SENSOR", "HIL_STATE_QUATERNION", "ODOMETRY"}
    ts = np.array(peer.sensor_times)
    assert ts[0] > 0 and np.all(np.diff(ts) == 4000)          # µs, strictly increasing, 250 Hz
    st = np.diff(peer.state_times)
    assert st.min() >= 5000 and st.max() <= 8000               # the 5 ms interval PX4 asked for
    od = np.diff(peer.odometry_times)
    assert np.median(od) == 10000 and od.min() > 0             # the scenario's 100 Hz mocap, capture times
    assert r.info["messages"]["hil_actuator_controls"] == len(ts)   # one answer per sensor step


def test_units_frames_and_fields(hover):
    r, peer, _, _ = hover
    s = peer.last_sensor
    assert s.fields_updated == HIL_SENSOR_FIELDS == 0b1101111111111 and s.id == 0
    acc = np.array([s.xacc, s.yacc, s.zacc])
    assert s.zacc < -9.0 and abs(np.linalg.norm(acc) - 9.81) < 0.5    # m/s², FRD: specific force up = -z
    assert np.linalg.norm([s.xgyro, s.ygyro, s.zgyro]) < 0.5          # rad/s
    assert abs(np.linalg.norm([s.xmag, s.ymag, s.zmag]) - math.hypot(0.21, 0.43)) < 0.02   # gauss
    assert s.zmag > 0.3                                                # field points down (north hemisphere)
    alt = 488.0 - r.series["p"][-1, 2]
    assert abs(s.pressure_alt - alt) < 0.3
    assert abs(s.abs_pressure - 1013.25 * (1 - 2.25577e-5 * alt) ** 5.25588) < 0.1   # hPa
    o = peer.last_odometry
    assert o.estimator_type == mavlink.MAV_ESTIMATOR_TYPE_VISION
    assert (o.frame_id, o.child_frame_id) == (mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_BODY_FRD)
    assert abs(np.linalg.norm(o.q) - 1.0) < 1e-6 and math.isnan(o.vx) and math.isnan(o.velocity_covariance[0])
    assert np.linalg.norm(np.array([o.x, o.y, o.z]) - r.series["p"][-1]) < 0.02
    p, v, q, w = peer.truth_from_state(peer.state)
    assert np.linalg.norm(p - r.series["p"][-1]) < 0.02 and abs(np.linalg.norm(q) - 1.0) < 1e-6


def test_lockstep_hover_and_recorded_like_run_trial(hover):
    r, _, _, out = hover
    assert r.status is ExitStatus.OK, r.message
    assert r.info["messages"]["trial_start_px4_s"] > r.info["messages"]["released_s"] > 0.0
    t = r.series["t"]
    assert t[0] == 0.0 and abs(t[-1] - 1.0) < 1e-9 and np.allclose(np.diff(t), 0.01)
    err = np.linalg.norm(r.series["err"], axis=1)
    assert err.max() < 0.06 and np.all(np.isfinite(r.series["rotor_cmd"]))   # the peer hovers it 3 cm up
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "OK" and s["controller"] == "px4-sitl" and s["info"]["runner"] == "px4-sitl"
    assert (out / "series.npz").exists() and (out / "pretrial.npz").exists()
    from pyulog import ULog

    ulog = ULog(str(out / "trial.ulg"))
    assert any(d.name == "vehicle_local_position" for d in ulog.data_list)


def test_free_running_over_tcp_and_hitl_over_a_serial_port():
    import os

    r, peer, _ = fly(duration_s=0.3, lockstep=False)
    assert r.status is ExitStatus.OK and not r.info["lockstep"], r.message
    assert peer.problems == [] and r.info["messages"]["hil_actuator_controls"] > 0
    master, slave = os.openpty()
    import tty

    tty.setraw(master)
    tty.setraw(slave)
    peer = Px4Peer(0, _vehicle(), HOVER, pty_fd=master)
    peer.start()
    try:
        r = fly_px4("setpoint", duration_s=0.3, perturb=False, options=Px4SimOptions(
            serial=os.ttyname(slave) + ":921600", offboard=False, settle_s=0.2, stall_timeout_s=5.0))
    finally:
        os.close(slave)   # the peer reads the hang-up and stops
        peer.join(10.0)
        os.close(master)
    assert r.status is ExitStatus.OK, r.message
    assert r.info["link"].endswith(":921600") and peer.problems == [] and peer.counts["HIL_SENSOR"] > 100


def test_scenario_faults_and_events_act_on_the_trial_clock():
    """grab's payload_grab (here at 0.6 s) and a mocap dropout (0.2-0.5 s) act in trial time, though
    the mocap runs on PX4's clock from the start; unsupported kinds are refused in one line."""
    import dataclasses

    from pregme.errors import ConfigError
    from pregme.scenarios.faults import parse_fault_spec

    sc = load_scenario("grab")
    grab = dataclasses.replace(sc.faults[0], t_s=0.6)
    sc = dataclasses.replace(sc, faults=(grab, parse_fault_spec("mocap_dropout:0.2:0.3", 1.0)))
    inst = free_instance()
    peer = Px4Peer(4560 + inst, _vehicle(), np.array(sc.start_p_W) + [0.0, 0.0, -0.03])
    peer.start()
    r = fly_px4(sc, duration_s=1.0, perturb=False,
                options=Px4SimOptions(instance=inst, offboard=False, settle_s=0.2, connect_timeout_s=20.0))
    peer.join(10.0)
    assert r.status is ExitStatus.OK, r.message
    t, held = r.series["t"], r.series["obj_shaker_held"]
    assert held[t < 0.59].max() == 0.0 and held[t > 0.61].min() == 1.0
    stamps = r.series["mocap_stamp"]
    assert np.all((stamps[(t > 0.25) & (t < 0.5)] < 0.2 + 1e-9)) and stamps[-1] > 0.9   # no frame taken in the outage
    assert r.series["fault_active"][(t > 0.3) & (t < 0.45)].min() == 1.0
    with pytest.raises(ConfigError, match="latency_spike"):
        fly_px4(dataclasses.replace(sc, faults=(parse_fault_spec("latency_spike:1:1:0.1", 2.0),)))


# ---- the offboard client, against PX4's offboard link played by the test

def test_offboard_client_arms_switches_and_streams_the_reference():
    inst = free_instance()
    ep = OffboardEndpoint(inst)
    ep.start()
    peer = Px4Peer(4560 + inst, _vehicle(), HOVER, arm_when=lambda: ep.armed)
    peer.start()
    try:
        r = fly_px4("setpoint", duration_s=0.3, perturb=False,
                    options=Px4SimOptions(instance=inst, settle_s=0.2, connect_timeout_s=20.0, stall_timeout_s=5.0))
    finally:
        ep.stop.set()
        peer.join(10.0)
        ep.join(5.0)
    assert r.status is ExitStatus.OK, r.message
    ob = r.info["offboard"]
    assert ob["state"] == "offboard" and ob["heartbeat_s"] <= ob["offboard_s"] <= ob["armed_s"]   # offboard, then arm
    assert any(text.endswith("Ready for takeoff!") for text in ob["statustexts"])
    cmds = [(c.command, c.param1, c.param2) for c in ep.commands]
    assert (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0) in cmds
    assert (mavlink.MAV_CMD_DO_SET_MODE, float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), 6.0) in cmds
    sp = ep.setpoints
    assert all(s.coordinate_frame == mavlink.MAV_FRAME_LOCAL_NED and s.type_mask == 2048 for s in sp)
    ms = np.array([s.time_boot_ms for s in sp])
    assert np.median(np.diff(ms)) == 20                                   # 50 Hz on PX4's clock
    first, last = sp[0], sp[-1]
    assert np.allclose([first.x, first.y, first.z], START + [0, 0, -0.3], atol=1e-6)   # take-off: above the stand
    assert np.allclose([last.x, last.y, last.z], START, atol=1e-6)       # the trial's reference (setpoint: holds)


# ---- faults: each ends with its status, keeps what was recorded, frees the port

@pytest.mark.parametrize("fault, status, words", [
    ("disconnect", ExitStatus.DISCONNECTED, "closed"),
    ("stall", ExitStatus.STALLED, "lockstep stall"),
    ("out_of_order", ExitStatus.BAD_MESSAGE, "out of order"),
    ("nan", ExitStatus.BAD_MESSAGE, "nan"),
    ("garbage", ExitStatus.BAD_MESSAGE, "start no MAVLink frame"),
    ("bad_crc", ExitStatus.BAD_MESSAGE, "checksum"),
])
def test_link_fault_in_the_trial(fault, status, words):
    r, peer, inst = fly({"fault": fault, "fault_at_s": 0.9}, duration_s=1.0, stall_timeout_s=0.3)
    assert r.status is status and words in r.message, r.message
    assert 0 < len(r.series["t"]) < 101 and np.all(np.isfinite(r.series["p"]))   # the trial so far, kept
    assert len(r.pretrial["t_px4"]) > 0
    assert _port_free(socket.SOCK_STREAM, 4560 + inst)


def test_never_armed_no_takeoff_no_peer():
    r, _, inst = fly({"fault": "never_arm"}, arm_timeout_s=0.5)
    assert r.status is ExitStatus.NOT_ARMED and len(r.pretrial["t_px4"]) >= 4 and len(r.series["t"]) == 0
    r, _, _ = fly({"hover": False}, takeoff_timeout_s=0.5)
    assert r.status is ExitStatus.NO_TAKEOFF and "lift off" in r.message
    inst = free_instance()
    r = fly_px4("setpoint", duration_s=0.5, options=Px4SimOptions(instance=inst, offboard=False, connect_timeout_s=0.2))
    assert r.status is ExitStatus.NO_PEER and _port_free(socket.SOCK_STREAM, 4560 + inst)


def test_never_enters_offboard():
    inst = free_instance()
    ep = OffboardEndpoint(inst, refuse_offboard=True)
    ep.start()
    peer = Px4Peer(4560 + inst, _vehicle(), HOVER, arm_when=lambda: ep.armed)
    peer.start()
    try:
        r = fly_px4("setpoint", duration_s=0.5, perturb=False,
                    options=Px4SimOptions(instance=inst, offboard_timeout_s=2.5, connect_timeout_s=20.0))
    finally:
        ep.stop.set()
        peer.join(10.0)
        ep.join(5.0)
    assert r.status is ExitStatus.NO_OFFBOARD and "did not enter offboard" in r.message, r.message
    ob = r.info["offboard"]
    assert ob["heartbeat_s"] is not None and ob["offboard_s"] is None and ob["armed_s"] is None   # never armed outside offboard
    assert _port_free(socket.SOCK_DGRAM, 14540 + inst)


def test_bad_flags_one_line_exit_2(capsys):
    from pregme.cli import main

    for flags, words in ((["--instance", "-1"], "--instance=-1"), (["--stall-timeout", "0"], "--stall-timeout=0"),
                         (["--seed", "-3"], "--seed=-3"), (["--instance", "x"], "'x'"),
                         (["--host", "256.0.0.1", "--no-offboard"], "--host/--instance")):
        try:
            code = main(["px4-sim", "setpoint", *flags])
        except SystemExit as e:  # argparse's own errors
            code = e.code
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and words in err, err


def test_shipped_parameter_files_are_what_the_vehicle_gives():
    from pregme.sim.plant import Plant
    from pregme.sim.px4_params import format_parameters, px4_parameters, shipped_parameters_path

    for name in ("paper", "q940"):
        rows = px4_parameters(name)
        text = shipped_parameters_path(name).read_text()
        assert text.split("\n", 3)[3] == format_parameters(rows, "").split("\n", 3)[3], name  # (title aside)
        p = {n: v for n, v, _ in rows}
        v = Plant(vehicle=name).vehicle_info
        i_ccw = int(np.flatnonzero(v.rotor_spin > 0)[0])
        assert p[f"CA_ROTOR{i_ccw}_KM"] > 0 and p["CA_ROTOR0_PX"] > 0 and p["CA_ROTOR0_PY"] > 0   # rotor 1: front right
        assert p["CA_ROTOR0_CT"] == v.thrust_max_N
        r = v.esc_omega_min_ratio
        if r is not None:   # PX4's (1-f) u + f u^2 is our curve above idle
            f = p["THR_MDL_FAC"]
            u = np.linspace(0, 1, 11)
            ours = (r + (1 - r) * u) ** 2
            assert np.allclose((ours - r * r) / (1 - r * r), (1 - f) * u + f * u * u, atol=1e-6)


def test_table_gets_the_px4_sitl_row(tmp_path, monkeypatch, capsys):
    """`pregme table --px4-sitl` stores the row's trials beside the others and tables them (PX4's
    trials replaced by the synthetic ones here: the row's plumbing, not PX4)."""
    from pregme.cli import main
    from pregme.experiments import px4_row
    from pregme.experiments.synthetic import synthetic_trial

    monkeypatch.setattr(px4_row.Px4SitlTrial, "__call__", lambda self, spec: synthetic_trial(spec))
    code = main(["table", "--synthetic", "--trials", "1", "--extra", "--no-progress", "--backend", "serial",
                 "--px4-sitl", "--out", str(tmp_path)])
    assert code == 0
    md = (tmp_path / "table1.md").read_text()
    for scenario in ("setpoint", "circle", "figure8"):   # a row in every Table I scenario
        assert any(line.startswith(f"| {scenario}") and "| px4-sitl |" in line for line in md.splitlines())
    assert (tmp_path / "trials" / "setpoint" / "px4-sitl" / "seed-000000" / "record.json").exists()

"""ULog in: pregme replay of our PX4 port against the three real PX4 logs in shared/data/px4-ulog.

Thresholds, from what the logs contain (docs/px4-logs.md, "PX4 logs in and out"):

* Rate loop with the firmware's own integrator (rate_ctrl_status, logged at 5 Hz and interpolated):
  P, D and feed-forward are then the whole difference. Correlation >= 0.97 and RMS difference
  <= 0.3 of the signal on every axis (measured 0.974..0.998, 0.04..0.23; the worst is v1.15's yaw,
  whose torque is ~1e-3 and whose difference sits at one short setpoint spike at 0.88 s).
* Rate loop open-loop (our integrator from 0 at the log's start): the mixer's saturation flags,
  which stop PX4's integrator, are not logged, so ours integrates on where the firmware's stopped
  (v1.11's yaw, a motor at its minimum from 2.8 s). Correlation >= 0.9 (measured 0.942..0.999).
* Attitude loop (v1.9+ logs): correlation >= 0.9 on every axis (measured 0.928..0.997); the
  attitude setpoint is logged at 10-20 Hz and interpolated, which shifts steps by up to half a
  period, and v1.15's yaw rate setpoint is ~0.002 rad/s (samples next to an estimator attitude
  reset left out: with them, -0.33).
* No lag beyond one logging period on the rate loop (|lag| <= 20 ms).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pyulog")

from pregme.cli import main  # noqa: E402
from pregme.experiments import replay as R  # noqa: E402
from pregme.sim.ulog import ULogWriter  # noqa: E402

LOGS = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "px4-ulog"
NAMES = ("sample.ulg", "sample_log_small.ulg", "sample_px4_events.ulg")


def _log(name: str) -> Path:
    path = LOGS / name
    if not path.is_file():
        pytest.skip(f"real PX4 logs not found at {LOGS} (shared/ beside the clone)")
    return path


@pytest.fixture(scope="module")
def replays():
    return {n: R.replay(_log(n)) for n in NAMES}


def test_axis_agreement_finds_a_known_lag():
    t = np.arange(2000) * 0.004
    fw = np.sin(2 * np.pi * 1.3 * t) + 0.3 * np.sin(2 * np.pi * 7 * t)
    late = np.roll(fw, 5)
    late[:5] = fw[0]
    m = R.axis_agreement(fw, late, 0.004)
    assert m["lag_ms"] == pytest.approx(20.0)
    assert R.axis_agreement(fw, fw, 0.004) == pytest.approx({"samples": 2000, "correlation": 1.0, "rms_rel": 0.0,
                                                            "lag_ms": 0.0, "rms_firmware": np.sqrt(np.mean(fw ** 2)),
                                                            "verdict": "compared"})
    assert R.axis_agreement(fw, -fw, 0.004)["correlation"] == pytest.approx(-1.0)
    assert R.axis_agreement(fw, 2 * fw, 0.004)["rms_rel"] == pytest.approx(1.0)


@pytest.mark.parametrize("name", NAMES)
def test_rate_loop_agrees_with_the_firmware(replays, name):
    summary, _ = replays[name]
    rate = summary["rate_loop"]
    for axis in R.AXES:
        ol = rate["open_loop"][axis]
        assert ol["correlation"] >= 0.9, (name, axis, ol)
        assert abs(ol["lag_ms"]) <= 20.0, (name, axis, ol)
    if "logged_integral" in rate:  # logs with rate_ctrl_status
        for axis in R.AXES:
            m = rate["logged_integral"][axis]
            assert m["correlation"] >= 0.97 and m["rms_rel"] <= 0.3, (name, axis, m)
    else:  # the oldest log: integrator frozen throughout (thrust 0), so open loop is the whole law
        for axis in R.AXES:
            assert rate["open_loop"][axis]["rms_rel"] <= 0.15, (name, axis)


@pytest.mark.parametrize("name", NAMES[1:])
def test_attitude_loop_agrees_with_the_firmware(replays, name):
    summary, loops = replays[name]
    att = summary["attitude_loop"]["agreement"]
    for axis in R.AXES:
        assert att[axis]["correlation"] >= 0.9, (name, axis, att[axis])
    if name == "sample_px4_events.ulg":  # the estimator's heading reset at 0.88 s is left out
        assert summary["attitude_loop"]["info"]["samples_left_out_near_attitude_resets"] > 0


def test_oldest_log_skips_the_attitude_loop(replays):
    summary, _ = replays["sample.ulg"]
    assert "MC_YAW_WEIGHT" in summary["attitude_loop"]["info"]["skipped"]


def test_gains_come_from_the_log(replays):
    summary, _ = replays["sample_px4_events.ulg"]
    gains = summary["rate_loop"]["info"]["gains"]
    assert gains["p"][0] == pytest.approx(1.05 * 0.15, rel=1e-6)  # MC_ROLLRATE_K = 1.05 in this log
    assert summary["rate_loop"]["info"]["output"].startswith("vehicle_torque_setpoint")
    small = replays["sample_log_small.ulg"][0]["rate_loop"]["info"]
    assert small["output"].startswith("actuator_controls_0")
    assert "maybe_landed" in small["integrator_runs_when"]  # PX4 holds its integrator on it too
    assert small["parameters"]["not_modelled_and_active"] == {"MC_AIRMODE": 1}


def test_cli_writes_json_and_figure(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["replay", str(_log("sample_px4_events.ulg")), "--controller", "px4", "--out", str(out)]) == 0
    assert (out / "replay.json").is_file() and (out / "replay.png").stat().st_size > 10_000
    assert "rate loop" in capsys.readouterr().out


def _expect_exit_2(capsys, argv, words):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in err, err


def test_truncated_log_exits_2(tmp_path, capsys):
    src = _log("sample_log_small.ulg").read_bytes()
    cut = tmp_path / "cut.ulg"
    cut.write_bytes(src[: len(src) // 2 + 7])
    _expect_exit_2(capsys, ["replay", str(cut)], ["truncated"])
    tiny = tmp_path / "tiny.ulg"
    tiny.write_bytes(src[:10])
    _expect_exit_2(capsys, ["replay", str(tiny)], ["not a readable ULog"])
    _expect_exit_2(capsys, ["replay", str(tmp_path / "absent.ulg")], ["no such file"])


def _synthetic(path: Path, mav_type: int, topics: bool) -> Path:
    with ULogWriter(path) as w:
        w.info("sys_name", "PX4")
        w.parameter("MAV_TYPE", mav_type)
        att = w.add_topic("vehicle_attitude", [("uint64_t", "timestamp"), ("float[4]", "q")])
        ids = []
        if topics:
            ids.append(w.add_topic("vehicle_rates_setpoint", [("uint64_t", "timestamp"), ("float", "roll"),
                                                               ("float", "pitch"), ("float", "yaw")]))
            ids.append(w.add_topic("vehicle_angular_velocity", [("uint64_t", "timestamp"),
                                                                 ("uint64_t", "timestamp_sample"), ("float[3]", "xyz")]))
            ids.append(w.add_topic("vehicle_torque_setpoint", [("uint64_t", "timestamp"),
                                                                ("uint64_t", "timestamp_sample"), ("float[3]", "xyz")]))
        for k in range(50):
            t = 1000 + 4000 * k
            w.write(att, timestamp=t, q=[1, 0, 0, 0])
            if topics:
                w.write(ids[0], timestamp=t, roll=0.0, pitch=0.0, yaw=0.0)
                w.write(ids[1], timestamp=t, timestamp_sample=t, xyz=[0.1, 0, 0])
                w.write(ids[2], timestamp=t, timestamp_sample=t, xyz=[0.0, 0, 0])
    return path


def test_fixed_wing_log_exits_2(tmp_path, capsys):
    _expect_exit_2(capsys, ["replay", str(_synthetic(tmp_path / "fw.ulg", 1, True))], ["fixed-wing", "MAV_TYPE=1"])


def test_log_without_the_topics_exits_2(tmp_path, capsys):
    _expect_exit_2(capsys, ["replay", str(_synthetic(tmp_path / "bare.ulg", 2, False))], ["no torque output"])


def test_synthetic_multicopter_log_replays(tmp_path):
    """A log our writer makes with the needed topics replays: P alone on a constant rate error."""
    summary, loops = R.replay(_synthetic(tmp_path / "mc.ulg", 2, True))
    ours = loops[0].ours
    # rate 0.1 rad/s (float32 in the log), setpoint 0, no land detector and thrust 0: the integrator
    # is frozen (the older firmware's rule), so u = -MC_ROLLRATE_P (default 0.15) · 0.1.
    np.testing.assert_allclose(ours[:, 0], -0.15 * float(np.float32(0.1)), rtol=1e-12)


def test_only_px4_can_be_replayed(capsys):
    _expect_exit_2(capsys, ["replay", str(_log("sample.ulg")), "--controller", "pregme"], ["--controller"])


def test_a_segment_that_cannot_be_compared_says_why_and_gives_no_correlation():
    t = np.arange(400) * 0.004
    fw = np.column_stack([np.sin(t), np.cos(t), 0.01 * np.sin(3 * t)])
    noisy = fw + 0.3 * np.random.default_rng(0).standard_normal(fw.shape)
    small = 0.003 * fw  # the SITL log that never left the ground: output rms 0.003 of the torque's full scale
    on_ground = R.LoopComparison("rate loop", t, small, noisy * 0.003, landed=np.ones(len(t), bool),
                                 ground_floor=R.RATE_GROUND_FLOOR)
    m = on_ground.metrics(0.004)
    assert all(m[a]["verdict"] == "landed, at the noise floor" and math.isnan(m[a]["correlation"]) for a in R.AXES)
    bench = R.LoopComparison("rate loop", t, fw, fw, landed=np.ones(len(t), bool), ground_floor=R.RATE_GROUND_FLOOR)
    assert bench.metrics(0.004)["roll"]["verdict"] == "compared"  # a bench log moved by hand: a real signal
    flying = R.LoopComparison("rate loop", t, fw, fw, landed=np.zeros(len(t), bool)).metrics(0.004)
    assert all(flying[a]["verdict"] == "compared" and flying[a]["correlation"] == pytest.approx(1.0) for a in R.AXES)
    short = R.axis_agreement(fw[:20, 0], fw[:20, 0], 0.004)
    assert short["verdict"] == "too few samples" and math.isnan(short["correlation"])
    flat = R.axis_agreement(np.full(400, 0.003), fw[:, 0], 0.004)
    assert flat["verdict"] == "at the noise floor" and math.isnan(flat["correlation"])
    summary = {"log": "x.ulg", "px4": "v1.13", "hardware": "SITL", "vehicle": "quad", "duration_s": 1.6,
               "rate_loop": {"info": {}, "open_loop": m}, "attitude_loop": {"info": {}}}
    line = R.format_summary(summary).splitlines()[1]
    assert "roll: landed, at the noise floor, no correlation" in line and "r=" not in line

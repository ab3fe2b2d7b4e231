"""The compiled trial loop (pregme.sim.compiled, cpp/sim/) flies the same trial as the Python runner.

Every scenario x every C++ controller on a short flight through both runners, every series compared:
bit-identical, except the recorded-only series that the Python runner computes with small numpy
matrix products (``BLAS_SERIES``): numpy hands those to OpenBLAS, whose kernels (picked at run time
for the CPU) sum in their own order with fused multiply-adds, while the compiled loop sums in index
order. They never feed back into the flight, so they differ by rounding only: a few ULP of their
scale (measured: at most 1.4e-14 on T_cmd ~ 80 N, 1e-14 on delta_w ~ 10 rad/s²), checked here at
1e-12 relative + 1e-12 absolute. The full-length comparison is benchmarks/sim_runner_equivalence.py.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pregme.errors import ConfigError
from pregme.scenarios import Event, load_scenario
from pregme.sim import compiled
from pregme.scenarios.faults import parse_fault_spec
from pregme.sim.runner import ExitStatus, run_trial

SCENARIOS = ("setpoint", "circle", "figure8", "staff", "mixology", "cart")
CPP_CONTROLLERS = ("pregme", "pregme-checked", "baseline-2", "baseline-3", "gme-linear", "px4", "indi",
                   "pregme-flight", "pregme-flight-latest")
#: Recorded only, from numpy matrix products in the Python runner (see the module docstring).
BLAS_SERIES = {"tau", "delta_w", "ee_vel_rel", "ee_acc_rel", "T_cmd", "tau_cmd"}
SHORT_S = 0.3

_sim, _why = compiled._module()
pytestmark = pytest.mark.skipif(_sim is None, reason=f"compiled runner unavailable: {_why}")


def _both(scenario, controller, **kw):
    a = run_trial(scenario, controller, runner="python", **kw)
    b = run_trial(scenario, controller, runner="compiled", **kw)
    assert a.info.pop("runner") == "python" and b.info.pop("runner") == "compiled"
    return a, b


def assert_same_trial(a, b):
    assert (a.status, a.message, a.sim_time_s) == (b.status, b.message, b.sim_time_s)
    assert a.info == b.info
    assert a.series.keys() == b.series.keys()
    for key, x in a.series.items():
        y = b.series[key]
        assert x.shape == y.shape, key
        if key in BLAS_SERIES:
            np.testing.assert_allclose(y, x, rtol=1e-12, atol=1e-12, err_msg=key)
        else:
            assert np.array_equal(x, y, equal_nan=True), f"{key} differs: max {np.nanmax(np.abs(x - y))}"
    for key, x in a.metrics.items():
        y = b.metrics[key]
        if isinstance(x, float):
            assert y == pytest.approx(x, rel=1e-9, abs=1e-12, nan_ok=True), key
        else:
            assert x == y, key


@pytest.mark.parametrize("controller", CPP_CONTROLLERS)
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_every_scenario_and_cpp_controller_flies_the_same_in_both_runners(scenario, controller):
    a, b = _both(scenario, controller, seed=2, duration_s=SHORT_S)
    assert a.status is ExitStatus.OK
    assert len(a.series["t"]) == round(SHORT_S * 100) + 1
    assert_same_trial(a, b)


def test_the_default_runner_is_the_compiled_one_for_cpp_controllers():
    r = run_trial("circle", "pregme", seed=0, duration_s=0.05)
    assert r.info["runner"] == "compiled" and "runner_note" not in r.info


@pytest.mark.parametrize("controller", ["pregme", "px4"])
def test_the_q940_vehicle_flies_the_same(controller):
    # ESC curve and an asymmetric motor lag written into the model at each command
    assert_same_trial(*_both("figure8", controller, seed=1, duration_s=SHORT_S, vehicle="q940"))


def test_sensor_outage_rates_and_record_rate_fly_the_same():
    sc = load_scenario("circle")
    sensors = sc.sensors.replace(mocap_outages=((0.05, 0.2),), imu_rate_hz=500.0, mocap_drop_prob=0.3)
    a, b = _both(sc, "indi", seed=4, duration_s=SHORT_S, sensors=sensors, record_hz=50.0)
    assert a.info["mocap_dropped"] > 15  # the outage and the drops happened
    assert_same_trial(a, b)


def test_scripted_release_and_grasp_fly_the_same():
    # the staff is held from the start: let go, then take it back 10 ms later (a few mm away)
    sc = load_scenario("staff")
    sc = dataclasses.replace(sc, events=(Event(0.1, "release"), Event(0.11, "attach", "staff")))
    a, b = _both(sc, "pregme", seed=0, duration_s=SHORT_S)
    held = a.series["obj_staff_held"]
    assert held[0] == 1.0 and held[10] == 1.0 and held[11] == 0.0 and held[12] == 1.0
    assert_same_trial(a, b)


@pytest.mark.parametrize("fault, controller", [
    ("mocap_dropout:0.1:0.1", "pregme"), ("latency_spike:0.1:0.2:0.1", "px4"), ("imu_noise:0.1:0.1:0.3", "indi"),
    ("imu_dropout:0.1:0.05", "pregme-flight"), ("motor_loss:0.1:inf:0.3:2", "pregme-checked"),
    ("joint_stuck:0.1:inf::3", "px4"), ("payload_release:0.1", "indi"), ("payload_grab:0.1::0.5", "pregme"),
])
def test_faults_in_flight_fly_the_same(fault, controller):
    scenario = "circle" if fault.startswith("payload_grab") else "staff" if "release" in fault else "figure8"
    sc = dataclasses.replace(load_scenario(scenario), faults=(parse_fault_spec(fault),))
    a, b = _both(sc, controller, seed=1, duration_s=SHORT_S)
    active = a.series["fault_active"]
    assert active[5] == 0.0 and active[12] == (0.0 if fault.startswith("payload") else 1.0)  # on from 0.1 s
    if fault.startswith("joint_stuck"):  # joint 3's reference held from the tick at 0.1 s on
        ref = a.series["joint_ref"][:, 3]
        assert ref[11] != ref[5] and np.all(ref[12:] == ref[12])
    if fault.startswith("payload"):  # held until / from the tick at 0.1 s (the sample at 0.1 s sees it)
        held = a.series["obj_staff_held" if "release" in fault else "obj_shaker_held"]
        assert list(held[8:12]) == ([1.0, 1.0, 0.0, 0.0] if "release" in fault else [0.0, 0.0, 1.0, 1.0])
    assert_same_trial(a, b)


def test_two_joint_stuck_faults_on_one_joint_fly_the_same():
    # the second one, inactive, lets go of the joint each tick the first one holds it again
    faults = (parse_fault_spec("joint_stuck:0.1:inf::2"), parse_fault_spec("joint_stuck:0.2:0.05::2"))
    sc = dataclasses.replace(load_scenario("figure8"), faults=faults)
    assert_same_trial(*_both(sc, "pregme", seed=3, duration_s=SHORT_S))


def test_a_grasp_that_finds_nothing_stops_both_runners_alike():
    sc = load_scenario("mixology")  # the shaker waits on the table, far from the gripper at 0.1 s
    sc = dataclasses.replace(sc, events=(Event(0.1, "attach", "shaker"),))
    a, b = _both(sc, "px4", seed=0, duration_s=SHORT_S)
    assert a.status is ExitStatus.DIVERGED and "attach at t=0.1 s failed" in a.message
    assert_same_trial(a, b)


@pytest.mark.parametrize("limits, status, words", [
    ({"flyaway_err_m": 0.005}, ExitStatus.FLYAWAY, "m from the reference"),
    ({"crash_height_m": 2.6}, ExitStatus.CRASHED, "m above the ground"),
    ({"max_tilt_deg": 0.05}, ExitStatus.DIVERGED, "tilt beyond 0.05 deg"),
    ({"max_rate_rad_s": 0.02}, ExitStatus.DIVERGED, "body rate"),
])
def test_a_failing_trial_returns_the_same_status_and_message(limits, status, words):
    sc = load_scenario("setpoint")
    sc = dataclasses.replace(sc, limits=dataclasses.replace(sc.limits, **limits))
    a, b = _both(sc, "pregme-flight", seed=5, duration_s=1.0)
    assert a.status is status and words in a.message and a.sim_time_s < 1.0
    assert_same_trial(a, b)


def test_an_unknown_controller_name_gives_the_same_one_line_error():
    errors = []
    for runner in ("python", "compiled"):
        with pytest.raises(ConfigError) as err:
            run_trial("circle", "no-such-controller", seed=0, duration_s=0.1, runner=runner)
        errors.append(str(err.value))
    assert errors[0] == errors[1] and "\n" not in errors[0] and "valid:" in errors[0]


def test_a_model_without_the_expected_sites_gives_the_same_error(monkeypatch):
    from pregme.sim import model_builder

    build = model_builder.build_xml

    def without_ee(*args, **kwargs):
        xml, assets = build(*args, **kwargs)
        return xml, {k: v.replace(b'name="ee"', b'name="not_ee"') for k, v in assets.items()}

    monkeypatch.setattr(model_builder, "build_xml", without_ee)
    errors = []
    for runner in ("python", "compiled"):
        with pytest.raises(Exception) as err:
            run_trial("circle", "pregme", seed=0, duration_s=0.1, runner=runner)
        errors.append((type(err.value), str(err.value)))
    assert errors[0] == errors[1] and "ee" in errors[0][1]


def test_nan_in_a_pre_drawn_stream_is_refused_in_one_line(monkeypatch):
    take = compiled._take_rows

    def poisoned(normals, n):
        rows = take(normals, n)
        if rows.size:
            rows[7] = np.nan
        return rows

    monkeypatch.setattr(compiled, "_take_rows", poisoned)
    with pytest.raises(ConfigError, match=r"^imu_rows\[7\]=nan: a pre-drawn random stream must be finite$"):
        run_trial("circle", "pregme", seed=0, duration_s=0.1, runner="compiled")


def test_a_bad_runner_name_is_refused():
    with pytest.raises(ConfigError, match=r"runner='fast' is not valid; valid: auto, compiled, python"):
        run_trial("circle", "pregme", seed=0, duration_s=0.1, runner="fast")


def test_what_the_compiled_runner_does_not_fly_goes_to_the_python_runner():
    from hover_controller import HoverController
    from pregme.sim.plant import Plant

    ctrl = HoverController(Plant().vehicle_info)
    with pytest.raises(ConfigError, match="runner='compiled' cannot fly this trial: controller 'test-hover'"):
        run_trial("circle", ctrl, seed=0, duration_s=0.1, runner="compiled")
    r = run_trial("circle", ctrl, seed=0, duration_s=0.1)
    assert r.info["runner"] == "python" and "not one of the C++ controllers" in r.info["runner_note"]


def test_a_module_built_for_another_mujoco_is_not_used(monkeypatch):
    monkeypatch.setattr(_sim, "mujoco_version", lambda: 3_000_000)  # 3.0.0 in the 3.5+ numbering
    r = run_trial("circle", "pregme", seed=0, duration_s=0.05)
    assert r.info["runner"] == "python"
    assert r.info["runner_note"].startswith("pregme._sim was built against MuJoCo 3.0.0 but ")


def test_the_threads_backend_stores_the_same_trials_and_resumes(tmp_path):
    from pregme.experiments.sweep import make_specs, run_sweep

    specs = make_specs(["circle"], ["pregme", "px4"], 2, duration_s=0.1)
    serial = run_sweep(specs, tmp_path / "serial", backend="serial", progress=False)
    threads = run_sweep(specs, tmp_path / "threads", backend="threads", workers=2, progress=False)
    assert [r["metrics"] for r in threads] == [r["metrics"] for r in serial]
    assert all(r["status"] == "OK" for r in threads)
    stamp = {r["key"]: (tmp_path / "threads" / "trials" / r["key"] / "record.json").stat().st_mtime_ns
             for r in threads}
    again = run_sweep(specs, tmp_path / "threads", backend="threads", workers=2, progress=False)
    assert [r["key"] for r in again] == [s.key for s in specs]
    assert all((tmp_path / "threads" / "trials" / k / "record.json").stat().st_mtime_ns == v
               for k, v in stamp.items())  # resumed: nothing flown again

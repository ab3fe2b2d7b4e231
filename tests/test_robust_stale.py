"""Stale and invalid measurements through the Python API and the Controller adapters: the observers
freeze, the last valid estimate is held, the status shows it, the command stays finite."""

from __future__ import annotations

import numpy as np
import pytest

from pregme.control import PreGMEController, get_preset, status_names
from pregme.controllers.base import Reference, SensorData
from pregme.controllers.registry import make_controller
from pregme.errors import ConfigError
from reference_pregme import paper_like_vehicle

VEHICLE = paper_like_vehicle()
DT = 1.0 / 250.0
HOVER_P = np.array([0.0, 0.0, -1.5])


def sensors(t, p, v=(0.0, 0.0, 0.0), *, stamp=None, mocap_new=True, mocap_valid=True, imu_valid=True,
            q=(1.0, 0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0)):
    return SensorData(t=t, p_W=np.asarray(p, float), v_W=np.asarray(v, float), q_WB=np.asarray(q, float),
                      omega_B=np.asarray(omega, float), accel_B=np.array([0.0, 0.0, -9.81]),
                      joint_pos=np.zeros(6), joint_vel=np.zeros(6), mocap_stamp=t if stamp is None else stamp,
                      mocap_new=mocap_new, mocap_valid=mocap_valid, imu_valid=imu_valid)


def warm(name="pregme-checked"):
    """An adapter after 0.4 s of a slowly creeping velocity (non-zero estimates)."""
    ctrl = make_controller(name, VEHICLE)
    ref = Reference(p_W=HOVER_P.copy())
    ctrl.reset(sensors(0.0, HOVER_P), ref)
    t = 0.0
    for k in range(1, 101):
        t = k * DT
        ctrl.update(sensors(t, HOVER_P, v=(0.003 * k, -0.002 * k, 0.0), omega=(0.001 * k, 0, 0),
                            mocap_new=k % 2 == 0), ref, DT)
    return ctrl, ref, t


@pytest.mark.parametrize("name", ["pregme", "pregme-checked", "baseline-2", "baseline-3", "gme-linear"])
def test_invalid_mocap_freezes_the_position_observer_and_raises_the_flag(name):
    ctrl, ref, t = warm(name)
    held = ctrl._ctrl.diagnostics()
    for k in range(1, 126):  # 0.5 s of dropout; the runner keeps the last (old) sample in p_W
        cmd = ctrl.update(sensors(t + k * DT, [np.nan, 1e308, -np.inf], v=(np.nan, 0, 0), stamp=t,
                                  mocap_valid=False), ref, DT)
        assert np.all(np.isfinite(cmd.rotor_thrust_N))
        names = status_names(cmd.log["status"])
        assert "position_stale" in names and "invalid_input" not in names
    now = ctrl._ctrl.diagnostics()
    np.testing.assert_array_equal(now["delta_hat_v"], held["delta_hat_v"])
    np.testing.assert_array_equal(now["R_d"], held["R_d"])
    assert now["thrust_cmd"] == held["thrust_cmd"]
    # Back: the flag drops and the estimate is continuous (re-based, not jumped).
    back = ctrl.update(sensors(t + 126 * DT, HOVER_P + [0.05, 0, 0], v=(0.3, 0.0, 0.0)), ref, DT)
    assert "position_stale" not in status_names(back.log["status"])
    np.testing.assert_allclose(ctrl._ctrl.diagnostics()["delta_hat_v"], held["delta_hat_v"], atol=1e-12)


def test_an_old_sample_is_stale_even_when_marked_valid():
    cfg = get_preset("tuned")
    ctrl, ref, t = warm()
    age = cfg.max_position_age_s
    fresh = ctrl.update(sensors(t + DT, HOVER_P, stamp=t + DT - 0.5 * age), ref, DT)
    old = ctrl.update(sensors(t + 2 * DT, HOVER_P, stamp=t + 2 * DT - 1.5 * age), ref, DT)
    assert "position_stale" not in status_names(fresh.log["status"])
    assert "position_stale" in status_names(old.log["status"])


def test_invalid_imu_holds_the_command_and_says_so():
    ctrl, ref, t = warm()
    before = ctrl.update(sensors(t + DT, HOVER_P), ref, DT)
    for k in range(2, 12):
        cmd = ctrl.update(sensors(t + k * DT, HOVER_P, q=(np.nan, 0, 0, 0), omega=(np.inf, 0, 0), imu_valid=False),
                          ref, DT)
        np.testing.assert_array_equal(cmd.rotor_thrust_N, before.rotor_thrust_N)
        assert "attitude_stale" in status_names(cmd.log["status"])


def test_the_checked_api_accepts_nan_in_a_measurement_marked_stale():
    c = PreGMEController(VEHICLE, "paper")
    z = np.zeros(3)
    c.reset(HOVER_P, z, [1, 0, 0, 0], z, HOVER_P)
    out = c.update([np.nan] * 3, [np.nan] * 3, [1, 0, 0, 0], z, HOVER_P, dt=DT, position_valid=False)
    assert "position_stale" in status_names(out.status) and np.all(np.isfinite(out.rotor_thrust))
    with pytest.raises(ValueError, match="p_W"):  # but not in one marked valid
        c.update([np.nan] * 3, z, [1, 0, 0, 0], z, HOVER_P, dt=DT)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), 11.0, "soon"])
def test_max_position_age_is_validated(bad):
    with pytest.raises(ConfigError, match="max_position_age_s"):
        get_preset("paper").replace(max_position_age_s=bad)

"""The PX4 cascade's and INDI's linearised discrete-time loops (pregme.controllers.peer_margins)
against the real C++ controllers flown on the rigid-body plant (pregme.sim.rigid_body), which is
not the model: RK4 on the nonlinear rigid body, quaternions, the full mixer and allocation.

1. Trajectories: a roll-rate kick (horizontal y: position, attitude and rate loops), a yaw-rate
   kick and a 5 cm vertical step, each controller at its own rates (PX4 1 kHz rate loop, 250 Hz
   attitude, position on each 100 Hz sample; INDI 500 Hz), the linear model from the same initial
   state (its filters at the steady state the controllers' reset gives). Measured largest
   difference over 2-3 s, relative to the response's peak: roll 0.36 % (PX4) and 0.20 % (INDI),
   yaw 0.03 % and 0.01 %, vertical 3e-7 and 7e-7.
2. Cross-validation grid, as for PreGME (tests/test_checker_cross_validation.py): PX4 rate-loop
   gain MC_ROLLRATE_K = MC_PITCHRATE_K in {0.5, 1, 2.5} x motor lag {0, 50, 100, 150} ms, its rate
   loop at 500 Hz (a rate PX4 runs, half the cost of the default 1 kHz, which test 1 covers); INDI
   K_att x s², K_rate x s for s in {0.5, 1, 2.5} x the same lags (the controller told 50 ms).
   Verdicts: the linear model's (spectral radius < 1, every axis) and the simulation's
   (:func:`~pregme.sim.rigid_body.kick_response_stable` after a 0.3 rad/s roll-rate kick, 4 s: at 3 s
   PX4's slowest stable mode, the position loop's, 0.81 a second, is still above the verdict's
   bounds at K 0.5 without lag: 1 disagreement).
   Measured: 0 disagreements of 12 for each (PX4: 3 unstable; INDI: 6 unstable).
"""

import numpy as np
import pytest

from pregme.control import Timing
from pregme.control.margins import LOOPS
from pregme.controllers.indi import default_gains
from pregme.controllers.peer_margins import (analyse_controller_margins, analyse_peer_margins, peer_axis_models,
                                             peer_is_stable)
from pregme.errors import ConfigError
from pregme.sim.rigid_body import fly, kick_response_stable, vehicle_info

VEH = vehicle_info("paper")
RATE_HZ = {"px4": 1000.0, "indi": 500.0}
KICK = 0.3            # rad/s: tilts well above PX4's limitTilt corner case (3.5e-4 rad)
LAGS = (0.0, 0.05, 0.1, 0.15)
SCALES = (0.5, 1.0, 2.5)
GRID_DISAGREEMENTS = {"px4": 0, "indi": 0}   # measured (module docstring)
GRID_PX4_RATE_HZ = 500.0   # the grid's PX4 rate loop (a rate PX4 runs; half the flight cost of 1 kHz)
GRID_FLIGHT_S = 4.0   # the verdict's windows 2 s apart: PX4's slowest stable mode decays by only 0.81 a second


def _filters_at(controller, w):
    """The linear model's filter rows at the steady state of a gyro reading w (the cores' reset)."""
    prefix = "g" if controller == "px4" else "w"
    rows = {prefix + s: w for s in ("x1", "x2", "y1", "y2")}
    rows["gprev" if controller == "px4" else "wprev"] = w
    return rows


def _fly(controller, **kw):
    hz = kw.pop("rate_hz", RATE_HZ[controller])
    return fly(controller, VEH, attitude_hz=hz, physics_dt=1.0 / hz, hold_position=True, **kw)


@pytest.mark.parametrize("controller", ["px4", "indi"])
def test_linear_models_fly_as_the_controllers_on_the_rigid_body(controller):
    models = peer_axis_models(controller, VEH, Timing())
    # roll kick: the y position loop, the roll attitude and rate loops
    f = _fly(controller, duration_s=3.0, initial_omega_B=(KICK, 0.0, 0.0))
    r = models["horizontal_y"].response(len(f.t), om=KICK, **_filters_at(controller, KICK))
    roll = np.concatenate([[0.0], r["th"][:-1]])   # the flight records the state before each call
    y = np.concatenate([[0.0], r["p"][:-1]])
    assert np.max(np.abs(f.attitude[:, 0] - roll)) < 0.01 * np.max(np.abs(roll))
    assert np.max(np.abs(f.p_err[:, 1] - y)) < 0.01 * np.max(np.abs(y))
    # the model is not trivially close: the wrong sign of the position loop would be far off
    assert np.max(np.abs(roll)) > 0.01
    # yaw kick
    f = _fly(controller, duration_s=2.0, initial_omega_B=(0.0, 0.0, KICK))
    r = models["yaw"].response(len(f.t), om=KICK, **_filters_at(controller, KICK))
    yaw = np.concatenate([[0.0], r["th"][:-1]])
    assert np.max(np.abs(f.attitude[:, 2] - yaw)) < 0.01 * np.max(np.abs(yaw))
    # vertical step of 5 cm at t = 0 (NED: the error starts at -5 cm)
    f = _fly(controller, duration_s=2.0, step_W=(0.0, 0.0, 0.05), step_at_s=0.0)
    held = {"ph": -0.05} if controller == "indi" else {}
    r = models["vertical"].response(len(f.t), p=-0.05, **held)
    z = np.concatenate([[-0.05], r["p"][:-1]])
    assert np.max(np.abs(f.p_err[:, 2] - z)) < 1e-4 * 0.05
    assert abs(z[-1]) < 0.5 * 0.05   # it moved


def _grid_options(controller, s):
    if controller == "px4":
        return {"MC_ROLLRATE_K": s, "MC_PITCHRATE_K": s, "rate_hz": GRID_PX4_RATE_HZ}
    g = default_gains(VEH.motor_time_constant_s)
    return {"k_att": tuple(g["k_att"] * s * s), "k_rate": tuple(g["k_rate"] * s)}


@pytest.mark.parametrize("controller", ["px4", "indi"])
def test_cross_validation_grid_gains_by_motor_lag(controller):
    rows = []
    for s in SCALES:
        options = _grid_options(controller, s)
        for lag in LAGS:
            predicted = peer_is_stable(controller, VEH, Timing(motor_tau_s=lag), **options)
            f = _fly(controller, duration_s=GRID_FLIGHT_S, motor_tau_s=lag, initial_omega_B=(KICK, 0.0, 0.0),
                     **options)
            rows.append((s, lag, predicted, kick_response_stable(f)))
    disagree = [r for r in rows if r[2] != r[3]]
    print(f"\n{controller} cross-validation: {len(rows)} cases, {sum(not r[3] for r in rows)} unstable in flight, "
          f"{len(disagree)} disagreements: {disagree}")
    assert len(rows) == 12
    assert len(disagree) <= GRID_DISAGREEMENTS[controller], disagree
    assert any(r[3] for r in rows) and not all(r[3] for r in rows)


def test_margin_reports_of_the_defaults():
    """The same report as PreGME's; measured on the paper vehicle (50 ms lag): PX4's defaults miss
    the 30° phase margin on pitch by a hair (29.2°), INDI's pass everything."""
    px4 = analyse_peer_margins("px4", VEH)
    assert [(r.loop, r.axis) for r in px4.rows] == [(loop, axis) for loop, axis, _, _ in LOOPS]
    assert px4.stable and not px4.ok
    assert px4.failures() == ["attitude[y]: phase margin 29.2 deg < 30 deg"]
    indi = analyse_peer_margins("indi", VEH)
    assert indi.ok, indi.failures()
    # higher rate gain with 150 ms lag: unstable in the model (and in flight, grid above)
    assert not analyse_peer_margins("indi", VEH, Timing(motor_tau_s=0.15), **_grid_options("indi", 2.5)).stable


def test_one_entry_point_for_every_controller():
    unstable = dict(_grid_options("indi", 2.5))   # cheap: an unstable loop has no margins to search
    via = analyse_controller_margins("indi", VEH, Timing(motor_tau_s=0.15), **unstable)
    assert via.failures() == analyse_peer_margins("indi", VEH, Timing(motor_tau_s=0.15), **unstable).failures()
    assert not via.stable
    pregme = analyse_controller_margins("pregme", VEH, stop_at_first_failure=True)  # the paper preset
    assert pregme.config_name == "paper" and not pregme.ok
    with pytest.raises(ConfigError, match="MC_ROLLRATE_K"):
        analyse_controller_margins("px4", VEH, MC_ROLLRATE_K=50.0)
    with pytest.raises(ConfigError, match="position_hz"):
        analyse_peer_margins("indi", VEH, Timing(position_hz=600.0, attitude_hz=1000.0))


def test_an_ungated_tuning_result_the_model_calls_unstable_is_unstable_in_flight():
    """INDI as ``pregme tune --controller indi --row tuned --iterations 4 --population 6 --seeds 3
    --confirm-seeds 2 --search-seed 1`` found it (training objective 1.91 cm, every training flight
    OK): the linearised horizontal loop grows by 1.0065 per 10 ms, and on the rigid body a roll-rate
    kick grows from 0.01 to 0.6 rad in 5 s (a limit cycle). The robust row would not have flown it."""
    found = {"k_att": (3020.33, 3020.33, 89.717), "k_rate": (172.78, 172.78, 33.60), "k_pos": (0.37088, 0.37088, 0.94771),
             "k_vel": (11.736, 11.736, 9.5772), "filter_cutoff_hz": 2.19456}
    assert not peer_is_stable("indi", VEH, **found)
    f = _fly("indi", duration_s=4.0, initial_omega_B=(KICK, 0.0, 0.0), **found)
    assert not kick_response_stable(f)
    a = np.max(np.abs(f.attitude), axis=1)
    assert np.max(a[f.t >= 3.0]) > 10 * np.max(a[f.t < 1.0])

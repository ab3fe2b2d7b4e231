"""The checker against simulation on a plant that is not the MuJoCo simulator.

Plant: :mod:`pregme.sim.rigid_body` (the paper vehicle's mass, base inertia and rotors, a
first-order rotor lag, exact state), flown by the real core through the registry's adapters.

1. Cross-validation grid: the ``tuned`` preset's attitude gains K_q, Λ_q scaled by {0.5, 1, 2}
   × motor lag {0, 25, 50, 80} ms × position loop {100 Hz, every 250 Hz tick}, allocated ESO input
   (24 cases). Verdicts: the linearised model's (spectral radius < 1) and the simulation's (an
   initial roll rate of 0.01 rad/s; stable if the attitude error's peak over 2-3 s is at most 0.9 of
   its peak over 1-2 s and the vehicle does not tip over: a growing or sustained oscillation, a
   saturated limit cycle included, is unstable). Measured: 0 disagreements of 24.
2. Every shipped PreGME preset (pregme, pregme-checked, baseline-2, baseline-3, gme-linear) at
   motor lags 0, 25, 50, 80 ms and both loop-rate layouts (40 cases): the same roll-rate kick at
   t = 0 (stability verdict over 0-3 s), then a 2 cm setpoint step at 3 s flown for 2 s: wherever
   the checker certifies the preset (Theorems 1-2, margins, feasibility of that step), the flight
   is stable and never leaves the envelopes; and the margins' stability verdict agrees with the
   simulation everywhere. Measured with the presets of issue 11's day: certified only pregme-checked at
   0 ms lag (both layouts), 0 disagreements of 40. With the re-derived (certified) tuned preset:
   certified pregme-checked at 0 ms (250 Hz layout), 25 ms and 50 ms (both layouts), no other preset
   anywhere; every certified case stable and inside both envelopes; 0 disagreements of 40. The
   configurations are the registry's own (they follow the presets); the grid's base is pinned
   (``issue11_configs``).
3. Model error: the certified tuned preset at one plant lag and one inertia factor inside the
   range the checker predicts and one outside each.
"""

import dataclasses
import pytest

from issue11_configs import tuned_as_in_issue

from pregme.control import Timing, certify, is_stable
from pregme.controllers.registry import make_controller
from pregme.sim.rigid_body import fly, simulated_stable, vehicle_info

VEH = vehicle_info("paper")
LAGS = (0.0, 0.025, 0.05, 0.08)
LAYOUTS = (100.0, 250.0)
KICK = (0.01, 0.0, 0.0)       # initial roll rate, rad/s: the transient perturbation
GRID_SCALES = (0.5, 1.0, 2.0)
GRID_DISAGREEMENTS = 0          # measured on the 24-case grid (stated in the docstring)
SHIPPED = ("pregme", "pregme-checked", "baseline-2", "baseline-3", "gme-linear")
STEP = (0.02, -0.02, 0.02)   # small enough that its demand is feasible at lag 0 (the law's ω_d' spike)
STEP_AT = 3.0                 # after the stability windows (1-2 s, 2-3 s after the kick at 0)
PHYSICS_DT = 0.004            # one RK4 step per attitude tick (the lag is integrated exactly anyway)


def test_cross_validation_grid_gains_by_motor_lag():
    base = tuned_as_in_issue()
    rows = []
    for s in GRID_SCALES:
        cfg = base.replace(name=f"tuned-att-x{s:g}",
                           attitude={"K": tuple(k * s for k in base.attitude.K),
                                     "Lambda": tuple(k * s for k in base.attitude.Lambda)})
        for lag in LAGS:
            for pos_hz in LAYOUTS:
                predicted = is_stable(cfg, VEH, Timing(position_hz=pos_hz, motor_tau_s=lag))
                f = fly("pregme-checked", VEH, config=cfg, duration_s=3.0, position_hz=pos_hz, motor_tau_s=lag,
                        initial_omega_B=KICK, physics_dt=PHYSICS_DT)
                rows.append((s, lag, pos_hz, predicted, simulated_stable(f)))
    disagree = [r for r in rows if r[3] != r[4]]
    print(f"\ncross-validation: {len(rows)} cases, {len(disagree)} disagreements: {disagree}")
    assert len(rows) == 24
    assert len(disagree) <= GRID_DISAGREEMENTS, disagree
    # the grid is not trivial: both verdicts occur
    assert any(r[4] for r in rows) and not all(r[4] for r in rows)


def fly_window(f, t_end):
    """The flight up to ``t_end`` (the stability verdict looks at the response to the kick only)."""
    m = f.t < t_end
    return dataclasses.replace(f, **{k: getattr(f, k)[m] for k in ("t", "p_W", "p_err", "q_err_v", "rho_p", "beta_p",
                                                                   "rho_q", "beta_q", "rotor_cmd")})


@pytest.mark.slow
def test_every_preset_lag_and_layout_against_the_checker():
    """One test (the 40 flights are the expensive part): where certified, stable and inside both
    envelopes; everywhere, the margins' stability verdict is the simulation's."""
    rows = []
    for name in SHIPPED:
        cfg = make_controller(name, VEH).config  # exactly what the registry flies
        for lag in LAGS:
            for pos_hz in LAYOUTS:
                timing = Timing(position_hz=pos_hz, motor_tau_s=lag)
                cert = certify(cfg, VEH, timing=timing, steps=[STEP], initial_error=tuple(-x for x in STEP),
                               stop_at_first_failure=True)
                f = fly(name, VEH, duration_s=STEP_AT + 2.0, position_hz=pos_hz, motor_tau_s=lag, step_W=STEP,
                        step_at_s=STEP_AT, initial_omega_B=KICK, physics_dt=PHYSICS_DT)
                rows.append(dict(name=name, lag=lag, pos_hz=pos_hz, certified=cert.ok,
                                 predicted=is_stable(cfg, VEH, timing),
                                 stable=simulated_stable(fly_window(f, STEP_AT)) and not f.diverged,
                                 viol_p=f.envelope_violation(STEP_AT, "position"),
                                 viol_q=f.envelope_violation(0.0, "attitude")))
    assert len(rows) == 40
    certified = [r for r in rows if r["certified"]]
    disagree = [(r["name"], r["lag"], r["pos_hz"], r["predicted"], r["stable"]) for r in rows
                if r["predicted"] != r["stable"]]
    print(f"\ncertified: {[(r['name'], r['lag'], r['pos_hz']) for r in certified]}; "
          f"{len(disagree)} disagreements of {len(rows)}: {disagree}")
    for r in certified:
        assert r["stable"] and r["viol_p"] == 0.0 and r["viol_q"] == 0.0, r
    assert not disagree


def test_inertia_error_tolerance_predicted_by_the_attitude_gain_margins():
    """tuned as issue 11 measured it, at 0 ms lag (where it is certified for the small step): a true inertia s·I is tolerated for s inside the range
    the attitude gain margins give (measured: 0.072 to 3.83); the rigid body agrees on both sides of
    both ends (s at 0.8x and 1.25x each bound)."""
    from pregme.control import analyse_margins
    cfg = tuned_as_in_issue()
    lo, hi = analyse_margins(cfg, VEH, Timing(motor_tau_s=0.0)).inertia_scale_range()
    assert 0.05 < lo < 0.1 and 3.0 < hi < 5.0
    for s, stable in ((0.8 * lo, False), (1.25 * lo, True), (0.8 * hi, True), (1.25 * hi, False)):
        f = fly("pregme-checked", VEH, config=cfg, duration_s=3.0, motor_tau_s=0.0, inertia_scale=s, initial_omega_B=KICK,
                physics_dt=PHYSICS_DT)
        assert simulated_stable(f) == stable, (s, lo, hi)


def test_certified_tuned_tolerates_the_predicted_plant_lag_and_inertia_ranges():
    """The shipped (certified) tuned preset, told the vehicle's 50 ms lag and nominal inertia: the
    linearised loop predicts stability for a plant lag up to 95 ms (1.9x; unstable from 100 ms) and
    an inertia factor in (0.045, 2.11) (attitude gain margins); the rigid body agrees at one point
    inside and one outside each range (lag 80 / 125 ms, inertia x2 / x3.5)."""
    from pregme.control import analyse_margins, get_preset
    cfg = get_preset("tuned")
    lo, hi = analyse_margins(cfg, VEH, Timing()).inertia_scale_range()
    assert 0.03 < lo < 0.06 and 2.0 < hi < 2.3, (lo, hi)
    for lag, inside in ((0.08, True), (0.125, False)):
        assert is_stable(cfg, VEH, Timing(motor_tau_s=lag, controller_motor_tau_s=0.05)) == inside, lag
        f = fly("pregme-checked", VEH, duration_s=3.0, motor_tau_s=lag, initial_omega_B=KICK, physics_dt=PHYSICS_DT)
        assert simulated_stable(f) == inside, lag
    for s, inside in ((2.0, True), (3.5, False)):
        f = fly("pregme-checked", VEH, duration_s=3.0, inertia_scale=s, initial_omega_B=KICK, physics_dt=PHYSICS_DT)
        assert simulated_stable(f) == inside, s


def test_certified_tuned_in_the_simulator_inside_and_outside_the_tolerated_motor_lag():
    """The MuJoCo simulator's model-error vehicle (the controller told 50 ms): the setpoint step flies
    with the plant's motor time constant at 1.6x (inside the range the checker predicts stable, up
    to 1.9x; measured 1.29 cm steady, no envelope violation) and does not at 3x (outside it;
    measured 8.2 cm steady, 70 % of the samples outside ρ_p). In the simulator it still flies at
    2.5x, where the checker already refuses: on lag the checker errs on the safe side.
    ``benchmarks/checker_model_error.py --simulator``."""
    from pregme.sim.runner import run_trial
    inside = run_trial("setpoint", "pregme-checked", seed=0, vehicle="paper:motor-tau=1.6")
    assert inside.status.name == "OK" and inside.metrics["steady_mean_err_cm"] < 5.0, inside.one_line()
    assert inside.metrics["envelope_violation_frac"] == 0.0
    outside = run_trial("setpoint", "pregme-checked", seed=0, vehicle="paper:motor-tau=3")
    steady = outside.metrics["steady_mean_err_cm"]
    assert outside.status.name != "OK" or steady is None or steady > 5.0, outside.one_line()
    cfg = make_controller("pregme-checked", VEH).config
    assert is_stable(cfg, VEH, Timing(motor_tau_s=0.08, controller_motor_tau_s=0.05))
    assert not is_stable(cfg, VEH, Timing(motor_tau_s=0.15, controller_motor_tau_s=0.05))

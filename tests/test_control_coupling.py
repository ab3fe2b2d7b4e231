"""The scenario's coupling in the feasibility check: the linear loops' response to Δ_v, Δ_ω
(``AxisModel.respond``), its frames, its use in the envelopes, and how well it predicts a flight."""

import numpy as np
import pytest

from pregme.cli import main
from pregme.control import Timing, get_preset
from pregme.control.feasibility import Coupling, check_manoeuvre, check_scenario
from pregme.control.margins import axis_models
from pregme.errors import ConfigError
from pregme.sim.rigid_body import fly, vehicle_info


@pytest.mark.parametrize("model, disturbance, state", [
    ("horizontal_x", "accel", "p"), ("horizontal_x", "angular", "th"), ("vertical", "accel", "p"),
    ("yaw", "angular", "th")])
def test_respond_to_a_constant_disturbance_is_the_period_maps_response(model, disturbance, state):
    """respond() with a constant input is ``simulate`` of the same model at one base step per tick."""
    m = axis_models(get_preset("tuned"), vehicle_info("paper"), Timing())[model]
    m1 = m.__class__(**{**m.__dict__, "substeps": 1})
    n = 500
    _, X = m1.simulate(n / m.attitude_hz, disturbance, 0.7)
    ones = 0.7 * np.ones(n)
    zeros = np.zeros(n)
    r = m.respond(ones if disturbance == "accel" else zeros, ones if disturbance == "angular" else zeros)
    got = r["p"] if state == "p" else r["att_err"] + r["tilt_d"]
    assert np.max(np.abs(X[1:, m1.state_index(state)])) > 1e-4
    np.testing.assert_allclose(got, X[1:, m1.state_index(state)], rtol=0, atol=1e-12)


def test_respond_is_linear_and_rejects_mismatched_inputs():
    m = axis_models(get_preset("tuned"), vehicle_info("paper"), Timing())["horizontal_y"]
    rng = np.random.default_rng(3)
    a1, a2, w1, w2 = rng.normal(size=(4, 300))
    r1, r2, r12 = m.respond(a1, w1), m.respond(a2, w2), m.respond(a1 + a2, w1 + w2)
    np.testing.assert_allclose(r12["p"], r1["p"] + r2["p"], atol=1e-12)
    with pytest.raises(ValueError, match="differ in shape"):
        m.respond(a1, w1[:10])


@pytest.mark.parametrize("roll_sign", [1.0, -1.0])
def test_coupling_frames_follow_the_core_on_the_rigid_body(roll_sign):
    """A world force along y and a body roll torque at once, on the rigid body with the vehicle's
    motor lag: the position error the core flies is the check's coupling response on y (Δ_v,y and
    −Δ_ω,x on the horizontal_y model; the model's tilt is −roll). With the roll torque's sign
    taken the other way the prediction is off by far more than the tolerance."""
    veh = vehicle_info("paper")
    cfg = get_preset("tuned")
    force, torque = 0.4, roll_sign * 0.3   # each alone moves y by about 3 mm
    f = fly("pregme-checked", veh, duration_s=3.0, force_step_W=(0.0, force, 0.0), torque_step_B=(torque, 0.0, 0.0))
    m = axis_models(cfg, veh, Timing())["horizontal_y"]
    n = len(f.t)
    dv = np.full(n, force / veh.mass_total_kg)
    dw = np.full(n, torque / veh.inertia_base_B[0, 0])
    right = m.respond(dv, -dw)["p"]
    wrong = m.respond(dv, dw)["p"]
    sim = f.p_err[:, 1]
    scale = np.max(np.abs(sim))
    assert scale > 1e-4
    # one tick of phase between "after tick k" and the flight's sample at tick k
    assert np.max(np.abs(np.roll(right, 1)[1:] - sim[1:])) < 0.03 * scale
    assert np.max(np.abs(np.roll(wrong, 1)[1:] - sim[1:])) > 0.2 * scale


def _sine_coupling(amp_accel, amp_angular=0.0, f_hz=0.8, span=30.0):
    t = np.arange(0.0, span, 0.01)
    s = np.sin(2 * np.pi * f_hz * t)
    accel = np.zeros((t.size, 3)); accel[:, 0] = amp_accel * s
    ang = np.zeros((t.size, 3)); ang[:, 1] = amp_angular * s
    return Coupling(t, accel, ang, source="test sine")


def test_coupling_enters_the_envelope_and_rotor_checks():
    """No coupling and a zero coupling give the same report; a 0.8 Hz push of 0.6 m/s² (the shaker
    on q940) takes the position error of the tuned preset before this check past ρ∞ = 5 cm (its linear response there is
    about 0.08 s², 4.8 cm), twice it asks more thrust, and the report names the coupling."""
    veh = vehicle_info("q940")
    from issue11_configs import tuned_before_coupling
    cfg = tuned_before_coupling()
    step = (0.0, 0.0, 0.0)
    none = check_manoeuvre(cfg, veh, step=step, duration_s=12.0)
    zero = check_manoeuvre(cfg, veh, step=step, duration_s=12.0, coupling=_sine_coupling(0.0))
    assert none.coupling is None and zero.coupling == "test sine"
    for a, b in zip(none.checks, zero.checks):
        assert a.demand == pytest.approx(b.demand, abs=1e-12)
    use = {a: next(c for c in check_manoeuvre(cfg, veh, step=step, duration_s=12.0, coupling=_sine_coupling(a)).checks
                   if c.name.startswith("position envelope")).demand for a in (0.3, 0.6)}
    assert use[0.6] == pytest.approx(2 * use[0.3], rel=1e-6)          # linear in the coupling
    assert 0.8 < use[0.6] < 1.3
    hot = check_manoeuvre(cfg, veh, step=step, duration_s=12.0, coupling=_sine_coupling(6.0, 40.0))
    assert not hot.ok and "test sine" in hot.table()
    assert hot.checks[0].demand > none.checks[0].demand


@pytest.mark.parametrize("kw, name", [
    (dict(t_s=[0.0], accel_W=np.zeros((1, 3)), angular_B=np.zeros((1, 3))), "coupling: t_s"),
    (dict(t_s=[0.0, 1.0], accel_W=np.zeros((2, 2)), angular_B=np.zeros((2, 3))), "accel_W"),
    (dict(t_s=[0.0, 1.0], accel_W=[[0, 0, np.nan]] * 2, angular_B=np.zeros((2, 3))), "coupling.accel_W"),
    (dict(t_s=[1.0, 0.0], accel_W=np.zeros((2, 3)), angular_B=np.zeros((2, 3))), "coupling.t_s"),
])
def test_bad_coupling_names_the_parameter(kw, name):
    with pytest.raises(ConfigError, match=name):
        check_manoeuvre(get_preset("tuned"), vehicle_info("paper"), step=(0.1, 0, 0), coupling=Coupling(**kw))
    with pytest.raises(ConfigError, match="coupling="):
        check_manoeuvre(get_preset("tuned"), vehicle_info("paper"), step=(0.1, 0, 0), coupling={"t": 1})


@pytest.mark.parametrize("vehicle", ["q940", "paper"])
def test_recorded_coupling_predicts_the_nominal_flight_of_mixology(vehicle):
    """The shaker (MuJoCo): the check's predicted peak position use max |e|/ρ_p with the coupling of
    the configuration's nominal flight against that flight's own. Measured with the issue's
    ``tuned`` preset (``issue11_configs``: the one that left the envelope): 1.06 predicted against
    1.04 flown on q940, 0.96 against 0.90 on the paper vehicle."""
    from issue11_configs import tuned_before_coupling
    from pregme.scenarios import load_scenario
    from pregme.scenarios.sensors import SensorConfig
    from pregme.sim.coupling import record_coupling
    from pregme.sim.runner import run_trial

    cfg = tuned_before_coupling()
    sc = load_scenario("mixology")
    rep = check_scenario(cfg, vehicle_info(vehicle), sc, coupling=record_coupling(sc, vehicle, cfg))
    predicted = next(c for c in rep.checks if c.name.startswith("position envelope")).demand
    s = run_trial(sc, "pregme", seed=0, vehicle=vehicle, sensors=SensorConfig.noiseless(), perturb=False,
                  controller_options={"config": cfg}).series
    flown = float(np.max(np.abs(s["err"]) / s["rho_p"]))
    assert flown > 0.85
    assert flown <= predicted <= 1.1 * flown, (predicted, flown)
    assert "nominal flight" in rep.coupling


def test_a_configuration_that_cannot_fly_the_scenario_has_no_coupling():
    from pregme.scenarios import load_scenario
    from pregme.sim.coupling import NominalFlightFailed, record_coupling

    weak = get_preset("tuned").replace(name="weak", attitude={"K": (0.2,) * 3, "Lambda": (0.2,) * 3})
    with pytest.raises(NominalFlightFailed, match="nominal flight of config 'weak' on paper ended"):
        record_coupling(load_scenario("setpoint"), "paper", weak)


@pytest.mark.slow
def test_cli_measures_the_scenarios_coupling_unless_told_not_to(capsys):
    assert main(["check-params", "--preset", "tuned", "--vehicle", "q940", "--checks", "feasibility",
                 "--scenario", "circle", "--no-coupling"]) == 0
    out = capsys.readouterr().out
    assert "coupling: none modelled" in out
    main(["check-params", "--preset", "tuned", "--vehicle", "q940", "--checks", "feasibility", "--scenario", "circle"])
    out = capsys.readouterr().out
    assert "measuring the coupling of circle on q940" in out and "coupling: ground-truth Delta of the nominal" in out


@pytest.mark.slow
def test_cli_scenario_all_is_the_papers_six(capsys):
    assert main(["check-params", "--preset", "tuned", "--vehicle", "q940", "--checks", "feasibility",
                 "--scenario", "all", "--scenario", "circle", "--no-coupling"]) == 0
    out = capsys.readouterr().out
    for name in ("setpoint", "circle", "figure8", "staff", "mixology", "cart"):
        assert out.count(f"of scenario {name} ") == 1, name

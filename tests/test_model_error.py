"""Model error (pregme.sim.model_error): each setting changes the built MuJoCo model by the stated
amount and leaves every number of the controllers' VehicleInfo as the nominal vehicle's; the
physics shows the difference (an unmodelled payload sinks the vehicle at the nominal hover thrust,
a slower motor lags more); bad settings are one line, exit code 2 from the CLI."""

import dataclasses

import numpy as np
import pytest

from pregme.cli import main
from pregme.errors import ConfigError
from pregme.sim import model_builder as mb
from pregme.sim.model_error import ModelError, parse_model_error, split_model_error
from pregme.sim.plant import Plant
from pregme.sim.runner import run_trial

ARM_LINKS = ("link_a", "link_b", "link_c", "link_d", "link_e", "link_f")


@pytest.fixture(scope="module")
def nominal():
    return Plant(vehicle="paper")


def assert_same_vehicle_info(a, b):
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "arm":
            for g in dataclasses.fields(x):
                if g.name == "links":
                    for la, lb in zip(x.links, y.links):
                        for h in dataclasses.fields(la):
                            np.testing.assert_array_equal(getattr(la, h.name), getattr(lb, h.name))
                else:
                    np.testing.assert_array_equal(getattr(x, g.name), getattr(y, g.name))
        else:
            np.testing.assert_array_equal(x, y, err_msg=f.name)


def test_settings_parse_to_a_model_error_with_a_canonical_spelling():
    name, err = split_model_error("q940:no-arm-gravity:payload=0.3:arm-mass=1.2")
    assert name == "q940:no-arm-gravity"
    assert err == ModelError(arm_mass_scale=1.2, payload_kg=0.3)
    assert err.suffix() == ":arm-mass=1.2:payload=0.3"
    assert split_model_error("paper") == ("paper", ModelError())
    assert ModelError().is_nominal and ModelError().suffix() == ""
    com = parse_model_error(["com=0.02,-0.01,0.005"])
    assert com.com_offset_B == (0.02, -0.01, 0.005) and com.suffix() == ":com=0.02,-0.01,0.005"


@pytest.mark.parametrize("setting, message", [
    ("arm-mass=0", "arm-mass='0' must be a factor in (0.25, 4]"),
    ("arm-mass=nan", "arm-mass='nan' must be a factor in (0.25, 4]"),
    ("motor-tau=5", "motor-tau='5' must be a factor in (0.25, 4]"),
    ("com=0.2,0,0", "com='0.2,0,0' must be x,y,z in m (FRD), each in [-0.1, 0.1]"),
    ("com=0.01,0", "com='0.01,0' must be x,y,z"),
    ("payload=-1", "payload='-1' must be a mass in [0, 2] kg"),
    ("mass=2", "model-error setting 'mass=2' is not known; valid: arm-mass="),
])
def test_bad_settings_name_the_setting_and_its_range(setting, message):
    with pytest.raises(ConfigError) as info:
        mb.load_parameters(f"paper:{setting}")
    assert message in str(info.value) and "\n" not in str(info.value)


def test_cli_exits_2_with_one_line_on_a_bad_setting(capsys):
    assert main(["run", "circle", "--controller", "pregme", "--vehicle", "paper:arm-mass=9"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "arm-mass='9'" in err and "(0.25, 4]" in err


def test_arm_mass_scales_every_moving_link_and_nothing_else(nominal):
    plant = Plant(vehicle="paper:arm-mass=1.5")
    m0, m1 = nominal.model, plant.model
    for link in ARM_LINKS:
        b = m0.body(link).id
        assert m1.body_mass[b] == pytest.approx(1.5 * m0.body_mass[b], rel=1e-12)
        np.testing.assert_allclose(m1.body_inertia[b], 1.5 * m0.body_inertia[b], rtol=1e-12)
    for other in ("base", "arm_base", "gripper"):
        assert m1.body_mass[m0.body(other).id] == m0.body_mass[m0.body(other).id]
    added = 0.5 * sum(m0.body_mass[m0.body(link).id] for link in ARM_LINKS)
    assert m1.body_subtreemass[1] == pytest.approx(m0.body_subtreemass[1] + added)
    assert_same_vehicle_info(plant.vehicle_info, nominal.vehicle_info)


def test_base_inertia_and_centre_of_mass_move_in_the_model_not_in_vehicle_info(nominal):
    plant = Plant(vehicle="paper:base-inertia=1.3:com=0.02,-0.01,0.03")
    b = nominal.model.body("base").id
    np.testing.assert_allclose(plant.model.body_inertia[b], 1.3 * nominal.model.body_inertia[b], rtol=1e-12)
    assert plant.model.body_mass[b] == nominal.model.body_mass[b]
    # FRD (0.02, -0.01, 0.03) is MuJoCo's FLU (0.02, 0.01, -0.03) in the base's body frame
    np.testing.assert_allclose(plant.model.body_ipos[b], [0.02, 0.01, -0.03], atol=1e-15)
    np.testing.assert_array_equal(nominal.model.body_ipos[b], 0.0)
    # the rotors and the arm stay where they were on the body frame
    np.testing.assert_array_equal(plant.model.site_pos, nominal.model.site_pos)
    np.testing.assert_array_equal(plant.model.body_pos, nominal.model.body_pos)
    assert_same_vehicle_info(plant.vehicle_info, nominal.vehicle_info)


def test_motor_time_constant_changes_the_plants_lag_only(nominal):
    plant = Plant(vehicle="paper:motor-tau=2")
    act = [plant.model.actuator(f"thrust{i}").id for i in range(1, 5)]
    np.testing.assert_allclose(plant.model.actuator_dynprm[act, 0], 2 * nominal.model.actuator_dynprm[act, 0])
    assert plant.vehicle_info.motor_time_constant_s == nominal.vehicle_info.motor_time_constant_s == 0.05
    assert_same_vehicle_info(plant.vehicle_info, nominal.vehicle_info)
    # a thrust step: after the nominal 50 ms the slower motor has covered 1 - e^-0.5, not 1 - e^-1
    for p, tau in ((nominal, 0.05), (plant, 0.10)):
        p.reset(p_W=[0.0, 0.0, -1.5])
        f0 = p.truth().rotor_thrust_N.copy()
        p.set_rotor_commands(f0 + 2.0)
        p.step(50)
        frac = (p.truth().rotor_thrust_N - f0) / 2.0
        np.testing.assert_allclose(frac, 1.0 - np.exp(-0.05 / tau), atol=5e-3)
    q940 = Plant(vehicle="q940:motor-tau=2")
    act = [q940.model.actuator(f"thrust{i}").id for i in range(1, 5)]
    assert (q940._tau_motor == 0.025).all() and (q940._tau_motor_down == 0.05).all()
    assert q940.vehicle_info.motor_time_constant_s == 0.0125


def test_an_unmodelled_payload_weighs_on_the_plant_and_shows_in_the_ground_truth(nominal):
    extra = 0.4
    plant = Plant(vehicle=f"paper:payload={extra}")
    assert plant.model.body("unmodelled_payload").mass[0] == extra
    assert plant.model.body_subtreemass[1] == pytest.approx(nominal.model.body_subtreemass[1] + extra)
    assert_same_vehicle_info(plant.vehicle_info, nominal.vehicle_info)
    # At the nominal hover thrust (reset holds it for the told mass) the heavier vehicle sinks:
    # a_z = g Δm / (M + Δm) downward (NED +z); the ground truth Δ_v carries exactly that.
    m = nominal.vehicle_info.mass_total_kg
    accel = {}
    for name, p in (("nominal", nominal), ("payload", plant)):
        p.reset(p_W=[0.0, 0.0, -1.5])
        p.set_rotor_commands(p.truth().rotor_thrust_N)
        p.step(5)
        accel[name] = p.truth()
    expected = 9.81 * extra / (m + extra)  # 0.55 m/s²
    assert abs(accel["nominal"].a_W[2]) < 0.02  # the nominal vehicle hovers (the arm settles: 0.01)
    assert accel["payload"].a_W[2] - accel["nominal"].a_W[2] == pytest.approx(expected, rel=0.02)
    assert accel["payload"].delta_v_W[2] - accel["nominal"].delta_v_W[2] == pytest.approx(expected, rel=0.02)


def test_a_flight_with_model_error_differs_and_records_the_vehicle():
    a = run_trial("circle", "pregme-checked", seed=1, duration_s=2.0)
    b = run_trial("circle", "pregme-checked", seed=1, duration_s=2.0, vehicle="paper:payload=0.5:arm-mass=1.3")
    assert a.status.name == b.status.name == "OK", b.message
    assert b.info["vehicle"] == "paper:payload=0.5:arm-mass=1.3"
    assert not np.array_equal(a.series["p"], b.series["p"])
    # the observer takes up the unmodelled weight: its estimate leans downward (NED +z)
    assert np.nanmean(b.series["delta_hat_v"][-50:, 2]) > np.nanmean(a.series["delta_hat_v"][-50:, 2]) + 0.3


def test_nominal_settings_leave_the_table_as_it_is():
    assert mb.load_parameters("paper:arm-mass=1:payload=0:com=0,0,0") == mb.load_parameters("paper")
    assert "inertia_scale" not in mb.load_parameters("paper")["base"]
    changed = mb.load_parameters("paper:base-inertia=2")
    assert changed["base"]["inertia_scale"] == 2.0
    assert mb.load_parameters("paper")["base"].get("inertia_scale") is None  # the cached table is untouched

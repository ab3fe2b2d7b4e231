"""Parameter spaces of the tunable controllers: scales and bounds, the unit-cube round trip, the
defaults inside the bounds and equal to the controller's own (the same flight, bit for bit), every
corner of every space accepted by its controller, and bad input as one line (exit 2 from the CLI)."""

import math

import numpy as np
import pytest

from pregme.cli import main
from pregme.controllers.px4 import PX4_PARAMS, PX4_SPACE
from pregme.controllers.registry import make_controller, parameter_space, tunable_controllers
from pregme.controllers.space import Parameter, ParameterSpace, parse_assignments
from pregme.errors import ConfigError
from pregme.sim.plant import Plant
from pregme.sim.runner import run_trial

VEHICLES = {}


def vehicle_info(name="paper"):
    if name not in VEHICLES:
        VEHICLES[name] = Plant(vehicle=name).vehicle_info
    return VEHICLES[name]


def test_the_controllers_of_the_benchmark_are_tunable():
    assert {"pregme", "gme-linear", "px4", "indi", "pregme-flight", "baseline-2", "baseline-3"} <= set(
        tunable_controllers())
    with pytest.raises(ConfigError, match=r"controller='pregme-checked' has no parameter space; valid: pregme"):
        parameter_space("pregme-checked")
    for name in tunable_controllers():
        assert parameter_space(name).controller == name


def test_log_and_linear_scales_map_known_points():
    log = Parameter("k", "1/s", 0.1, 10.0, "log", 1.0)
    assert log.to_unit(1.0) == pytest.approx(0.5)        # geometric middle
    assert log.to_unit(0.1) == 0.0 and log.to_unit(10.0) == pytest.approx(1.0)
    assert log.from_unit(0.25) == pytest.approx(10 ** -0.5)
    assert (log.from_unit(0.0), log.from_unit(1.0)) == (0.1, 10.0)
    lin = Parameter("d", "1", 0.0, 2.0, "linear", 0.0)
    assert lin.to_unit(0.5) == pytest.approx(0.25)
    assert lin.from_unit(0.5) == pytest.approx(1.0)       # arithmetic middle
    with pytest.raises(ValueError, match="log scale needs low > 0"):
        Parameter("x", "1", 0.0, 1.0, "log")
    with pytest.raises(ValueError, match="not an interval"):
        Parameter("x", "1", 2.0, 1.0, "linear")


@pytest.mark.parametrize("name", tunable_controllers())
def test_every_space_has_units_scales_and_its_middle_where_the_scale_puts_it(name):
    space = parameter_space(name)
    for p in space.params:
        assert p.unit and p.description and p.scale in ("log", "linear")
        mid = p.from_unit(0.5)
        assert mid == pytest.approx(math.sqrt(p.low * p.high) if p.scale == "log" else (p.low + p.high) / 2)


@pytest.mark.parametrize("name", tunable_controllers())
def test_unit_cube_options_and_back_round_trip(name):
    space = parameter_space(name)
    rng = np.random.default_rng(len(name))
    for u in rng.uniform(0.0, 1.0, (5, len(space))):
        values = space.from_unit(u)
        options = space.options(values)
        back = space.values_of(options)
        assert back == pytest.approx(values, rel=1e-12)
        assert space.to_unit(back) == pytest.approx(u, abs=1e-12)


@pytest.mark.parametrize("vehicle", ["paper", "q940"])
@pytest.mark.parametrize("name", tunable_controllers())
def test_defaults_lie_inside_the_bounds_on_both_vehicles(name, vehicle):
    space = parameter_space(name)
    defaults = space.defaults(vehicle_info(vehicle))
    for p in space.params:
        assert p.low <= defaults[p.name] <= p.high, (p.name, defaults[p.name], p.range_text())
    u = space.to_unit(defaults)
    assert np.all((u >= 0.0) & (u <= 1.0))


@pytest.mark.parametrize("name", tunable_controllers())
def test_every_corner_and_the_middle_of_every_space_builds_its_controller(name):
    # A tuner's clipped sample must never be a configuration its controller rejects.
    space = parameter_space(name)
    v = vehicle_info()
    n = len(space)
    for u in (np.zeros(n), np.ones(n), np.full(n, 0.5), np.tile([0.0, 1.0], n)[:n], np.tile([1.0, 0.0], n)[:n]):
        ctrl = make_controller(name, v, **space.options(space.from_unit(u)))
        assert ctrl.name == name


def test_px4_space_stays_inside_px4s_own_parameter_ranges():
    for p in PX4_SPACE.params:
        for option, _ in p.targets:
            _, (low, high), _ = PX4_PARAMS[option]
            assert low <= p.low < p.high <= high, (p.name, option)
            assert PX4_PARAMS[option][0] == p.default


def test_tied_parameters_set_both_targets_and_disagreeing_options_are_refused():
    options = PX4_SPACE.options(PX4_SPACE.with_values({"MC_ROLLPITCH_P": 8.0}))
    assert options["MC_ROLL_P"] == options["MC_PITCH_P"] == 8.0
    options["MC_PITCH_P"] = 7.0
    with pytest.raises(ConfigError, match="MC_ROLLPITCH_P's targets to different values"):
        PX4_SPACE.values_of(options)
    indi = parameter_space("indi")
    opts = indi.options(indi.with_values({"k_att_z": 20.0}, vehicle_info()))
    assert opts["k_att"][2] == 20.0 and opts["k_att"][0] == opts["k_att"][1] == pytest.approx(39.0625)


def _hover(name, options):
    return run_trial("circle", name, seed=3, duration_s=2.0, controller_options=options)


@pytest.mark.parametrize("name", ["pregme", "gme-linear", "px4", "indi", "pregme-flight"])
def test_a_space_at_its_defaults_flies_as_the_controller_does_by_default(name):
    space = parameter_space(name)
    ours = _hover(name, space.options(space.defaults(vehicle_info())))
    plain = _hover(name, None)
    assert ours.status.name == plain.status.name == "OK", ours.message
    for key in ("p", "rotor_thrust"):
        np.testing.assert_array_equal(ours.series[key], plain.series[key])
    # 1 s of hover, then the first second of the circle's ramp-in: every controller within 10 cm (px4: 7)
    assert np.max(np.linalg.norm(ours.series["err"], axis=1)) < 0.10


def test_bad_values_raise_one_line_naming_the_parameter_and_its_range():
    space = parameter_space("px4")
    with pytest.raises(ConfigError, match=r"px4 parameter MPC_XY_P=5\.0 is outside its range \[0\.2, 2\] 1/s, log scale"):
        space.with_values({"MPC_XY_P": 5.0})
    with pytest.raises(ConfigError, match=r"px4 parameter MPC_XY_P=nan"):
        space.with_values({"MPC_XY_P": math.nan})
    with pytest.raises(ConfigError, match=r"px4 parameter MPC_XY_P=True"):
        space.with_values({"MPC_XY_P": True})
    with pytest.raises(ConfigError, match=r"px4 has no parameter 'MPC_XY_Q'; valid: MPC_XY_P, MPC_Z_P"):
        space.with_values({"MPC_XY_Q": 1.0})
    with pytest.raises(ConfigError, match=r"px4 parameter MPC_Z_P is missing"):
        space.check({"MPC_XY_P": 1.0})
    with pytest.raises(ConfigError, match=r"unit-cube coordinate of MPC_Z_P u=1\.5 must be in \[0, 1\]"):
        space.from_unit([0.5, 1.5] + [0.5] * (len(space) - 2))
    assert space.from_unit([0.5, 1.5] + [0.5] * (len(space) - 2), clip=True)["MPC_Z_P"] == 1.5
    with pytest.raises(ConfigError, match=r"unit-cube coordinate of MPC_XY_P u=nan"):
        space.from_unit([math.nan] * len(space), clip=True)
    with pytest.raises(ConfigError, match=r"shape \(2,\); expected \(16,\)"):
        space.from_unit([0.5, 0.5])
    with pytest.raises(ConfigError, match=r"indi: the defaults of k_att_xy.*depend on the vehicle"):
        parameter_space("indi").defaults()
    for err in ("MPC_XY_P", "MPC_XY_P=fast"):
        with pytest.raises(ConfigError, match="MPC_XY_P"):
            parse_assignments([err], space)


def test_a_space_refuses_two_parameters_on_one_target():
    a = Parameter("a", "1", 1.0, 2.0, "log", 1.0, (("k", (0, 1)),))
    b = Parameter("b", "1", 1.0, 2.0, "log", 1.0, (("k", (1, 2)),))
    with pytest.raises(ValueError, match=r"k\[1\] is set by both a and b"):
        ParameterSpace("x", (a, b))


def test_cli_param_flies_the_value_and_bad_values_exit_2(tmp_path, capsys):
    code = main(["run", "circle", "--controller", "px4", "--duration", "0.5", "--out", str(tmp_path / "a"),
                 "--param", "MPC_XY_P=1.2", "--param", "IMU_DGYRO_CUTOFF=20"])
    assert code == 0
    capsys.readouterr()
    import argparse

    from pregme.cli.run import _param_options

    opts = _param_options(argparse.Namespace(controller="px4", vehicle="paper",
                                             param=["MPC_XY_P=1.2", "IMU_DGYRO_CUTOFF=20"]))
    assert (opts["MPC_XY_P"], opts["IMU_DGYRO_CUTOFF"], opts["MPC_Z_P"]) == (1.2, 20.0, 1.0)
    assert main(["run", "circle", "--controller", "px4", "--param", "MPC_XY_P=5"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "MPC_XY_P=5.0" in err and "[0.2, 2]" in err
    assert main(["run", "circle", "--controller", "indi", "--param", "k_pos_xy"]) == 2
    assert "must be NAME=VALUE" in capsys.readouterr().err
    assert main(["run", "circle", "--controller", "pregme-checked", "--param", "d=3"]) == 2
    assert "has no parameter space" in capsys.readouterr().err

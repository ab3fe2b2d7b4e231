"""Every shipped scenario loads; every invalid key or value is a ConfigError naming key, value and range."""

import copy
import tomllib
from importlib import resources

import pytest

from pregme.errors import ConfigError
from pregme.scenarios import Scenario, list_scenarios, load_scenario, parse_scenario
from pregme.scenarios.arm_profiles import list_profiles

PAPER_SCENARIOS = {"setpoint", "circle", "figure8", "staff", "mixology", "cart"}


def test_the_papers_scenarios_are_shipped():
    assert PAPER_SCENARIOS <= set(list_scenarios())


@pytest.mark.parametrize("name", list_scenarios())
def test_scenario_loads_into_a_frozen_dataclass_with_known_profiles(name):
    sc = load_scenario(name)
    assert isinstance(sc, Scenario) and sc.name == name
    with pytest.raises(AttributeError):
        sc.duration_s = 1.0  # frozen
    assert all(ph.profile in list_profiles() for ph in sc.arm)
    t0, t1 = sc.window
    assert 0.0 <= t0 < t1 <= sc.duration_s
    assert sc.trajectory().duration_s <= sc.duration_s + 1e-9


def raw(name="setpoint"):
    return tomllib.loads((resources.files("pregme.scenarios") / f"{name}.toml").read_text())


def mutated(path, value):
    data = raw()
    node = data
    for key in path[:-1]:
        node = node[key]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


@pytest.mark.parametrize("path,value,fragment", [
    (("duration_s",), -1.0, "duration_s=-1.0"),
    (("duration_s",), "long", "duration_s='long'"),
    (("payload",), "rock", "payload='rock'"),
    (("scene",), "moon", "scene='moon'"),
    (("start_p_W",), [0.0, 1.0], "start_p_W=[0.0, 1.0]"),
    (("physics_dt_s",), 0.01, "physics_dt_s=0.01"),
    (("metrics_window_s",), [5.0, 1.0], "metrics_window_s=[5.0, 1.0]"),
    (("steady_band_m",), 0.0, "steady_band_m=0.0"),
    (("segments", 1, "kind"), "spiral", "segments[1].kind='spiral'"),
    (("segments", 1, "to"), [1.0, 2.0, "x"], "segments[1].to[2]='x'"),
    (("segments", 1, "duration_s"), KeyError, "segments[1].duration_s is missing"),
    (("segments", 1, "speed_mps"), 1.0, "segments[1].speed_mps is not a known key"),
    (("arm", 0, "profile"), "wave", "arm[0].profile='wave'"),
    (("arm", 0, "t_s"), 1.0, "arm[0].t_s=1.0"),
    (("color",), "red", "scenario.color is not a known key"),
    (("limits",), {"max_tilt_deg": 500.0}, "limits.max_tilt_deg=500.0"),
    (("perturbation",), {"p0_sd_m": -0.1}, "perturbation.p0_sd_m=-0.1"),
    (("sensors",), {"mocap_drop_prob": 2.0}, "sensors.mocap_drop_prob=2.0"),
    (("sensors",), {"lidar": True}, "sensors.lidar is not a sensor setting"),
    (("events",), [{"t_s": 1.0, "action": "attach", "object": "moon"}], "events[0].object='moon'"),
    (("events",), [{"t_s": 1.0, "action": "throw"}], "events[0].action='throw'"),
])
def test_invalid_scenarios_name_the_key_and_value(path, value, fragment):
    with pytest.raises(ConfigError) as info:
        parse_scenario(mutated(path, value))
    assert fragment in str(info.value)


def test_segments_longer_than_the_trial_are_rejected():
    data = raw()
    data["duration_s"] = 5.0
    data["metrics_window_s"] = [1.0, 5.0]
    with pytest.raises(ConfigError, match="longer than duration_s=5.0"):
        parse_scenario(data)


def test_unknown_name_lists_the_valid_ones():
    with pytest.raises(ConfigError, match="valid: .*setpoint"):
        load_scenario("nosuch")


def test_a_toml_file_by_path_loads(tmp_path):
    data = copy.deepcopy(raw())
    path = tmp_path / "mine.toml"
    text = (resources.files("pregme.scenarios") / "setpoint.toml").read_text().replace(
        'name = "setpoint"', 'name = "mine"')
    path.write_text(text)
    assert load_scenario(str(path)).name == "mine"
    assert data["name"] == "setpoint"
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scenario(str(bad))


def test_a_trial_longer_than_a_reference_that_ends_moving_is_rejected():
    data = raw("circle")
    data["duration_s"] = 30.0
    with pytest.raises(ConfigError, match="ends moving"):
        parse_scenario(data)
    data["segments"][-1]["ramp_out_s"] = 3.0  # now it slows to a stop: holding its end is continuous
    assert parse_scenario(data).duration_s == 30.0


def test_sensor_overrides_reach_the_scenario():
    data = raw()
    data["sensors"] = {"mocap_latency_s": 0.03, "mocap_outages": [[3.0, 3.5]], "imu_rate_hz": 500.0}
    sc = parse_scenario(data)
    assert sc.sensors.mocap_latency_s == 0.03 and sc.sensors.imu_rate_hz == 500.0
    assert sc.sensors.mocap_outages == ((3.0, 3.5),)
    assert load_scenario("setpoint").sensors.imu_rate_hz is None  # default: the controller's rate


def test_the_settled_window_starts_inside_the_scored_window():
    data = raw()
    data["metrics_window_s"] = [2.0, 10.0]
    data["settled_from_s"] = 12.0
    with pytest.raises(ConfigError, match="settled_from_s=12.0"):
        parse_scenario(data)
    data["settled_from_s"] = 8.0
    assert parse_scenario(data).settled_from_s == 8.0

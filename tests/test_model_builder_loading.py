"""Loading the vehicle tables: parsed once per process, yet every caller gets its own copy, and the
plant builds its model from the table it keeps (one load per plant)."""

import tomllib
from importlib import resources

import pytest

from pregme.sim import model_builder as mb
from pregme.sim.plant import Plant


def test_each_call_gets_an_independent_copy_equal_to_the_file():
    fresh = tomllib.loads(resources.files("pregme.models").joinpath("vehicle_paper.toml").read_text())
    a = mb.load_parameters("paper")
    assert a == fresh
    a["rotors"]["thrust_max_N"] = -1.0
    a["arm"]["links"][0]["mass"] = 99.0
    a["base"]["components"].append({"name": "extra"})
    b = mb.load_parameters("paper")
    assert b == fresh
    assert b["rotors"] is not a["rotors"] and b["arm"]["links"] is not a["arm"]["links"]


def test_the_variant_does_not_leak_into_the_plain_table():
    assert mb.load_parameters("q940:no-arm-gravity")["arm"]["gravity"] is False
    assert mb.load_parameters("q940")["arm"].get("gravity", True) is True
    assert mb.load_parameters("q940:no-arm-gravity")["arm"]["gravity"] is False


def test_build_xml_with_the_loaded_table_equals_build_xml_loading_it():
    for vehicle in ("paper", "q940:no-arm-gravity"):
        params = mb.load_parameters(vehicle)
        assert mb.build_xml(vehicle, payload="shaker", params=params) == mb.build_xml(vehicle, payload="shaker")


def test_the_plant_loads_its_table_once_and_a_patched_loader_reaches_the_model(monkeypatch):
    calls = []
    original = mb.load_parameters

    def patched(vehicle="paper"):
        calls.append(vehicle)
        params = original(vehicle)
        params["rotors"]["thrust_max_N"] = 30.0
        params["base"]["components"][0]["mass"] += 1.0  # the hub: changes the model's mass
        return params

    monkeypatch.setattr(mb, "load_parameters", patched)
    plant = Plant()
    assert calls == ["paper"]
    assert plant.vehicle_info.thrust_max_N == 30.0
    assert plant.vehicle_info.mass_base_kg == pytest.approx(5.40 + 1.0, abs=1e-9)
    monkeypatch.undo()
    assert Plant().vehicle_info.mass_base_kg == pytest.approx(5.40, abs=1e-9)

"""The C++ tests' vehicle (cpp/tests/paper_vehicle.hpp, also used by the core benchmark and the core
fuzzer) has the numbers of the Python plant's paper vehicle, so that the two cannot drift apart."""

import re
from pathlib import Path

import numpy as np
import pytest

from pregme.sim.plant import Plant

HEADER = Path(__file__).resolve().parents[1] / "cpp" / "tests" / "paper_vehicle.hpp"


def _constant(text: str, name: str) -> np.ndarray:
    """The numbers of ``constexpr double <name> = ...;`` (a scalar or a brace list), flattened."""
    match = re.search(rf"constexpr\s+double\s+{name}\b(?:\[\d+\])*\s*=\s*([^;]+);", text)
    assert match, f"{name} not found in {HEADER}"
    numbers = re.findall(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?", match.group(1))
    return np.array([float(n) for n in numbers])


@pytest.fixture(scope="module")
def header() -> str:
    return HEADER.read_text()


@pytest.fixture(scope="module")
def vehicle():
    return Plant(vehicle="paper").vehicle_info


def test_the_regex_reads_what_the_header_says():
    text = "constexpr double kA = 1.5;  ///< x\nconstexpr double kB[2][2] = {{1, -2.5e-1}, {3., .5}};"
    np.testing.assert_array_equal(_constant(text, "kA"), [1.5])
    np.testing.assert_array_equal(_constant(text, "kB"), [1, -0.25, 3, 0.5])


def test_scalar_constants_match_the_plant(header, vehicle):
    for name, value in [("kMass", vehicle.mass_total_kg), ("kGravity", vehicle.gravity_mps2),
                        ("kYawMomentCoeff", vehicle.yaw_moment_coeff_m), ("kThrustMin", vehicle.thrust_min_N),
                        ("kThrustMax", vehicle.thrust_max_N), ("kMotorTimeConstant", vehicle.motor_time_constant_s)]:
        got = _constant(header, name)
        assert got.shape == (1,), name
        assert got[0] == pytest.approx(value, rel=1e-9, abs=1e-12), name


def test_inertia_matches_the_plant_and_is_diagonal(header, vehicle):
    inertia = np.asarray(vehicle.inertia_base_B)
    # The header gives only the diagonal: the plant's products of inertia must be zero.
    np.testing.assert_allclose(inertia - np.diag(np.diag(inertia)), 0.0, atol=1e-12)
    np.testing.assert_allclose(_constant(header, "kInertia"), np.diag(inertia), rtol=0, atol=1e-6)


def test_rotors_match_the_plant(header, vehicle):
    np.testing.assert_allclose(_constant(header, "kRotorPos").reshape(4, 3), vehicle.rotor_pos_B, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(_constant(header, "kRotorSpin"), vehicle.rotor_spin)

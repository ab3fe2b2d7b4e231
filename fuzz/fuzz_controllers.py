"""Fuzz every registered controller through the Python bindings (atheris, coverage-guided on the
Python side; the C++ cores run uninstrumented here, see ``fuzz/run_core_fuzz.sh`` for them under the
sanitizers).

Each input picks a controller, resets it at a plausible hover (finite, fuzzed within a few metres
and degrees), then feeds it up to 64 ticks of arbitrary sensor data and references: any float,
NaN, ±inf, huge values, a zero quaternion, validity flags on or off, odd mocap stamps, dt from the
controller's own period or fuzzed. A finding is an exception from ``update`` or a command that is
not 4 finite numbers inside the vehicle's thrust limits.

Run: ``python fuzz/fuzz_controllers.py -max_total_time=60 [-seed=1] [corpus_dir]`` (libFuzzer
flags). Exit status non-zero on a finding (atheris prints the input that caused it).
"""

from __future__ import annotations

import math
import sys

import atheris
import numpy as np

import importlib

from pregme.controllers.base import Reference, SensorData
from pregme.controllers.registry import CONTROLLERS, make_controller
from pregme.sim.plant import Plant

for _spec in CONTROLLERS.values():  # the adapters are imported lazily: load them all now
    importlib.import_module(_spec.factory.split(":")[0])
# The editable install's import hook defeats atheris.instrument_imports: instrument every loaded
# function's bytecode instead (the C++ cores themselves stay uninstrumented).
atheris.instrument_all()

VEHICLE = Plant().vehicle_info
NAMES = sorted(CONTROLLERS)
HOVER_P = np.array([0.0, 0.0, -2.0])


def _finite(fdp: atheris.FuzzedDataProvider, scale: float) -> float:
    return fdp.ConsumeFloatInRange(-scale, scale)


def _any(fdp: atheris.FuzzedDataProvider, scale: float) -> float:
    """Mostly plausible values, sometimes anything a float can be."""
    if fdp.ConsumeIntInRange(0, 3) == 0:
        return fdp.ConsumeFloat()  # includes NaN, ±inf, huge and tiny values
    return fdp.ConsumeFloatInRange(-scale, scale)


def _vec(fdp, n: int, scale: float, pick=_any) -> np.ndarray:
    return np.array([pick(fdp, scale) for _ in range(n)])


def _quat(fdp, pick) -> np.ndarray:
    if pick is _any and fdp.ConsumeIntInRange(0, 15) == 0:
        return np.zeros(4)
    q = np.array([1.0, 0.0, 0.0, 0.0]) + _vec(fdp, 4, 0.3, pick)
    return q


def _sensors(fdp, t: float, pick) -> SensorData:
    return SensorData(
        t=t, p_W=HOVER_P + _vec(fdp, 3, 2.0, pick), v_W=_vec(fdp, 3, 2.0, pick), q_WB=_quat(fdp, pick),
        omega_B=_vec(fdp, 3, 3.0, pick), accel_B=np.array([0.0, 0.0, -9.81]) + _vec(fdp, 3, 5.0, pick),
        joint_pos=_vec(fdp, 6, 1.5, pick), joint_vel=_vec(fdp, 6, 5.0, pick),
        mocap_stamp=t - abs(pick(fdp, 0.2)), mocap_new=fdp.ConsumeBool(),
        mocap_valid=fdp.ConsumeIntInRange(0, 7) != 0, imu_valid=fdp.ConsumeIntInRange(0, 7) != 0)


def _reference(fdp, pick) -> Reference:
    return Reference(p_W=HOVER_P + _vec(fdp, 3, 2.0, pick), v_W=_vec(fdp, 3, 1.0, pick),
                     a_W=_vec(fdp, 3, 2.0, pick), yaw=pick(fdp, 3.2), new_manoeuvre=fdp.ConsumeIntInRange(0, 15) == 0)


def _check(name: str, cmd, k: int) -> None:
    f = np.asarray(cmd.rotor_thrust_N, dtype=float)
    if f.shape != (4,) or not np.all(np.isfinite(f)):
        raise AssertionError(f"{name}: tick {k}: rotor_thrust_N={f!r} is not 4 finite numbers")
    tol = 1e-6 * (1.0 + VEHICLE.thrust_max_N)
    if np.any(f < VEHICLE.thrust_min_N - tol) or np.any(f > VEHICLE.thrust_max_N + tol):
        raise AssertionError(f"{name}: tick {k}: rotor_thrust_N={f!r} outside "
                             f"[{VEHICLE.thrust_min_N}, {VEHICLE.thrust_max_N}] N")
    if not (math.isfinite(float(cmd.thrust_N)) and np.all(np.isfinite(cmd.torque_B))):
        raise AssertionError(f"{name}: tick {k}: thrust {cmd.thrust_N!r} / torque {cmd.torque_B!r} not finite")


def test_one_input(data: bytes) -> None:
    fdp = atheris.FuzzedDataProvider(data)
    name = NAMES[fdp.ConsumeIntInRange(0, len(NAMES) - 1)]
    ctrl = make_controller(name, VEHICLE)
    period = 1.0 / ctrl.rate_hz
    ctrl.reset(_sensors(fdp, 0.0, _finite), _reference(fdp, _finite))
    t = 0.0
    for k in range(fdp.ConsumeIntInRange(1, 64)):
        dt = period if fdp.ConsumeIntInRange(0, 7) else _any(fdp, 0.05)
        t += period
        cmd = ctrl.update(_sensors(fdp, t, _any), _reference(fdp, _any), dt)
        _check(name, cmd, k)


def main(argv: list[str]) -> None:
    atheris.Setup(argv, test_one_input)
    atheris.Fuzz()


if __name__ == "__main__":
    main(sys.argv)

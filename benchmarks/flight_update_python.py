"""Cost of one pregme-flight update through the Python adapter (µs), beside pregme's and px4's.

    python benchmarks/flight_update_python.py [--updates 20000]

Each controller is reset at hover and updated with the same slowly varying sensor data (a position
tick every 2.5th call, as at 250/100 Hz). Absolute times on shared machines are noisy: compare the
ratios in one run.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pregme.controllers.base import Reference, SensorData
from pregme.controllers.registry import make_controller
from pregme.sim.plant import Plant


def cost_us(name: str, vehicle, n: int) -> float:
    ctrl = make_controller(name, vehicle)
    p0 = np.array([0.0, 0.0, -2.0])
    ref = Reference(p_W=p0)
    def sensors(t, tick):
        return SensorData(t=t, p_W=p0 + 0.01 * np.sin(t), v_W=np.zeros(3), q_WB=np.array([1.0, 0.0, 0.0, 0.0]),
                          omega_B=np.array([0.01 * np.cos(t), 0.0, 0.0]), accel_B=np.array([0.0, 0.0, -9.81]),
                          joint_pos=0.3 * np.sin(t + np.arange(6)), joint_vel=np.zeros(6), mocap_stamp=t,
                          mocap_new=tick)
    data = [sensors(k * 0.004, (2 * k) % 5 < 2) for k in range(n)]
    ctrl.reset(data[0], ref)
    dt = 1.0 / ctrl.rate_hz
    t0 = time.perf_counter()
    for s in data:
        ctrl.update(s, ref, dt)
    return (time.perf_counter() - t0) / n * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--updates", type=int, default=20000)
    args = ap.parse_args()
    vehicle = Plant().vehicle_info
    base = cost_us("pregme", vehicle, args.updates)
    print(f"pregme                {base:7.1f} us/update")
    for name in ("pregme-flight", "pregme-flight-latest", "px4"):
        c = cost_us(name, vehicle, args.updates)
        print(f"{name:21s} {c:7.1f} us/update  ({c / base:.2f} x pregme)")


if __name__ == "__main__":
    main()

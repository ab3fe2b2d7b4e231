"""ns per full PreGME update from Python: the raw binding and the pregme.control wrapper.

Usage: python benchmarks/core_update_python.py [updates]    (default 20000)
Same loop as benchmarks/core_update_bench.cpp: a crude rigid body closed around the controller
(250 Hz attitude ticks, ticks 0 and 2 of every 5 also run the 100 Hz position loop); only the
controller call is timed (per call, minus the timer's own cost).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from pregme.control import PreGMEController, core
from pregme.control.config import get_preset

sys.path.insert(0, "tests")
from reference_pregme import paper_like_vehicle, rot_from_quat  # noqa: E402

DT = 0.004


def _loop(n: int, call) -> tuple[float, float]:
    m, inertia = 7.926, np.array([0.19, 0.18, 0.29])
    p, v, q, w = np.array([0.0, 0, -1.5]), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3)
    total = timer = 0.0
    for k in range(n):
        tick = k % 5 in (0, 2)
        t0 = time.perf_counter_ns()
        T, tau = call(p, v, q, w, tick)
        t1 = time.perf_counter_ns()
        t2 = time.perf_counter_ns()
        total += t1 - t0
        timer += t2 - t1
        R = rot_from_quat(q)
        v = v + DT * (np.array([0, 0, 9.81]) - T / m * R[:, 2])
        p = p + DT * v
        w = w + DT * tau / inertia
        q = q + DT * 0.5 * np.array([-q[1:] @ w, *(q[0] * w + np.cross(q[1:], w))])
        q = q / np.linalg.norm(q)
    return (total - timer) / n, timer / n


def main(n: int) -> None:
    vehicle = paper_like_vehicle()
    pd, z = np.array([0.1, -0.1, -1.4]), np.zeros(3)
    start = (np.array([0.0, 0, -1.5]), np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3))

    raw = core._core.PreGMEController(core.core_params(get_preset("paper"), vehicle))
    raw.reset(*start, pd, z, z, 0.0)

    def call_raw(p, v, q, w, tick):
        f, T, tau, _ = raw.update(p, v, q, w, pd, z, z, 0.0, DT, tick)
        return T, tau

    ns, t = _loop(n, call_raw)
    print(f"python raw binding  {n} updates: {ns:.0f} ns/update (timer cost {t:.0f} ns subtracted)")

    for check in (True, False):
        ctrl = PreGMEController(vehicle, "paper")
        ctrl.reset(*start, pd)

        def call_wrapped(p, v, q, w, tick, ctrl=ctrl, check=check):
            out = ctrl.update(p, v, q, w, pd, z, z, 0.0, dt=DT, position_tick=tick, check=check)
            return out.thrust, out.torque

        ns, t = _loop(n, call_wrapped)
        print(f"python wrapper      {n} updates: {ns:.0f} ns/update (check={check}; timer {t:.0f} ns subtracted)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20000)

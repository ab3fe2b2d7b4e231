"""ns per full PreGME update from Python: the raw binding and the pregme.control wrapper.

Usage: python benchmarks/core_update_python.py [updates]    (default 20000)
Same tick pattern as benchmarks/core_update_bench.cpp (250 Hz attitude, 100 Hz position).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from pregme.control import PreGMEController, core
from pregme.control.config import get_preset

sys.path.insert(0, "tests")
from reference_pregme import paper_like_vehicle  # noqa: E402


def main(n: int) -> None:
    vehicle = paper_like_vehicle()
    p0, v0, w0 = np.array([0.0, 0, -1.5]), np.zeros(3), np.zeros(3)
    pd, z = np.array([0.8, -0.8, -0.7]), np.zeros(3)
    q0 = np.array([1.0, 0, 0, 0])
    s = np.sin(0.01 * (np.arange(n) % 1000))
    ps = np.stack([0.3 * s, 0 * s, -1.5 + 0 * s], 1)
    vs = np.stack([0 * s, 0.2 * s, 0 * s], 1)
    qs = np.stack([np.ones(n), 0.05 * s, -0.03 * s, 0.02 * np.ones(n)], 1)
    ws = np.stack([0.1 * s, -0.2 * s, 0.05 * np.ones(n)], 1)
    ticks = [(k % 5 in (0, 2)) for k in range(n)]

    raw = core._core.PreGMEController(core.core_params(get_preset("paper"), vehicle))
    raw.reset(p0, v0, q0, w0, pd, z, z, 0.0)
    t0 = time.perf_counter()
    for k in range(n):
        raw.update(ps[k], vs[k], qs[k], ws[k], pd, z, z, 0.0, 0.004, ticks[k])
    t1 = time.perf_counter()
    print(f"python raw binding  {n} updates: {(t1 - t0) / n * 1e9:.0f} ns/update")

    ctrl = PreGMEController(vehicle, "paper")
    ctrl.reset(p0, v0, q0, w0, pd)
    t0 = time.perf_counter()
    for k in range(n):
        ctrl.update(ps[k], vs[k], qs[k], ws[k], pd, z, z, 0.0, dt=0.004, position_tick=ticks[k])
    t1 = time.perf_counter()
    print(f"python wrapper      {n} updates: {(t1 - t0) / n * 1e9:.0f} ns/update (checked input)")

    t0 = time.perf_counter()
    for k in range(n):
        ctrl.update(ps[k], vs[k], qs[k], ws[k], pd, z, z, 0.0, dt=0.004, position_tick=ticks[k], check=False)
    t1 = time.perf_counter()
    print(f"python wrapper      {n} updates: {(t1 - t0) / n * 1e9:.0f} ns/update (check=False)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20000)

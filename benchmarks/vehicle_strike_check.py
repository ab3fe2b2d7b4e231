"""The strike rule's cost at load and its clearance on the shipped and example vehicles.

    python benchmarks/vehicle_strike_check.py

Prints, per vehicle, the clearance the load check finds (``LOAD_SAMPLES`` random configurations
and the joint box's corners) beside ``pregme vehicle``'s default search (4000), and the check's
wall time (median of 5; it runs once per process and vehicle geometry, then it is cached).
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from pregme.sim import arm_clearance as ac
from pregme.sim import model_builder as mb

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "vehicles"


def main() -> None:
    names = ["paper", "q940"] + sorted(str(p) for p in EXAMPLES.glob("*.toml"))
    for name in names:
        params = mb.load_parameters(name)
        times = []
        for _ in range(5):
            t = time.perf_counter()
            at_load = ac.arm_rotor_clearance(params, samples=ac.LOAD_SAMPLES)
            times.append(time.perf_counter() - t)
        wide = ac.arm_rotor_clearance(params, samples=4000)
        print(f"{Path(name).stem:>24}: clearance {at_load.clearance_m * 100:5.1f} cm at load "
              f"({at_load.samples} configurations), {wide.clearance_m * 100:5.1f} cm with {wide.samples}; "
              f"load check {statistics.median(times) * 1e3:.0f} ms")


if __name__ == "__main__":
    main()

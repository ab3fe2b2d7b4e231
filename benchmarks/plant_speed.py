"""Cost of Plant.step (motor lag, joint PID, ground truth) against a bare mj_step loop of the same model.

Both loops run in the same process, one after the other, on the same model; the ratio is what
matters (absolute times on shared machines are noisy). The arm tracks the fast swing.

Run:  python benchmarks/plant_speed.py [--steps 20000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from pregme.scenarios.arm_profiles import get_profile
from pregme.sim.plant import Plant


def bare_steps_per_s(plant: Plant, steps: int) -> float:
    m = plant.model
    d = mujoco.MjData(m)
    d.qpos[:] = plant.data.qpos
    d.ctrl[:4] = plant.vehicle_info.mass_total_kg * 9.81 / 4
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    return steps / (time.perf_counter() - t0)


def plant_steps_per_s(plant: Plant, steps: int, with_truth: bool) -> float:
    prof = get_profile("fast_swing")
    plant.reset(p_W=np.array([0.0, 0.0, -1.5]))
    plant.hold_base(True)
    refs = [prof.reference(k * plant.physics_dt) for k in range(steps)]
    t0 = time.perf_counter()
    for q, qd in refs:
        plant.set_arm_reference(q, qd)
        plant.step()
        if with_truth:
            plant.truth()
    return steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    plant = Plant()
    bare, step_only, full = [], [], []
    for _ in range(args.repeats):
        bare.append(bare_steps_per_s(plant, args.steps))
        step_only.append(plant_steps_per_s(plant, args.steps, with_truth=False))
        full.append(plant_steps_per_s(plant, args.steps, with_truth=True))
    b, s, f = (float(np.median(x)) for x in (bare, step_only, full))
    print(f"bare mj_step            {b:10.0f} steps/s")
    print(f"Plant.step              {s:10.0f} steps/s   ratio {b / s:.2f}x the bare cost")
    print(f"Plant.step + truth()    {f:10.0f} steps/s   ratio {b / f:.2f}x the bare cost")
    print(f"(median of {args.repeats} runs of {args.steps} steps, physics_dt {plant.physics_dt} s)")


if __name__ == "__main__":
    main()

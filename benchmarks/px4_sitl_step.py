"""What ``pregme px4-sim`` adds per 250 Hz lockstep step over run_trial's compiled loop.

The peer plays PX4 in another process (tests/px4_peer.Px4Peer: pymavlink, a hover controller on
the ground truth), so its own work is not ours. ``fly_px4`` measures, over the trial phase, its
wall time per sensor step with and without the time it waited for the peer's answer
(``info["trial_wall"]``); "ours" is the simulator side alone: physics, sensors, packing,
sending, parsing, recording. The compiled loop's cost per 4 ms step comes from two run_trial
durations (their difference, so that set-up cancels), flying the same scenario with the ``px4``
controller (our port of the v1.13 cascade; its controller work is in that number, ours has none).

    python benchmarks/px4_sitl_step.py [--scenario setpoint] [--duration 10] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

PEER = """
import sys, numpy as np
sys.path.insert(0, {tests!r})
from px4_peer import Px4Peer
from pregme.sim.plant import Plant
from pregme.scenarios import load_scenario
p = np.array(load_scenario({scenario!r}).start_p_W) + [0.0, 0.0, -0.03]
Px4Peer({port}, Plant(vehicle="paper").vehicle_info, p)._run()
"""


def px4_sim_step(scenario: str, duration: float, instance: int) -> dict:
    from pregme.sim.px4_sitl import Px4SimOptions, fly_px4

    peer = subprocess.Popen([sys.executable, "-c", PEER.format(tests=str(ROOT / "tests"), scenario=scenario,
                                                              port=4560 + instance)])
    try:
        r = fly_px4(scenario, duration_s=duration, perturb=False,
                    options=Px4SimOptions(instance=instance, offboard=False, settle_s=0.5))
    finally:
        peer.wait(30)
    if r.status.name != "OK":
        raise SystemExit(f"px4-sim trial ended {r.status.name}: {r.message}")
    return r.info["trial_wall"]


def compiled_step_us(scenario: str, duration: float) -> float:
    from pregme.sim.runner import run_trial

    import time

    def wall(d):
        c0 = time.process_time()
        r = run_trial(scenario, "px4", seed=0, duration_s=d, perturb=False, runner="compiled")
        assert r.status.name == "OK", r.message
        return r.wall_time_s, time.process_time() - c0

    short = [wall(1.0) for _ in range(2)]
    long = [wall(1.0 + duration) for _ in range(2)]
    steps = duration / 0.004
    return {"wall_per_step_us": 1e6 * (min(w for w, _ in long) - min(w for w, _ in short)) / steps,
            "cpu_per_step_us": 1e6 * (min(c for _, c in long) - min(c for _, c in short)) / steps}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="setpoint")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--instance", type=int, default=77)
    a = ap.parse_args()
    runs = [px4_sim_step(a.scenario, a.duration, a.instance) for _ in range(a.repeats)]
    base = [compiled_step_us(a.scenario, a.duration) for _ in range(a.repeats)]
    def med(rows, key):
        return statistics.median(r[key] for r in rows)
    out = {"scenario": a.scenario, "duration_s": a.duration, "repeats": a.repeats,
           "px4_sim_ours_wall_per_step_us": med(runs, "ours_per_step_us"),
           "px4_sim_cpu_per_step_us": med(runs, "cpu_per_step_us"),
           "px4_sim_total_wall_per_step_us": med(runs, "per_step_us"),
           "px4_sim_real_time_factor": med(runs, "real_time_factor"),
           "compiled_run_trial_wall_per_step_us": med(base, "wall_per_step_us"),
           "compiled_run_trial_cpu_per_step_us": med(base, "cpu_per_step_us"),
           "added_wall_per_step_us": med(runs, "ours_per_step_us") - med(base, "wall_per_step_us"),
           "added_cpu_per_step_us": med(runs, "cpu_per_step_us") - med(base, "cpu_per_step_us"),
           "runs": runs, "compiled_runs": base}
    print(json.dumps(out, indent=1, default=float))


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()

"""Closed-loop simulation speed against the bare physics of the same model, in the same run.

Prints steps per second (1 step = 1 physics step of ``Plant.physics_dt``) for:

1. ``bare mj_step``:   ``mujoco.mj_step`` on the plant's model, nothing else, one Python call per
   step (the baseline of every ratio), and ``bare mj_step, one call``: the same steps in one
   ``mj_step(m, d, nstep)`` call (MuJoCo's own C loop: the physics alone; its ratio is the last column);
2. ``plant.step``:     the plant's single step (motor lag and joint PID run inside MuJoCo), and
   the same with ``Plant.truth()`` read at the recording rate (100 Hz);
3. ``closed loop, <name>``: a whole trial of the scenario with a controller (the test PD controller
   from ``tests/`` and every registered controller that builds here), its set-up taken out;
4. ``runner without <name>'s updates``: the same with the controller's own ``update`` time taken
   out (measured around each call): the cost of the runner itself (sensors, estimator, reference,
   recording, stop checks, arm references) on top of ``plant.step``;
5. ``compiled loop, <name>``: the same trial flown by the compiled runner (``run_trial(...,
   runner="compiled")``, :mod:`pregme.sim.compiled`): sensors, estimator, truth at the recording
   rate, stop checks and recording all on, as in 3; its set-up (measured on a 10 ms trial of the
   same controller) taken out the same way. The Python-runner rows (3, 4) are the loop as it was
   before the compiled one landed (``runner="python"``; a wrapped controller such as the timing
   wrapper here always flies there).

and each one's cost relative to the bare physics (``ratio = bare steps/s ÷ steps/s``). Absolute
numbers on a shared machine are noisy; the ratios are what to compare. Times are this process's
CPU time (``time.process_time``: other processes on a shared machine do not count), each figure the
best of ``--repeat`` runs.

Usage::

    python benchmarks/sim_closed_loop.py [--seconds 4] [--repeat 3] [--controllers pregme px4]

Measured (2026-12-13, shared 2-core machine, ``--seconds 4 --repeat 5``, ratios to the same
model's bare ``mj_step``), before and after moving the motor lag and joint PID into MuJoCo and
batching the physics steps between the runner's events, in the same session: ``plant.step``
3.2-3.3 -> 1.02-1.03; closed loop with pregme 7.4-7.8 -> 3.8-4.1 (runner alone 6.8-7.2 -> 3.3-3.5),
with px4 (1 kHz) 16.1-16.5 -> 9.2-10.0, with the test PD controller 10.3-10.5 -> 6.4-6.6. The
native PID and lag make the bare step itself about 5 % slower (108k -> 102k steps/s).

Measured (2026-12-17, shared 2-core machine under a load average of 10-15, ``--seconds 4 --repeat 5``,
one run): the compiled loop 0.86-0.98x the bare ``mj_step`` (0.90-1.03x MuJoCo's own loop in one
call) for pregme 0.89, pregme-checked 0.91, px4 0.97, indi 0.98, pregme-flight 0.86, with sensors,
estimator, truth at 100 Hz, stop checks and recording on; the Python runner in the same run 5.7,
6.3, 15.0, 7.8, 6.7. The landed benchmark (before the compiled loop), same session: 6.2, 6.2,
13.7, 8.2, 6.8 (the issue's quieter-machine numbers were 4.1 for pregme, 8.3 for px4).

Measured (2026-12-23, shared 2-core machine under a load average of 7-10, ``--controllers pregme
px4 indi --plants ideal lab --seconds 8 --repeat 3``, one run): the ``lab`` plant profile
(docs/real-flights.md) costs 1.12x ``ideal`` in the compiled loop with pregme, 1.17x with px4
(1 kHz commands), 1.15x with indi. The vibration's making and the aerodynamics at 250 Hz are
in that figure. A first version with MuJoCo's fluid model and 12 rotor-drag actuators cost
1.37-1.50x.

Measured (2026-12-23, shared 2-core machine, load average ~2, ``--controllers pregme px4 --seconds 4
--repeat 3``, three runs each, before and after interleaved): the compiled loop with N rotors and k
joints at run time (issue 22: fixed arrays of 8, only the first N/k used) against main at 00c8162,
paper vehicle: pregme 0.93, 0.91, 0.99 before -> 0.91, 0.91, 0.92 after; px4 0.98, 0.94, 0.97 ->
0.99, 0.98, 0.99 (ratios to the bare ``mj_step``): unchanged within the noise. Again with the
N-templated controllers merged (n22-core at 3097668), two runs each, load average ~3: pregme 0.88,
0.93 before -> 0.92, 0.93 after; px4 0.93, 0.99 -> 0.98, 0.99.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from pregme.scenarios import load_scenario
from pregme.sim.plant import Plant
from pregme.sim.runner import run_trial

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


class Timed:
    """Wraps a controller and adds up the wall time spent in its ``update``."""

    def __init__(self, inner):
        self.inner = inner
        self.name = inner.name
        self.rate_hz = inner.rate_hz
        self.update_s = 0.0

    def reset(self, sensors, ref):
        self.inner.reset(sensors, ref)

    def update(self, sensors, ref, dt):
        t0 = time.process_time()
        cmd = self.inner.update(sensors, ref, dt)
        self.update_s += time.process_time() - t0
        return cmd


def best_rate(fn, steps: int, repeat: int) -> float:
    best = 0.0
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = max(best, steps / (time.process_time() - t0))
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=4.0, help="simulated seconds per measurement")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scenario", default="circle")
    ap.add_argument("--controllers", nargs="*", default=["pregme", "pregme-checked", "px4", "indi", "pregme-flight"],
                    help="registered controllers to time as well (skipped if they do not build)")
    ap.add_argument("--plants", nargs="*", default=["ideal"], metavar="ideal|lab|FILE.toml",
                    help="plant profiles of the compiled-loop rows (each after the first also as a "
                         "cost ratio to the first, same controller, same run)")
    args = ap.parse_args(argv)

    plant = Plant()
    steps = int(round(args.seconds / plant.physics_dt))
    vinfo = plant.vehicle_info
    hover = np.full(4, vinfo.mass_total_kg * vinfo.gravity_mps2 / 4)

    def bare():
        plant.reset(p_W=[0.0, 0.0, -1.5])
        m, d = plant.model, plant.data
        d.ctrl[:] = 0.0
        d.ctrl[plant._rotor_act] = hover  # rotors at hover, joints unactuated
        for _ in range(steps):
            mujoco.mj_step(m, d)

    def bare_one_call():
        plant.reset(p_W=[0.0, 0.0, -1.5])
        m, d = plant.model, plant.data
        d.ctrl[:] = 0.0
        d.ctrl[plant._rotor_act] = hover
        mujoco.mj_step(m, d, steps)

    def plant_only():
        plant.reset(p_W=[0.0, 0.0, -1.5])
        plant.set_rotor_commands(hover)
        for _ in range(steps):
            plant.step()

    def plant_truth():  # what the runner reads from the plant in full: the truth at 100 Hz
        plant.reset(p_W=[0.0, 0.0, -1.5])
        plant.set_rotor_commands(hover)
        for k in range(1, steps + 1):
            plant.step()
            if k % 10 == 0:
                plant.truth()

    rows = [("bare mj_step", best_rate(bare, steps, args.repeat), ""),
            ("bare mj_step, one call", best_rate(bare_one_call, steps, args.repeat), ""),
            ("plant.step", best_rate(plant_only, steps, args.repeat), ""),
            ("plant.step + truth() at 100 Hz", best_rate(plant_truth, steps, args.repeat), "")]

    sc = load_scenario(args.scenario)
    from hover_controller import HoverController
    from pregme.controllers.registry import make_controller

    factories = {"test-pd": lambda: HoverController(vinfo)}
    for name in args.controllers:
        try:
            make_controller(name, vinfo)
        except Exception as err:  # not built here: say so, time the others
            print(f"# {name}: skipped ({type(err).__name__}: {err})")
            continue
        factories[name] = lambda n=name: make_controller(n, vinfo)

    def trial_time(factory, seconds):
        ctrl = Timed(factory())
        t0 = time.process_time()
        r = run_trial(sc, ctrl, seed=0, duration_s=seconds, runner="python")
        return time.process_time() - t0, ctrl.update_s, r

    def compiled_time(name, seconds, plant="ideal"):
        t0 = time.process_time()
        r = run_trial(sc, name, seed=0, duration_s=seconds, runner="compiled", plant_profile=plant)
        return time.process_time() - t0, r

    # Set-up (model compile, sensors, first update) measured on a 10 ms trial and taken out.
    setup_s = min(trial_time(factories["test-pd"], 0.01)[0] for _ in range(args.repeat))
    for name, factory in factories.items():
        best = None
        for _ in range(args.repeat):
            total, ctrl_s, r = trial_time(factory, args.seconds)
            if best is None or total < best[0]:
                best = (total, ctrl_s, r)
        total, ctrl_s, r = best
        n = r.info["steps"]
        loop_s = max(total - setup_s, 1e-9)
        note = "" if r.status.name == "OK" else f"  (ended {r.status.name} after {n} steps)"
        rows.append((f"closed loop, {name}", n / loop_s, note))
        rows.append((f"  runner without {name}'s updates", n / max(loop_s - ctrl_s, 1e-9), ""))
    profile_ratios = []
    for name in [n for n in factories if n != "test-pd"]:
        first = None
        for plant_name in args.plants:
            setup_c = min(compiled_time(name, 0.01, plant_name)[0] for _ in range(args.repeat))
            total, r = min((compiled_time(name, args.seconds, plant_name) for _ in range(args.repeat)),
                           key=lambda x: x[0])
            n = r.info["steps"]
            note = "" if r.status.name == "OK" else f"  (ended {r.status.name} after {n} steps)"
            rate = n / max(total - setup_c, 1e-9)
            suffix = "" if args.plants == ["ideal"] else f", {plant_name}"
            rows.append((f"compiled loop, {name}{suffix}", rate, note))
            if first is None:
                first = rate
            else:
                profile_ratios.append(f"{name}: {plant_name} costs {first / rate:.2f}x {args.plants[0]}")

    bare_rate, c_rate = rows[0][1], rows[1][1]
    print(f"# {args.scenario}, {args.seconds:g} s simulated per run, physics dt {plant.physics_dt:g} s, "
          f"best of {args.repeat}; set-up {1e3 * setup_s:.0f} ms per trial (not in the rates)")
    print(f"{'loop':<40} {'steps/s':>10} {'ratio to bare':>14} {'to one call':>12}")
    for name, rate, note in rows:
        print(f"{name:<40} {rate:>10.0f} {bare_rate / rate:>14.2f} {c_rate / rate:>12.2f}{note}")
    for line in profile_ratios:
        print(f"# {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

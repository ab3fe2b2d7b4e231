"""How far a change to the C++ core moves its behaviour: one closed-loop trial against a saved one.

Records a trial with the installed ``pregme._core`` (``--save FILE``), then, after rebuilding the
core with the change (``pip install .``), flies the same trial again and prints the largest
differences (``--compare FILE``): commanded rotor thrusts (N), position (m), attitude (the
rotation angle between the two attitudes, rad), at every recorded sample (250 Hz). Both flights
see the same seed, plant and sensor noise, so any difference comes from the core; in closed loop
it feeds back into the states both cores see, so this bounds the change of the whole trial.

    python benchmarks/core_cost_equivalence.py --save /tmp/before.npz   # old core installed
    pip install .                                                      # the new core
    python benchmarks/core_cost_equivalence.py --compare /tmp/before.npz

Used for the cheaper update of issue 15 (README, Embedded: "Cost per update").
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def fly(scenario: str, seed: int, duration_s: float) -> dict[str, np.ndarray]:
    from pregme.sim.runner import run_trial

    r = run_trial(scenario, "pregme", seed=seed, duration_s=duration_s, record_hz=250.0)
    if r.status.name != "OK":
        raise SystemExit(f"trial did not complete: {r.status.name}: {r.message}")
    s = r.series
    return {k: np.asarray(s[k], dtype=float) for k in ("t", "rotor_cmd", "p", "q")}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--save", help="fly with the installed core and store the series here (.npz)")
    g.add_argument("--compare", help="fly with the installed core and compare with this stored flight")
    ap.add_argument("--scenario", default="setpoint")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--duration", type=float, default=6.0, help="s (default 6)")
    a = ap.parse_args(argv)
    now = fly(a.scenario, a.seed, a.duration)
    if a.save:
        np.savez(a.save, **now)
        print(f"saved {len(now['t'])} samples of {a.scenario} seed {a.seed} to {a.save}")
        return 0
    old = dict(np.load(a.compare))
    if old["t"].shape != now["t"].shape or not np.array_equal(old["t"], now["t"]):
        print("the stored flight has other sample times: same --scenario, --seed, --duration?", file=sys.stderr)
        return 2
    d_rotor = np.abs(now["rotor_cmd"] - old["rotor_cmd"])
    d_p = np.linalg.norm(now["p"] - old["p"], axis=1)
    # Angle of q_old⁻¹ ⊗ q_new from its vector part (accurate near zero, unlike arccos of a dot).
    w0, v0, w1, v1 = old["q"][:, 0], old["q"][:, 1:], now["q"][:, 0], now["q"][:, 1:]
    vec = w0[:, None] * v1 - w1[:, None] * v0 - np.cross(v0, v1)
    d_att = 2.0 * np.arcsin(np.clip(np.linalg.norm(vec, axis=1), 0.0, 1.0))
    k = int(np.argmax(d_rotor.max(axis=1)))
    print(f"{a.scenario} seed {a.seed}, {a.duration:g} s, {len(now['t'])} samples at 250 Hz, new core vs stored:")
    print(f"  max |d rotor_cmd| = {d_rotor.max():.3e} N (at t = {now['t'][k]:.3f} s; "
          f"rotor commands up to {np.abs(old['rotor_cmd']).max():.1f} N)")
    print(f"  max |d p|         = {d_p.max():.3e} m")
    print(f"  max attitude diff = {d_att.max():.3e} rad")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

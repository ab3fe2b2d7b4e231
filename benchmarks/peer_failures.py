"""Why a peer fails a scenario (issue 12 item 5): fly it on evaluation seeds and measure what gives.

For each (scenario, row) it flies ``--seeds`` evaluation trials (defaults, or the shipped tuned preset
with ``--tuned``) and prints, per trial: how it ended and when; the rotors' time at their limits
(``thrust_max_N`` / ``thrust_min_N``, from 1 s before the end); the peak tilt, attitude and position
errors and their times; the dominant roll/pitch-rate frequency over the last 2 s (a limit cycle
shows as one sharp peak); and, on the cart, whether the cart was held and how far it moved.

    python benchmarks/peer_failures.py --cases cart:indi cart:px4 cart:baseline-2 setpoint:indi@q940 \\
        --seeds 3 [--tuned]
"""

from __future__ import annotations

import argparse
import math

import numpy as np


def tilt_deg(q: np.ndarray) -> np.ndarray:
    """Angle between body z and world z, deg, from quaternions (w, x, y, z)."""
    w, x, y, z = q.T
    return np.degrees(np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0)))


def dominant_hz(t: np.ndarray, x: np.ndarray) -> float:
    if t.size < 16:
        return math.nan
    x = x - x.mean()
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size)))
    f = np.fft.rfftfreq(x.size, d=float(np.median(np.diff(t))))
    return float(f[1:][np.argmax(spec[1:])])


def diagnose(scenario: str, controller: str, seed: int, *, vehicle: str, options: dict, label: str) -> str:
    from pregme.sim.plant import Plant
    from pregme.sim.runner import run_trial

    info = Plant(vehicle=vehicle).vehicle_info
    r = run_trial(scenario, controller, seed=seed, vehicle=vehicle, controller_options=options)
    s = r.series
    t = np.asarray(s["t"])
    status = getattr(r.status, "name", str(r.status))
    out = [f"{scenario:9s} {label:18s} seed {seed}: {status} {r.message or ''}".rstrip()]
    if t.size == 0:
        return out[0]
    thrust = np.asarray(s["rotor_cmd"])
    hi, lo = info.thrust_max_N, info.thrust_min_N
    sat = (thrust >= hi - 1e-6) | (thrust <= lo + 1e-6)
    end = t[-1]
    last = t >= end - 1.0
    first_sat = t[np.argmax(sat.any(axis=1))] if sat.any() else math.nan
    tilt = tilt_deg(np.asarray(s["q"]))
    err = 100 * np.linalg.norm(np.asarray(s["err"]), axis=1)
    qerr = np.linalg.norm(np.asarray(s["q_err_v"]), axis=1)
    qerr = np.where(np.isfinite(qerr), qerr, 0.0)  # logged by the PreGME family only
    om = np.asarray(s["omega"])
    late = t >= end - 2.0
    out.append(f"    rotors at a limit: {100 * sat.any(axis=1).mean():.1f} % of the flight, "
               f"{100 * sat[last].any(axis=1).mean():.0f} % of its last second; first at t = {first_sat:.2f} s")
    k = int(np.argmax(tilt))
    out.append(f"    peak tilt {tilt[k]:.1f} deg at t = {t[k]:.2f} s; peak |e| {err.max():.1f} cm at "
               f"t = {t[int(np.argmax(err))]:.2f} s; peak |q_err_v| {qerr.max():.3f} at t = {t[int(np.argmax(qerr))]:.2f} s")
    e = 100 * np.asarray(s["err"])
    ks = int(np.argmax(sat.any(axis=1))) if sat.any() else -1
    out.append(f"    error (x, y, z) cm at the first saturation: ({', '.join(f'{v:.1f}' for v in e[ks])}), at the "
               f"end: ({', '.join(f'{v:.1f}' for v in e[-1])})")
    out.append(f"    last 2 s: roll/pitch rate dominant {dominant_hz(t[late], om[late, 0]):.2f} / "
               f"{dominant_hz(t[late], om[late, 1]):.2f} Hz, peak |omega| {np.abs(om[late]).max():.2f} rad/s; "
               f"mean thrust {np.asarray(s['T'])[late].mean():.1f} N (hover {info.mass_total_kg * info.gravity_mps2:.1f} N)")
    if "obj_cart_p" in s:
        cp = np.asarray(s["obj_cart_p"])
        held = np.asarray(s["obj_cart_held"]).astype(bool)
        out.append(f"    cart held {100 * held.mean():.0f} % of the flight (from t = "
                   f"{t[np.argmax(held)] if held.any() else math.nan:.2f} s), moved {np.linalg.norm(cp[-1] - cp[0]):.2f} m; "
                   f"position error at the end {err[-1]:.1f} cm")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", required=True, metavar="SCENARIO:CONTROLLER[@VEHICLE]")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--tuned", action="store_true", help="fly the shipped tuned preset of each controller")
    args = ap.parse_args()
    from pregme.experiments.tune_controller import shipped_presets

    shipped = {c: o for _, c, o in shipped_presets()}
    for case in args.cases:
        scenario, _, rest = case.partition(":")
        controller, _, vehicle = rest.partition("@")
        options, label = {}, controller
        if args.tuned:
            if controller not in shipped:
                print(f"{case}: no shipped tuned preset")
                continue
            options, label = shipped[controller], f"{controller} (tuned)"
        for seed in range(args.seeds):
            print(diagnose(scenario, controller, seed, vehicle=vehicle or "paper", options=options, label=label),
                  flush=True)


if __name__ == "__main__":
    main()

"""Why pregme-flight fails two (preset, scenario) pairs on q940, and which single parameter would
change that: fly each failing pair with the reference's parameters and with one parameter changed,
over several seeds, and print what the rotors did.

    python benchmarks/flight_q940_failures.py [--seeds 3] [--vehicle q940]

Columns: trials that ended ok; the first failure's reason; the share of recorded samples (after the
setpoint step for setpoint, over the pull for cart, up to the end or the failure) with the mixer
saturated (some motor at 0 or 1, status bit 32) and with a normalised torque clipped at ±1
(bit 16); the lowest collective thrust over weight there; the largest tilt. The one-parameter
variants are diagnoses, not presets: each departs from the reference.
"""

from __future__ import annotations

import argparse

import numpy as np

from pregme.controllers.flight import STATUS_MIXER_SATURATED, STATUS_TORQUE_CLIPPED

#: (scenario, registry name, window start s, variants: label -> controller options)
CASES = (
    ("setpoint", "pregme-flight", 2.0, {
        "reference (v1.13 port)": {},
        "z gains of the latest module (K_p,z 1.6, Λ_p,z 2.4)": {"K_p": [3.0, 3.0, 1.6], "Lambda_p": [2.0, 2.0, 2.4]},
        "TAU_COE = the vehicle's unit torque": {"tau_coe": "vehicle"},
        "THR_MIN 0.4 (the latest module's)": {"thr_min": 0.4},
    }),
    ("cart", "pregme-flight-latest", 8.0, {
        "reference (latest module)": {},
        "TAU_COE = the vehicle's unit torque": {"tau_coe": "vehicle"},
        "inertia = the vehicle's base inertia": {"inertia": "vehicle"},
    }),
)


def _tilt_deg(q: np.ndarray) -> np.ndarray:
    x, y = q[:, 1], q[:, 2]
    return np.degrees(np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3, help="evaluation seeds 0..N-1 (default 3)")
    ap.add_argument("--vehicle", default="q940")
    args = ap.parse_args()

    from pregme.sim.plant import Plant
    from pregme.sim.runner import run_trial

    vi = Plant(vehicle=args.vehicle).vehicle_info
    weight = vi.mass_total_kg * vi.gravity_mps2
    print(f"vehicle {args.vehicle}: weight {weight:.1f} N, rotors 4 × {vi.thrust_max_N:.1f} N "
          f"(T/W {4 * vi.thrust_max_N / weight:.2f}), {args.seeds} seeds\n")
    print("| scenario | controller | variant | ok | first failure | mixer saturated | torque clipped | "
          "min T/W | max tilt (deg) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for scenario, name, t0, variants in CASES:
        for label, options in variants.items():
            ok, reason, sat, clip, tmin, tilt = 0, "–", [], [], [], []
            for seed in range(args.seeds):
                r = run_trial(scenario, name, seed=seed, vehicle=args.vehicle, controller_options=options or None)
                s = r.series
                w = s["t"] >= t0
                flags = s["ctrl_status"][w].astype(int)
                sat.append(np.mean(flags & STATUS_MIXER_SATURATED > 0))
                clip.append(np.mean(flags & STATUS_TORQUE_CLIPPED > 0))
                tmin.append(float(np.min(s["T"][w])) / weight)
                tilt.append(float(np.max(_tilt_deg(s["q"][w]))))
                if r.status.name == "OK":
                    ok += 1
                elif reason == "–":
                    reason = f"{r.status.name.lower()}: {r.message}"
            print(f"| {scenario} | {name} | {label} | {ok}/{args.seeds} | {reason} | {np.mean(sat):.0%} | "
                  f"{np.mean(clip):.0%} | {min(tmin):.2f} | {max(tilt):.0f} |", flush=True)


if __name__ == "__main__":
    main()

"""Peaks the arm profiles reach on the plant, beside the paper's numbers.

The base is held still in the world (``Plant.hold_base``), rotors at hover thrust; the joint PID
tracks each profile; the end-effector motion relative to the base is recorded every physics step
after the fade-in. ``staff_twirl`` runs with the staff, ``shake`` with the shaker in the gripper.

Run:  python benchmarks/plant_arm_profile_peaks.py [--duration 10]
"""

from __future__ import annotations

import argparse

from pregme.scenarios.arm_profiles import get_profile, list_profiles, measure_peaks

def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="seconds of motion per profile")
    args = ap.parse_args()
    for name in list_profiles():
        peaks = measure_peaks(name, args.duration)
        paper = get_profile(name).paper_peaks
        print(f"{name}:")
        for key, value in peaks.items():
            ref = f"   (paper {paper[key]})" if key in paper else ""
            print(f"  {key:32s} {value if isinstance(value, dict) else round(value, 3)}{ref}")


if __name__ == "__main__":
    main()

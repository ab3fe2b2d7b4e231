"""Peaks the arm profiles reach on the plant, beside the paper's numbers.

The base is held still in the world (``Plant.hold_base``), rotors at hover thrust; the joint PID
tracks each profile; the end-effector motion relative to the base is recorded every physics step
after the fade-in. ``staff_twirl`` runs with the staff, ``shake`` with the shaker in the gripper.

Run:  python benchmarks/plant_arm_profile_peaks.py [--duration 10]
"""

from __future__ import annotations

import argparse

import numpy as np

from pregme.sim.arm_profiles import get_profile, list_profiles
from pregme.sim.plant import Plant

PAYLOAD_OF_PROFILE = {"staff_twirl": "staff", "shake": "shaker"}


def measure_peaks(profile_name: str, duration_s: float = 10.0, physics_dt: float = 0.001) -> dict:
    """Run one profile with the base held; return peak end-effector numbers and the joint tracking error."""
    prof = get_profile(profile_name)
    plant = Plant(payload=PAYLOAD_OF_PROFILE.get(profile_name), physics_dt=physics_dt)
    plant.reset(p_W=np.array([0.0, 0.0, -1.5]))
    plant.hold_base(True)
    n = int(round(duration_s / physics_dt))
    speed, ang, acc, qd6, err = [], [], [], [], []
    for k in range(n):
        t = k * physics_dt
        plant.set_arm_reference(*prof.reference(t))
        plant.step()
        if t >= prof.ramp_s + 0.5:
            tr = plant.truth()
            speed.append(np.linalg.norm(tr.ee_vel_rel_B))
            ang.append(np.linalg.norm(tr.ee_angvel_rel_B))
            acc.append(np.linalg.norm(tr.ee_acc_rel_B))
            qd6.append(abs(tr.joint_vel[5]))
            err.append(np.max(np.abs(tr.joint_pos - tr.joint_ref)))
    return {
        "ee_speed_mps": float(np.max(speed)),
        "ee_angular_speed_radps": float(np.max(ang)),
        "ee_accel_mps2": float(np.max(acc)),
        "ee_accel_p99_mps2": float(np.percentile(acc, 99)),
        "last_joint_speed_radps": float(np.max(qd6)),
        "max_joint_tracking_error_rad": float(np.max(err)),
        "warnings": plant.warnings(),
    }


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

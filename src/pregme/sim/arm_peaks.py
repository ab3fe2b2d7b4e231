"""What an arm profile does on the plant: peak end-effector speeds and accelerations, base held still."""

from __future__ import annotations

import numpy as np

from pregme.scenarios.arm_profiles import PAYLOAD_OF_PROFILE, get_profile
from pregme.sim.plant import Plant


def measure_peaks(profile_name: str, duration_s: float = 10.0, physics_dt: float = 0.001, *,
                  vehicle: str = "paper") -> dict:
    """Run one profile on the plant with the base held still; return the peaks it reaches.

    The rotors stay at hover thrust, the base is welded to the world (``Plant.hold_base``), the
    joint PID tracks the profile; samples start 0.5 s after the fade-in. ``staff_twirl`` carries
    the staff, ``shake`` the shaker. ``vehicle``: any vehicle with an arm whose joint count the
    profile is written for.

    Returns
    -------
    dict
        ``ee_speed_mps``, ``ee_angular_speed_radps``, ``ee_accel_mps2`` (and its 99th percentile
        ``ee_accel_p99_mps2``): peak norms of the end-effector motion relative to the base;
        ``last_joint_speed_radps`` (the arm's last joint); ``max_joint_tracking_error_rad``;
        ``warnings`` (MuJoCo's).
    """
    prof = get_profile(profile_name)
    plant = Plant(vehicle=vehicle, payload=PAYLOAD_OF_PROFILE.get(profile_name), physics_dt=physics_dt)
    plant.reset(p_W=np.array([0.0, 0.0, -1.5]))
    plant.hold_base(True)
    n = int(round(duration_s / physics_dt))
    speed, ang, acc, qd_last, err = [], [], [], [], []
    for k in range(n):
        t = k * physics_dt
        plant.set_arm_reference(*prof.reference(t))
        plant.step()
        if t >= prof.ramp_s + 0.5:
            tr = plant.truth()
            speed.append(np.linalg.norm(tr.ee_vel_rel_B))
            ang.append(np.linalg.norm(tr.ee_angvel_rel_B))
            acc.append(np.linalg.norm(tr.ee_acc_rel_B))
            qd_last.append(abs(tr.joint_vel[-1]))
            err.append(np.max(np.abs(tr.joint_pos - tr.joint_ref)))
    return {
        "ee_speed_mps": float(np.max(speed)),
        "ee_angular_speed_radps": float(np.max(ang)),
        "ee_accel_mps2": float(np.max(acc)),
        "ee_accel_p99_mps2": float(np.percentile(acc, 99)),
        "last_joint_speed_radps": float(np.max(qd_last)),
        "max_joint_tracking_error_rad": float(np.max(err)),
        "warnings": plant.warnings(),
    }

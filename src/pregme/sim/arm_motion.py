"""The scenarios' arm profiles on any arm: the paper's where they fit, else derived and scaled.

:func:`profile_for_arm` is what the runner flies. A six-joint arm whose ranges contain the paper's
motion flies the paper's profile as written (the shipped vehicles: nothing changes). Any other arm
flies :func:`pregme.scenarios.arm_profiles.derived_profile`, with the amplitude scale at which the
end effector's peak speed relative to the base, along the reference, is the paper's number for
that profile (0.76 m/s for ``fast_swing``); the speed comes from the arm's forward kinematics (the
vehicle table's frames, :class:`pregme.sim.arm_clearance._ArmGeometry`), sampled at 100 Hz over
the profile's first 10 s at full amplitude, and the scale by bisection. It is the reference's
speed: the servo loops' lag makes the flown peak somewhat lower. Cached by the arm's geometry.
"""

from __future__ import annotations

import functools
import json

import numpy as np

from pregme.scenarios import arm_profiles as ap
from pregme.sim.arm_clearance import _ArmGeometry

_SPEED_WINDOW_S = 10.0
_SPEED_RATE_HZ = 100.0


def reference_ee_speed(params: dict, profile: ap.ArmProfile) -> float:
    """Peak speed (m/s) of the end-effector point relative to the base along ``profile``'s
    reference, from ``ramp_s`` for 10 s, by finite differences of its forward kinematics."""
    g = _ArmGeometry(params)
    t = profile.ramp_s + np.arange(0.0, _SPEED_WINDOW_S, 1.0 / _SPEED_RATE_HZ)
    Q = np.tile(np.asarray(profile.q_offset, dtype=float), (len(t), 1))  # past the ramp: q_ref = y(t)
    for term in profile.terms:
        Q[:, term.joint] += term.amplitude * np.sin(term.omega * t + term.phase)
    p, R = g.frames(Q)
    ee = p[-1] + np.einsum("mij,j->mi", R[-1], g.ee)
    return float(np.max(np.linalg.norm(np.diff(ee, axis=0), axis=1)) * _SPEED_RATE_HZ)


@functools.lru_cache(maxsize=64)
def _derived(name: str, key: str) -> ap.ArmProfile:
    params = json.loads(key)
    links = params["arm"]["links"]
    lo = [link["range"][0] for link in links]
    hi = [link["range"][1] for link in links]
    target = ap.DERIVED_PEAK_EE_SPEED_MPS.get(name)
    full = ap.derived_profile(name, lo, hi, 1.0)
    if target is None or reference_ee_speed(params, full) <= target:
        return full
    a, b = 0.0, 1.0
    for _ in range(14):  # the speed grows with the scale: bisect to 1e-4 of it
        mid = 0.5 * (a + b)
        if reference_ee_speed(params, ap.derived_profile(name, lo, hi, mid)) < target:
            a = mid
        else:
            b = mid
    return ap.derived_profile(name, lo, hi, 0.5 * (a + b))


def profile_for_arm(name: str, params: dict) -> ap.ArmProfile:
    """The profile ``name`` for the arm of the vehicle table ``params`` (validated, with an arm)."""
    profile = ap.get_profile(name)
    links = params["arm"]["links"]
    lo = [link["range"][0] for link in links]
    hi = [link["range"][1] for link in links]
    if ap.fits(profile, lo, hi):
        return profile
    arm = params["arm"]
    geometry = {"base": params["base"], "rotors": params["rotors"], "gripper": params.get("gripper"),
                "arm": {k: arm[k] for k in ("base_link", "links", "grasp_site_pos") if k in arm}}
    return _derived(name, json.dumps(geometry, sort_keys=True, default=float))


def grasp_hang_m(params: dict) -> float | None:
    """How far the grasp point hangs below the base's centre of mass, arm in its zero pose, m
    (the vehicle table's frames; None: no grasp point)."""
    arm = params.get("arm")
    if arm is None:
        return None
    g = _ArmGeometry(params)
    grip = params.get("gripper")
    if grip is not None:
        from pregme.sim.arm_clearance import _rpy_mat

        point = (np.asarray(grip.get("mount_pos", [0.0, 0.0, 0.0]), dtype=float)
                 + _rpy_mat(grip.get("mount_rpy", [0.0, 0.0, 0.0])) @ np.asarray(grip["grasp_site_pos"], dtype=float))
    elif "grasp_site_pos" in arm:
        point = np.asarray(arm["grasp_site_pos"], dtype=float)
    else:
        return None
    p, R = g.frames(np.zeros((1, len(g.lo))))
    return float(-(p[-1][0] + R[-1][0] @ point)[2])  # FLU z up: below is -z


def scenario_for_vehicle(sc, params: dict):
    """``sc`` with the base's heights moved for this vehicle's grasp point
    (:func:`pregme.scenarios.for_grasp_hang`)."""
    from pregme.scenarios import for_grasp_hang

    return for_grasp_hang(sc, grasp_hang_m(params))


def scenario_unfit(sc, vehicle: str) -> str | None:
    """Why ``vehicle`` cannot fly ``sc`` (its scene or payload needs a table, a grasp point or a
    payload margin the vehicle lacks), in one line; None when it can."""
    from pregme.errors import ConfigError
    from pregme.sim import model_builder as mb

    try:
        mb.build_xml(vehicle, scene=sc.scene, payload=None if sc.payload == "none" else sc.payload)
    except ConfigError as err:
        return f"{sc.name}: {err}"
    return None

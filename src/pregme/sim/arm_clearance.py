"""The arm's closest approach to a rotor disc over its joint ranges, from the vehicle table alone.

This is the strike rule of the vehicle file (:func:`pregme.sim.vehicle_file.validate` refuses an
arm that can reach into a rotor disc) and the clearance ``pregme vehicle`` prints. It needs no
MuJoCo model: the arm's forward kinematics are the model builder's frames written out in numpy
(FLU, the base's centre of mass as origin; a test checks them against MuJoCo's ``mj_kinematics``
of the built model), vectorised over many joint configurations at once.

What is measured: every arm capsule (its base link and links, ``capsule_radius`` around the segment
from the link origin to ``capsule_to``) and every gripper box (by the capsule along its longest
edge that contains it, so the check errs on the safe side) against every rotor disc (radius
``rotors.propeller_radius_m`` in the rotor plane, normal to the rotor's thrust axis). A capsule's
axis is sampled at 11 points in the search, 21 in the polish and 81 for the result. The joint box is searched at its
2^k corners and ``samples`` uniform random configurations (fixed seed); the closest few are
polished by a bounded pattern search. Sampling can miss a strike narrower than
its spacing; the clearance returned is the smallest found, at a configuration inside the ranges,
so a reported strike is always real.
"""

from __future__ import annotations

import functools
import itertools
import json
import math
from dataclasses import dataclass

import numpy as np

from pregme.sim.model_builder import rotor_axes_flu

#: Configurations sampled at load (besides the joint box's corners): measured cost in docs/vehicles.md.
LOAD_SAMPLES = 500


@dataclass(frozen=True)
class ArmClearance:
    """The arm's closest approach to a rotor disc over its joint box (< 0: it can strike)."""

    clearance_m: float
    link: str                #: the arm link (or "gripper") of the closest approach
    rotor: int               #: 1-based, the controllers' rotor order
    joint_pos: np.ndarray    #: that configuration, rad
    reach_m: float           #: farthest end-effector point from the mount over the samples
    samples: int             #: configurations measured before the polish

    @property
    def strikes(self) -> bool:
        return self.clearance_m < 0.0


def _rpy_mat(rpy) -> np.ndarray:
    """Roll-pitch-yaw about fixed x, y, z (URDF): ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    r, p, y = (float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _axis_rot(axis: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(M, 3, 3) rotations by angles ``q`` (M,) about the unit ``axis`` (Rodrigues)."""
    k = axis / np.linalg.norm(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    s, c = np.sin(q)[:, None, None], np.cos(q)[:, None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


class _ArmGeometry:
    """The table's arm, gripper and rotor discs in the base frame (FLU, from the base's CoM)."""

    def __init__(self, params: dict):
        base, rot, arm = params["base"], params["rotors"], params["arm"]
        comps = base["components"]
        mass = np.array([c["mass"] for c in comps], dtype=float)
        com = mass @ np.array([c["pos"] for c in comps], dtype=float) / mass.sum()
        self.mount_p = np.asarray(base["arm_mount_pos"], dtype=float) - com
        self.mount_R = _rpy_mat(base["arm_mount_rpy"])
        links = arm["links"]
        self.link_p = [np.asarray(link["pos"], dtype=float) for link in links]
        self.link_R = [_rpy_mat(link["rpy"]) for link in links]
        self.link_axis = [np.asarray(link.get("axis", [0.0, 0.0, 1.0]), dtype=float) for link in links]
        self.lo = np.array([link["range"][0] for link in links], dtype=float)
        self.hi = np.array([link["range"][1] for link in links], dtype=float)
        # capsules: (frame index: 0 = mount, j = link j; start, end in that frame; radius; name)
        self.caps = [(0, np.zeros(3), np.asarray(arm["base_link"]["capsule_to"], dtype=float),
                      float(arm["base_link"]["capsule_radius"]), "arm_base")]
        for j, link in enumerate(links, start=1):
            self.caps.append((j, np.zeros(3), np.asarray(link["capsule_to"], dtype=float),
                              float(link["capsule_radius"]), link["name"]))
        k = len(links)
        grip = params.get("gripper")
        if grip is not None:
            gp = np.asarray(grip.get("mount_pos", [0.0, 0.0, 0.0]), dtype=float)
            gR = _rpy_mat(grip.get("mount_rpy", [0.0, 0.0, 0.0]))
            for c in grip["components"]:
                half = 0.5 * np.asarray(c["size"], dtype=float)
                i = int(np.argmax(half))
                R = gR @ _rpy_mat([0.0, 0.0, c.get("yaw", 0.0)])
                centre = gp + gR @ np.asarray(c["pos"], dtype=float)
                u = R[:, i] * half[i]
                self.caps.append((k, centre - u, centre + u, float(np.hypot(*np.delete(half, i))), "gripper"))
            self.ee = gp + gR @ np.asarray(grip["ee_site_pos"], dtype=float)
        elif "grasp_site_pos" in arm:
            self.ee = np.asarray(arm["grasp_site_pos"], dtype=float)
        else:
            self.ee = np.asarray(links[-1]["capsule_to"], dtype=float)
        by_name = {c["name"]: c for c in comps}
        self.disc_c = np.array([np.asarray(by_name[m]["pos"], dtype=float) - com
                                + [0.0, 0.0, rot["thrust_site_height"]] for m in rot["motor_components"]])
        axes = rotor_axes_flu(params)
        self.disc_n = np.tile([0.0, 0.0, 1.0], (len(self.disc_c), 1)) if axes is None else axes
        self.disc_r = float(rot["propeller_radius_m"])

    def frames(self, Q: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Positions (M, 3) and rotations (M, 3, 3) of the mount and every link for configs ``Q`` (M, k)."""
        M = Q.shape[0]
        p = [np.broadcast_to(self.mount_p, (M, 3))]
        R = [np.broadcast_to(self.mount_R, (M, 3, 3))]
        for j in range(Q.shape[1]):
            p.append(p[-1] + R[-1] @ self.link_p[j])
            R.append(R[-1] @ self.link_R[j] @ _axis_rot(self.link_axis[j], Q[:, j]))
        return p, R

    def measure(self, Q: np.ndarray, n_points: int = 21):
        """Per config: the smallest capsule-to-disc distance (M,), its capsule and rotor indices, and
        the end-effector's distance from the mount (M,)."""
        if Q.shape[0] > 512:  # in blocks: the distance array is (capsules, M, points, rotors)
            parts = [self.measure(Q[i:i + 512], n_points) for i in range(0, Q.shape[0], 512)]
            return tuple(np.concatenate(x) for x in zip(*parts))
        p, R = self.frames(Q)
        P, Rf = np.stack(p), np.stack(R)                      # (k+1, M, 3), (k+1, M, 3, 3)
        f = np.array([c[0] for c in self.caps])
        a = np.array([c[1] for c in self.caps])
        b = np.array([c[2] for c in self.caps])
        radius = np.array([c[3] for c in self.caps])
        A = P[f] + np.einsum("cmij,cj->cmi", Rf[f], a)           # (C, M, 3)
        B = P[f] + np.einsum("cmij,cj->cmi", Rf[f], b)
        t = np.linspace(0.0, 1.0, n_points)
        pts = A[:, :, None, :] + t[None, None, :, None] * (B - A)[:, :, None, :]   # (C, M, n, 3)
        rel = pts[:, :, :, None, :] - self.disc_c                # (C, M, n, N, 3)
        h = np.einsum("cmnrk,rk->cmnr", rel, self.disc_n)
        radial = np.linalg.norm(rel - h[..., None] * self.disc_n, axis=-1)
        d = np.hypot(h, np.maximum(radial - self.disc_r, 0.0)).min(axis=2) - radius[:, None, None]  # (C, M, N)
        C, M, N = d.shape
        flat = d.transpose(1, 0, 2).reshape(M, C * N)
        i = np.argmin(flat, axis=1)
        ee = P[-1] + np.einsum("mij,j->mi", Rf[-1], self.ee)
        return flat[np.arange(M), i], i // N, i % N, np.linalg.norm(ee - self.mount_p, axis=1)


def _polish(g: _ArmGeometry, q: np.ndarray, *, step: float = 0.1, tol: float = 1e-4, n_points: int = 21,
            max_iter: int = 150):
    """A bounded pattern search from ``q``: try ``q ± step`` on every joint at once (one batch),
    move to the best and double the step if it is closer, else halve the step, until the step is
    below ``tol`` rad or ``max_iter`` batches."""
    k = len(q)
    dirs = np.vstack([np.eye(k), -np.eye(k)])
    best = float(g.measure(q[None, :], n_points=n_points)[0][0])
    for _ in range(max_iter):
        if step < tol:
            break
        trial = np.clip(q + step * dirs, g.lo, g.hi)
        v = g.measure(trial, n_points=n_points)[0]
        i = int(np.argmin(v))
        if v[i] < best:
            best, q, step = float(v[i]), trial[i], min(2.0 * step, 0.4)
        else:
            step *= 0.5
    return q


def arm_rotor_clearance(params: dict, *, samples: int = 4000, seed: int = 0, refine: int = 3) -> ArmClearance | None:
    """The smallest distance from any arm capsule to any rotor disc over the joint box of the
    vehicle table ``params`` (validated); None for a vehicle without an arm."""
    if "arm" not in params:
        return None
    g = _ArmGeometry(params)
    lo, hi = g.lo, g.hi
    rng = np.random.default_rng(seed)
    corners = np.array(list(itertools.product(*zip(lo, hi))))
    configs = np.vstack([corners, lo + (hi - lo) * rng.random((samples, len(lo)))])
    dist, _, _, reach = g.measure(configs, n_points=11)
    starts = [_polish(g, q) for q in configs[np.argsort(dist)[:refine]]]
    final = g.measure(np.array(starts), n_points=81)
    i = int(np.argmin(final[0]))
    return ArmClearance(clearance_m=float(final[0][i]), link=g.caps[int(final[1][i])][4], rotor=int(final[2][i]) + 1,
                        joint_pos=np.asarray(starts[i]), reach_m=float(reach.max()), samples=len(configs))


def _geometry_key(params: dict) -> str:
    """The table's parts the clearance depends on, as canonical text (the cache key)."""
    arm = params["arm"]
    parts = {"base": params["base"], "rotors": params["rotors"],
             "arm": {k: arm[k] for k in ("base_link", "links", "grasp_site_pos") if k in arm},
             "gripper": params.get("gripper")}
    return json.dumps(parts, sort_keys=True, default=float)


@functools.lru_cache(maxsize=64)
def _load_clearance(key: str) -> ArmClearance:
    return arm_rotor_clearance(json.loads(key), samples=LOAD_SAMPLES)


def load_clearance(params: dict) -> ArmClearance | None:
    """:func:`arm_rotor_clearance` at load (``LOAD_SAMPLES``), cached by the table's geometry so
    that a process builds each vehicle's check once."""
    if "arm" not in params:
        return None
    return _load_clearance(_geometry_key(params))

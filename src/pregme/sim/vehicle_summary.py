"""One screen about a vehicle (``pregme vehicle FILE``): mass, balance, authority, arm reach and
the arm's closest approach to a rotor disc over its joint ranges.

Everything is computed from the built MuJoCo model (the file's numbers after MuJoCo compiled
them), at rest with the arm at its zero pose, in the base's FRD frame about the base's centre of
mass (the controllers' frame) unless a line says otherwise.

The arm's reach and its closest approach to a rotor disc come from
:func:`pregme.sim.arm_clearance.arm_rotor_clearance` (the strike rule's own check, with
``samples`` random configurations instead of the load's fewer). A vehicle whose arm can strike is
refused when it is loaded, so the clearance printed here is positive.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import mujoco
import numpy as np

from pregme.errors import ConfigError
from pregme.sim import frames
from pregme.sim.arm_clearance import ArmClearance, arm_rotor_clearance
from pregme.sim.model_builder import rotor_values
from pregme.sim.plant import Plant

_AXES = ("roll", "pitch", "yaw")


@dataclass
class VehicleSummary:
    """What ``pregme vehicle`` prints (SI units; FRD about the base's centre of mass)."""

    name: str
    mass_total_kg: float
    mass_base_kg: float
    mass_arm_kg: float                 #: the arm's links and the gripper (everything on the base)
    com_total_B: np.ndarray            #: the whole vehicle's centre of mass at rest, m
    inertia_base_B: np.ndarray         #: what the controllers are told, kg m^2
    inertia_total_B: np.ndarray        #: the whole vehicle at rest, about its own CoM, kg m^2
    rotors: int
    thrust_max_N: float                #: the strongest rotor's maximum, N
    thrust_to_weight: float
    hover_fraction: np.ndarray         #: each rotor's hover thrust (least-norm allocation) / its maximum
    authority_Nm: dict[str, float]     #: the largest torque per axis holding hover thrust
    authority_radps2: dict[str, float]  #: that torque over the whole vehicle's inertia
    clearance: ArmClearance | None     #: the arm's reach and closest approach to a rotor disc; None: no arm
    geometry: dict = field(repr=False, default_factory=dict)  #: for the drawing (FLU, m)

    def table(self) -> str:
        v = lambda a, f=".3f": "(" + ", ".join(format(float(x), f) for x in a) + ")"  # noqa: E731
        I, It = self.inertia_base_B, self.inertia_total_B
        lines = [
            f"vehicle {self.name}",
            f"  mass              {self.mass_total_kg:.3f} kg (base {self.mass_base_kg:.3f}, arm and gripper "
            f"{self.mass_arm_kg:.3f})",
            f"  centre of mass    {v(self.com_total_B * 100, '.2f')} cm from the base's, FRD, arm at rest",
            f"  base inertia      diag {v(np.diag(I), '.4f')} kg m^2 (what controllers are told)",
            f"  whole, at rest    diag {v(np.diag(It), '.4f')} kg m^2 about its own CoM",
            f"  rotors            {self.rotors} x {self.thrust_max_N:g} N, thrust-to-weight {self.thrust_to_weight:.2f}",
            f"  hover thrust      {v(self.hover_fraction * 100, '.0f')} % of each rotor's maximum",
            "  authority at hover " + ", ".join(
                f"{a} {self.authority_Nm[a]:.2f} N m ({self.authority_radps2[a]:.1f} rad/s^2)" for a in _AXES),
        ]
        c = self.clearance
        if c is None:
            lines.append("  arm               none")
        else:
            joint = ", ".join(f"{x:+.2f}" for x in c.joint_pos)
            lines.append(f"  arm reach         {c.reach_m:.3f} m from its mount (end-effector point)")
            lines.append(f"  rotor clearance   {c.clearance_m * 100:.1f} cm ({c.link} to rotor {c.rotor} at joints "
                         f"({joint}) rad; {c.samples} configurations sampled)")
        return "\n".join(lines)


def _max_torque(W: np.ndarray, hover_N: float, axis: int, f_min, f_max) -> float:
    """The largest |torque| about ``axis`` with collective thrust ``hover_N`` and the other torques
    zero, rotor thrusts in [f_min, f_max] (per rotor; a linear program; the smaller of the two signs)."""
    from scipy.optimize import linprog

    n = W.shape[1]
    best = []
    for sign in (1.0, -1.0):
        others = [k for k in range(3) if k != axis]
        A_eq = np.vstack([W[others], W[3]])
        b_eq = np.array([0.0, 0.0, hover_N])
        bounds = list(zip(np.broadcast_to(f_min, n), np.broadcast_to(f_max, n)))
        res = linprog(-sign * W[axis], A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs")
        best.append(sign * float(W[axis] @ res.x) if res.status == 0 else 0.0)
    return min(best)


def _capsules(m: mujoco.MjModel, d: mujoco.MjData, geoms: list[int]) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Each geom's bounding capsule (:func:`_as_capsules`): axis end points (world, m) and radius."""
    axis_idx, half, radius = _as_capsules(m, geoms)
    out = []
    for g, k, h, r in zip(geoms, axis_idx, half, radius):
        axis = d.geom_xmat[g].reshape(3, 3)[:, k]
        c = d.geom_xpos[g]
        out.append((c - h * axis, c + h * axis, float(r)))
    return out


def summarize(vehicle: str = "paper", *, samples: int = 4000, seed: int = 0) -> VehicleSummary:
    """The summary of ``vehicle`` (a shipped name or a vehicle file), with ``samples`` random arm
    configurations beside the 2^n corners of the joint box for the reach and the strike check."""
    from pregme.vehicle import rotor_wrench_matrix

    if isinstance(samples, bool) or not isinstance(samples, int) or not 0 <= samples <= 1_000_000:
        raise ConfigError(f"samples={samples!r} must be an integer in [0, 1000000]")
    plant = Plant(vehicle=vehicle)
    info, m, params = plant.vehicle_info, plant.model, plant.params
    d = mujoco.MjData(m)
    plant.reset(p_W=np.array([0.0, 0.0, -2.0]))
    d.qpos[:] = plant.data.qpos
    mujoco.mj_forward(m, d)
    base = m.body("base").id
    p_base, R_base = d.xpos[base].copy(), d.xmat[base].reshape(3, 3).copy()

    def to_flu(x):  # world (MuJoCo) -> base frame, FLU
        return (np.atleast_2d(x) - p_base) @ R_base

    # Mass, balance, inertia at rest.
    total = float(m.body_subtreemass[base])
    com_flu = to_flu(d.subtree_com[base])[0]
    com_B = frames.vec_mj_to_ned(com_flu)  # FLU -> FRD is the same flip as z-up -> NED
    inertia_total_flu = np.zeros((3, 3))
    for b in range(base, m.nbody):
        if not Plant._in_subtree(m, b, base):
            continue
        R = R_base.T @ d.ximat[b].reshape(3, 3)
        r = to_flu(d.xipos[b])[0] - com_flu
        I_b = R @ np.diag(m.body_inertia[b]) @ R.T if m.body_mass[b] > 0 else np.zeros((3, 3))
        inertia_total_flu += I_b + m.body_mass[b] * (r @ r * np.eye(3) - np.outer(r, r))
    flip = np.diag([1.0, -1.0, -1.0])
    inertia_total_B = flip @ inertia_total_flu @ flip

    # Thrust and authority (per-rotor limits from the table; the wrench matrix from vehicle_info).
    n_rot = info.n_rotors
    weight = info.weight_N if info.weight_N is not None else info.mass_total_kg * info.gravity_mps2
    W = rotor_wrench_matrix(info)
    f_min = rotor_values(params["rotors"], "thrust_min_N")
    f_max = rotor_values(params["rotors"], "thrust_max_N")
    hover = np.linalg.pinv(W) @ np.array([0.0, 0.0, 0.0, weight])
    authority = {a: _max_torque(W, weight, k, f_min, f_max) for k, a in enumerate(_AXES)}
    ang = {a: authority[a] / inertia_total_B[k, k] for k, a in enumerate(_AXES)}

    # Arm: reach and rotor clearance over the joint box (the strike rule's check, more samples).
    prop_r = float(params["rotors"]["propeller_radius_m"])
    clearance = arm_rotor_clearance(params, samples=samples, seed=seed)
    rotor_sites = [m.site(f"rotor{i}").id for i in range(1, n_rot + 1)]

    # Geometry for the drawing, at rest (FLU, base frame): boxes, capsules, rotor discs.
    boxes = []
    for g in range(m.ngeom):
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX and Plant._in_subtree(m, m.geom_bodyid[g], base):
            R = R_base.T @ d.geom_xmat[g].reshape(3, 3)
            corners = np.array(list(itertools.product(*[(-s, s) for s in m.geom_size[g]])))
            boxes.append(to_flu(d.geom_xpos[g])[0] + corners @ R.T)
    discs = [to_flu(d.site_xpos[s])[0] for s in rotor_sites]
    caps, caps_closest = [], []
    if clearance is not None:
        arm_geoms = _arm_capsule_geoms(m)
        qadr = np.array([m.jnt_qposadr[m.joint(j).id] for j in plant.joint_names])
        d.qpos[qadr] = 0.0
        mujoco.mj_kinematics(m, d)
        caps = [(to_flu(a)[0], to_flu(b)[0], r) for a, b, r in _capsules(m, d, arm_geoms)]
        d.qpos[qadr] = clearance.joint_pos
        mujoco.mj_kinematics(m, d)
        caps_closest = [(to_flu(a)[0], to_flu(b)[0], r) for a, b, r in _capsules(m, d, arm_geoms)]

    return VehicleSummary(
        name=vehicle, mass_total_kg=total, mass_base_kg=float(m.body_mass[base]),
        mass_arm_kg=total - float(m.body_mass[base]),
        com_total_B=com_B, inertia_base_B=np.asarray(info.inertia_base_B), inertia_total_B=inertia_total_B,
        rotors=n_rot, thrust_max_N=float(f_max.max()),
        thrust_to_weight=float(W[3] @ f_max) / weight, hover_fraction=hover / f_max,
        authority_Nm=authority, authority_radps2=ang, clearance=clearance,
        geometry={"boxes": boxes, "capsules": caps, "capsules_closest": caps_closest, "discs": discs,
                  "propeller_radius_m": prop_r, "spin": np.asarray(info.rotor_spin)},
    )


def _arm_capsule_geoms(m: mujoco.MjModel) -> list[int]:
    """The arm's capsules (its links) and boxes (the gripper), mount first."""
    mount = m.body("arm_base").id
    kinds = (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_BOX))
    return [g for g in range(m.ngeom)
            if int(m.geom_type[g]) in kinds and Plant._in_subtree(m, int(m.geom_bodyid[g]), mount)]


def _as_capsules(m: mujoco.MjModel, geoms: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per geom: the local axis index, half-length and radius of a capsule containing it (a
    capsule is itself; a box is bounded by the capsule along its longest edge whose radius is
    the half-diagonal of its cross-section: conservative, so a strike is never missed by it)."""
    axis, half, radius = [], [], []
    for g in geoms:
        size = m.geom_size[g]
        if int(m.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_CAPSULE):
            axis.append(2), half.append(size[1]), radius.append(size[0])
        else:
            k = int(np.argmax(size))
            others = np.delete(size, k)
            axis.append(k), half.append(size[k]), radius.append(float(np.hypot(*others)))
    return np.array(axis, dtype=int), np.array(half, dtype=float), np.array(radius, dtype=float)

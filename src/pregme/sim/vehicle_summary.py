"""One screen about a vehicle (``pregme vehicle FILE``): mass, balance, authority, arm reach and
the arm's closest approach to a rotor disc over its joint ranges.

Everything is computed from the built MuJoCo model (the file's numbers after MuJoCo compiled
them), at rest with the arm at its zero pose, in the base's FRD frame about the base's centre of
mass (the controllers' frame) unless a line says otherwise.

The strike check samples the arm's joint space (the corners of the joint box and uniform random
configurations, a fixed seed) and measures, for each configuration, the distance from every arm
link's capsule to every rotor disc (a disc of the propeller radius in the rotor plane; each
capsule's axis is sampled every 5 mm or finer). A clearance below zero is a strike. Sampling
can miss a strike narrower than its spacing: ``samples`` sets the effort, and the clearance
printed is the smallest found.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from pregme.errors import ConfigError
from pregme.sim import frames
from pregme.sim.plant import Plant

_AXES = ("roll", "pitch", "yaw")


@dataclass
class VehicleSummary:
    """What ``pregme vehicle`` prints (SI units; FRD about the base's centre of mass)."""

    name: str
    mass_total_kg: float
    mass_base_kg: float
    mass_arm_kg: float                 #: the arm's links and the gripper
    com_total_B: np.ndarray            #: the whole vehicle's centre of mass at rest, m
    inertia_base_B: np.ndarray         #: what the controllers are told, kg m^2
    inertia_total_B: np.ndarray        #: the whole vehicle at rest, about its own CoM, kg m^2
    rotors: int
    thrust_max_N: float
    thrust_to_weight: float
    hover_fraction: np.ndarray         #: each rotor's hover thrust / its maximum
    authority_Nm: dict[str, float]     #: the largest torque per axis holding hover thrust
    authority_radps2: dict[str, float]  #: that torque over the whole vehicle's inertia
    arm_reach_m: float                 #: farthest end-effector point from the arm mount, sampled
    clearance_m: float                 #: closest approach of an arm link to a rotor disc (< 0: strike)
    clearance_link: str
    clearance_rotor: int               #: 1-based, the controllers' order
    clearance_joint_pos: np.ndarray    #: the configuration of that closest approach, rad
    samples: int
    geometry: dict = field(repr=False, default_factory=dict)  #: for the drawing (FLU, m)

    @property
    def strikes(self) -> bool:
        return self.clearance_m < 0.0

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
            f"  arm reach         {self.arm_reach_m:.3f} m from its mount (end-effector point)",
        ]
        joint = ", ".join(f"{x:+.2f}" for x in self.clearance_joint_pos)
        if self.strikes:
            lines.append(f"  ARM STRIKES ROTOR {self.clearance_rotor}: {self.clearance_link} reaches "
                         f"{-self.clearance_m * 100:.1f} cm into its disc at joints ({joint}) rad")
        else:
            lines.append(f"  rotor clearance   {self.clearance_m * 100:.1f} cm ({self.clearance_link} to rotor "
                         f"{self.clearance_rotor} at joints ({joint}) rad; {self.samples} configurations sampled)")
        return "\n".join(lines)


def _max_torque(W: np.ndarray, hover_N: float, axis: int, f_min: float, f_max: float) -> float:
    """The largest |torque| about ``axis`` with collective thrust ``hover_N`` and the other torques
    zero, rotor thrusts in [f_min, f_max] (a linear program; the smaller of the two signs)."""
    from scipy.optimize import linprog

    n = W.shape[1]
    best = []
    for sign in (1.0, -1.0):
        others = [k for k in range(3) if k != axis]
        A_eq = np.vstack([W[others], W[3]])
        b_eq = np.array([0.0, 0.0, hover_N])
        res = linprog(-sign * W[axis], A_eq=A_eq, b_eq=b_eq, bounds=[(f_min, f_max)] * n, method="highs")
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

    # Thrust and authority.
    n_rot = len(info.rotor_pos_B)
    weight = info.weight_N if info.weight_N is not None else info.mass_total_kg * info.gravity_mps2
    W = rotor_wrench_matrix(info)
    hover = np.linalg.pinv(W) @ np.array([0.0, 0.0, 0.0, weight])
    authority = {a: _max_torque(W, weight, k, info.thrust_min_N, info.thrust_max_N) for k, a in enumerate(_AXES)}
    ang = {a: authority[a] / inertia_total_B[k, k] for k, a in enumerate(_AXES)}

    # Arm: reach and rotor clearance over the joint box.
    prop_r = float(params["rotors"]["propeller_radius_m"])
    clearance = arm_rotor_clearance(m, d, plant.joint_names, prop_r, samples=samples, seed=seed)
    arm_geoms = _arm_capsule_geoms(m)
    rotor_sites = [m.site(f"rotor{i}").id for i in range(1, n_rot + 1)]
    qadr = np.array([m.jnt_qposadr[m.joint(j).id] for j in plant.joint_names])

    # Geometry for the drawing, at rest (FLU, base frame): boxes, capsules, rotor discs.
    d.qpos[qadr] = 0.0
    mujoco.mj_kinematics(m, d)
    boxes = []
    for g in range(m.ngeom):
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX and Plant._in_subtree(m, m.geom_bodyid[g], base):
            R = R_base.T @ d.geom_xmat[g].reshape(3, 3)
            corners = np.array(list(itertools.product(*[(-s, s) for s in m.geom_size[g]])))
            boxes.append(to_flu(d.geom_xpos[g])[0] + corners @ R.T)
    caps = [(to_flu(a)[0], to_flu(b)[0], r) for a, b, r in _capsules(m, d, arm_geoms)]
    discs = [to_flu(d.site_xpos[s])[0] for s in rotor_sites]
    d.qpos[qadr] = clearance.joint_pos
    mujoco.mj_kinematics(m, d)
    caps_closest = [(to_flu(a)[0], to_flu(b)[0], r) for a, b, r in _capsules(m, d, arm_geoms)]

    return VehicleSummary(
        name=vehicle, mass_total_kg=total, mass_base_kg=float(m.body_mass[base]),
        mass_arm_kg=float(m.body_subtreemass[m.body("arm_base").id]),
        com_total_B=com_B, inertia_base_B=np.asarray(info.inertia_base_B), inertia_total_B=inertia_total_B,
        rotors=n_rot, thrust_max_N=info.thrust_max_N,
        thrust_to_weight=n_rot * info.thrust_max_N / weight, hover_fraction=hover / info.thrust_max_N,
        authority_Nm=authority, authority_radps2=ang, arm_reach_m=clearance.reach_m,
        clearance_m=clearance.clearance_m, clearance_link=clearance.link, clearance_rotor=clearance.rotor,
        clearance_joint_pos=clearance.joint_pos,
        samples=clearance.samples,
        geometry={"boxes": boxes, "capsules": caps, "capsules_closest": caps_closest, "discs": discs,
                  "propeller_radius_m": prop_r, "spin": np.asarray(info.rotor_spin)},
    )


@dataclass(frozen=True)
class ArmClearance:
    """The arm's closest approach to a rotor disc over its joint box (< 0: it can strike)."""

    clearance_m: float
    link: str
    rotor: int               #: 1-based
    joint_pos: np.ndarray    #: rad
    reach_m: float           #: farthest end-effector point from the mount over the samples
    samples: int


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


def arm_rotor_clearance(m: mujoco.MjModel, d: mujoco.MjData, joints, propeller_radius_m: float, *,
                        samples: int = 4000, seed: int = 0, refine: int = 4) -> ArmClearance:
    """The smallest distance from any arm capsule to any rotor disc over the joint box.

    The corners of the box and ``samples`` uniform configurations are measured; then the
    ``refine`` closest are polished by a bounded local search (scipy's L-BFGS-B from each), so a
    strike between samples is found where one of them lies in its basin. ``d`` is scratch: its
    base pose is kept, its arm joints are overwritten."""
    from scipy.optimize import minimize

    qadr = np.array([m.jnt_qposadr[m.joint(j).id] for j in joints])
    lo, hi = np.array([m.jnt_range[m.joint(j).id] for j in joints]).T
    geoms = _arm_capsule_geoms(m)
    sites = [s for s in range(m.nsite) if m.site(s).name.startswith("rotor")]
    order = sorted(sites, key=lambda s: int(m.site(s).name[len("rotor"):]))
    ee, mount = m.site("ee").id, m.body("arm_base").id
    axis_idx, half, radius = _as_capsules(m, geoms)
    t = np.linspace(0.0, 1.0, 41)  # capsule axis sampled every 2.5 % of its length (<= 5 mm here)

    def measure(q):
        d.qpos[qadr] = q
        mujoco.mj_kinematics(m, d)
        axis = d.geom_xmat[geoms].reshape(-1, 3, 3)[np.arange(len(geoms)), :, axis_idx]
        a = d.geom_xpos[geoms] - half[:, None] * axis
        pts = a[:, None, :] + (2.0 * half[:, None, None] * t[None, :, None]) * axis[:, None, :]  # (G, k, 3)
        best, where = math.inf, (0, 0)
        for i, s in enumerate(order):
            c, n = d.site_xpos[s], d.site_xmat[s].reshape(3, 3)[:, 2]
            rel = pts - c
            h = rel @ n
            radial = np.linalg.norm(rel - h[..., None] * n, axis=-1)
            dist = np.hypot(h, np.maximum(radial - propeller_radius_m, 0.0)).min(axis=1) - radius
            g = int(np.argmin(dist))
            if dist[g] < best:
                best, where = float(dist[g]), (g, i + 1)
        return best, where, float(np.linalg.norm(d.site_xpos[ee] - d.xpos[mount]))

    rng = np.random.default_rng(seed)
    configs = np.vstack([np.array(list(itertools.product(*zip(lo, hi)))), lo + (hi - lo) * rng.random((samples, len(joints)))])
    results = [measure(q) for q in configs]
    reach = max(r[2] for r in results)
    ranked = np.argsort([r[0] for r in results])[:refine]
    best_q, (best, where, _) = configs[ranked[0]], results[ranked[0]]
    for k in ranked:
        res = minimize(lambda q: measure(q)[0], configs[k], method="L-BFGS-B", bounds=list(zip(lo, hi)),
                       options={"maxiter": 60, "eps": 1e-4})
        value, w, _ = measure(res.x)
        if value < best:
            best, where, best_q = value, w, res.x.copy()
    return ArmClearance(clearance_m=best, link=m.body(m.geom_bodyid[geoms[where[0]]]).name, rotor=where[1],
                        joint_pos=np.asarray(best_q), reach_m=reach, samples=len(configs))

"""An arm from URDF or MJCF, turned into the vehicle file's ``arm.base_link`` and ``arm.links``.

MuJoCo's own compiler reads the file (``mujoco.MjSpec.from_file``, static bodies kept), so masses,
inertias, joint frames and limits are what MuJoCo makes of them; this module only re-expresses the
compiled chain in the vehicle table's terms:

* the file's root body is the arm's base link (bolted to the mount, ``base.arm_mount_*``);
* every other body is one link moved by one revolute (hinge) joint at its origin, parent first, a
  serial chain; its pose in the parent, axis, limits, mass, centre of mass and full inertia tensor
  (``cad_mass = mass``) come from the compiled model;
* bodies without a joint after the last joint (a URDF tool or flange link on a fixed joint, an
  MJCF tool body) are rigidly part of the last link: their mass and inertia are added to it;
* the optional grasp site (``arm.grasp_site`` in the vehicle file) names an MJCF site or a body
  (a URDF link) on the last link or its tool bodies: its position in the last link's frame becomes
  ``arm.grasp_site_pos``;
* each link's capsule (collision, drawing, the strike check) runs from its origin to the next
  link's origin (the last link: to the grasp site or the farthest tool body when there is one,
  else to twice its centre of mass, or along its axis when the centre of mass sits on the origin),
  with the radius of the body's largest primitive geom (its tool bodies' included), or
  ``arm.link_radius_m`` from the vehicle file when the body has none.

The root body's own pose in the file is not used: the mount pose is the vehicle file's
``base.arm_mount_pos``/``arm_mount_rpy``. A file that is not such a chain (a branch, a body without
a joint between jointed ones, a slide or ball joint, a joint off its body's origin, a joint
without limits) is refused with the body named.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from pregme.errors import ConfigError


def _quat_to_rpy(q: np.ndarray) -> list[float]:
    """Scalar-first unit quaternion -> roll, pitch, yaw about fixed x, y, z (the inverse of
    :func:`pregme.sim.model_builder.rpy_to_quat`)."""
    w, x, y, z = (float(v) for v in q / np.linalg.norm(q))
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return [roll, pitch, yaw]


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    import mujoco

    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q, dtype=float))
    return R.reshape(3, 3)


def _radius(m, body: int) -> float | None:
    """The largest primitive geom's radius on ``body`` (a box: half-diagonal of its cross-section)."""
    import mujoco

    best = None
    for g in range(m.ngeom):
        if m.geom_bodyid[g] != body:
            continue
        t, s = int(m.geom_type[g]), m.geom_size[g]
        if t in (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER),
                 int(mujoco.mjtGeom.mjGEOM_SPHERE)):
            r = float(s[0])
        elif t == int(mujoco.mjtGeom.mjGEOM_BOX):
            r = float(np.hypot(*np.sort(s)[:2]))
        else:
            continue
        best = r if best is None else max(best, r)
    return best


def _inertial(m, b: int) -> dict:
    R = _quat_to_mat(m.body_iquat[b])
    I = R @ np.diag(m.body_inertia[b]) @ R.T
    return {"mass": float(m.body_mass[b]), "cad_mass": float(m.body_mass[b]),
            "com": [float(v) for v in m.body_ipos[b]],
            "cad_inertia": [float(I[0, 0]), float(I[1, 1]), float(I[2, 2]), float(I[0, 1]), float(I[0, 2]),
                            float(I[1, 2])]}


def _tensor(v) -> np.ndarray:
    ixx, iyy, izz, ixy, ixz, iyz = v
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def _merge_rigid(link: dict, parts: list[tuple[float, np.ndarray, np.ndarray]]) -> dict:
    """``link``'s inertial with rigidly attached parts (mass, CoM and inertia about it, all in the
    link's frame) added: the combined CoM and, by the parallel-axis theorem, the combined tensor."""
    items = [(link["mass"], np.asarray(link["com"], dtype=float), _tensor(link["cad_inertia"]))] + parts
    mass = sum(p[0] for p in items)
    com = sum(p[0] * p[1] for p in items) / mass
    I = np.zeros((3, 3))
    for mi, ci, Ii in items:
        r = ci - com
        I += Ii + mi * (r @ r * np.eye(3) - np.outer(r, r))
    return dict(link, mass=float(mass), cad_mass=float(mass), com=com.tolist(),
                cad_inertia=[float(I[0, 0]), float(I[1, 1]), float(I[2, 2]), float(I[0, 1]), float(I[0, 2]),
                             float(I[1, 2])])


def import_arm(path: str | Path, *, link_radius_m: float | None = None, grasp_site: str | None = None,
               where: str = "") -> dict:
    """``{"base_link": {...}, "links": [...]}`` of the arm in ``path`` (``.urdf`` or MJCF ``.xml``),
    with ``"grasp_site_pos"`` (last link's frame, m) when ``grasp_site`` names a site or body.

    Raises
    ------
    ConfigError
        If the file is missing or MuJoCo cannot compile it, or it is not a serial chain of limited
        revolute joints (the message names the body), or a body has no primitive geom and no
        ``link_radius_m`` is given, or ``grasp_site`` is not on the last link or its tool bodies.
    """
    import mujoco

    where = where or str(path)
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{where}: arm file {str(path)!r}: no such file")
    try:
        spec = mujoco.MjSpec.from_file(str(p))
        spec.compiler.fusestatic = False  # keep the root link and every link as its own body
        m = spec.compile()
    except Exception as e:  # MuJoCo's parser and compiler raise ValueError with their message
        raise ConfigError(f"{where}: MuJoCo cannot compile the arm file {str(path)!r}: "
                          f"{str(e).splitlines()[0] if str(e) else type(e).__name__}") from None
    bodies = list(range(1, m.nbody))
    if not bodies:
        raise ConfigError(f"{where}: the arm file {str(path)!r} has no body")
    roots = [b for b in bodies if m.body_parentid[b] == 0]
    if len(roots) != 1:
        raise ConfigError(f"{where}: the arm file {str(path)!r} has {len(roots)} root bodies; "
                          "an arm is one chain from one base link")
    chain, b = [roots[0]], roots[0]
    while True:
        children = [c for c in bodies if m.body_parentid[c] == b]
        if len(children) > 1:
            raise ConfigError(f"{where}: arm body {m.body(b).name!r} has {len(children)} children; "
                              "an arm is a serial chain")
        if not children:
            break
        b = children[0]
        chain.append(b)
    root = chain[0]
    if m.body_jntnum[root] != 0:
        raise ConfigError(f"{where}: the arm's base link {m.body(root).name!r} has a joint; it is bolted to the mount")
    jointed = [k for k, b in enumerate(chain) if m.body_jntnum[b] > 0]
    last = jointed[-1] if jointed else 0
    chain, tools = chain[:last + 1], chain[last + 1:]  # tool bodies: rigidly on the last link
    links = []
    for k, b in enumerate(chain[1:], start=1):
        name = m.body(b).name
        if m.body_jntnum[b] != 1:
            raise ConfigError(f"{where}: arm body {name!r} has {m.body_jntnum[b]} joints; each link "
                              "below the base has exactly one revolute joint (fuse fixed links into their parent)")
        j = m.body_jntadr[b]
        if int(m.jnt_type[j]) != int(mujoco.mjtJoint.mjJNT_HINGE):
            raise ConfigError(f"{where}: arm joint {m.joint(j).name!r} is not revolute")
        if np.linalg.norm(m.jnt_pos[j]) > 1e-9:
            raise ConfigError(f"{where}: arm joint {m.joint(j).name!r} sits at {m.jnt_pos[j].tolist()} m "
                              f"in body {name!r}; it must be at the body's origin")
        if not m.jnt_limited[j]:
            raise ConfigError(f"{where}: arm joint {m.joint(j).name!r} has no limits; give its range")
        links.append({"name": name, "joint": m.joint(j).name or f"joint_{k}",
                      "pos": [float(v) for v in m.body_pos[b]], "rpy": _quat_to_rpy(m.body_quat[b]),
                      "axis": [float(v) for v in m.jnt_axis[j]],
                      "range": [float(v) for v in m.jnt_range[j]], **_inertial(m, b)})
    base = _inertial(m, root)
    tables = [base, *links]
    # Tool bodies in the last link's frame: pose (p, R) of each, composed down the chain.
    tool_pose, p_acc, R_acc = {}, np.zeros(3), np.eye(3)
    for b in tools:
        p_acc, R_acc = p_acc + R_acc @ m.body_pos[b], R_acc @ _quat_to_mat(m.body_quat[b])
        tool_pose[b] = (p_acc.copy(), R_acc.copy())
    if tools:
        parts = []
        for b, (pb, Rb) in tool_pose.items():
            if m.body_mass[b] > 0.0:
                Ri = Rb @ _quat_to_mat(m.body_iquat[b])
                parts.append((float(m.body_mass[b]), pb + Rb @ m.body_ipos[b], Ri @ np.diag(m.body_inertia[b]) @ Ri.T))
        tables[-1].update(_merge_rigid(tables[-1], parts))
    grasp = None
    if grasp_site is not None:
        grasp = _grasp_site_pos(m, chain[-1], tool_pose, grasp_site, where=where)
    for i, (t, b) in enumerate(zip(tables, chain)):
        radii = [r for r in [_radius(m, b)] + ([_radius(m, tb) for tb in tools] if i == len(chain) - 1 else [])
                 if r is not None]
        if not radii:
            if link_radius_m is None:
                raise ConfigError(f"{where}: arm body {m.body(b).name!r} has no primitive geom to size its "
                                  "capsule; set arm.link_radius_m")
            radii = [link_radius_m]
        r = max(radii)
        t["capsule_radius"] = r
        if i + 1 < len(chain):
            t["capsule_to"] = [float(v) for v in m.body_pos[chain[i + 1]]]
        elif grasp is not None or tools:
            ends = ([np.asarray(grasp)] if grasp is not None else []) + [pb for pb, _ in tool_pose.values()]
            t["capsule_to"] = [float(v) for v in max(ends, key=np.linalg.norm)]
        else:
            com = np.asarray(t["com"])
            axis = np.asarray(links[-1]["axis"]) if links else np.array([0.0, 0.0, 1.0])
            t["capsule_to"] = (2.0 * com if np.linalg.norm(com) > 1e-6 else 2.0 * r * axis).tolist()
    out = {"base_link": base, "links": links}
    if grasp is not None:
        out["grasp_site_pos"] = [float(v) for v in grasp]
    return out


def _grasp_site_pos(m, last: int, tool_pose: dict, name: str, *, where: str) -> np.ndarray:
    """The named site's (or body's) position in the last link's frame, m."""
    poses = {last: (np.zeros(3), np.eye(3)), **tool_pose}
    for s in range(m.nsite):
        if m.site(s).name == name:
            b = int(m.site_bodyid[s])
            if b not in poses:
                break
            pb, Rb = poses[b]
            return pb + Rb @ m.site_pos[s]
    for b, (pb, _) in poses.items():
        if m.body(b).name == name:
            return pb
    valid = sorted({m.site(s).name for s in range(m.nsite) if int(m.site_bodyid[s]) in poses and m.site(s).name}
                   | {m.body(b).name for b in poses})
    raise ConfigError(f"{where}: arm.grasp_site = {name!r} is not a site or link on the arm's last link or its "
                      f"tool; valid: {valid}")

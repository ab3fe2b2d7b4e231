"""MJCF of the aerial manipulator, generated from one parameter table.

The numbers live in ``pregme/models/vehicle_<name>.toml`` (their sources in
``pregme/models/README.md``); this module only turns them into MJCF, in two parts:

* the **vehicle** (``aerial_manipulator_<name>.xml``): the multirotor base (free body, frame at its
  centre of mass), N thrust sites (``rotor1`` .. ``rotorN``, in the table's rotor order, z along the
  rotor's thrust axis) with one lagged thrust actuator each, the k-joint arm (0 <= k <= 8; none
  without an ``[arm]`` table) hanging underneath with MuJoCo's PID actuator (and a rate
  feed-forward torque) per joint, and the rigid gripper on its last link (actuators:
  ``_add_actuators``);
* the **scene** (``scene_<scene>[_<payload>].xml``): includes the vehicle and adds floor, light,
  payload objects, the cart, and the weld constraints used to grasp and release.

Frames are MuJoCo's (world z up, bodies x forward / y left / z up); :mod:`pregme.sim.frames`
converts to NED/FRD at the simulator boundary.

Run ``python -m pregme.sim.model_builder`` to rewrite the MJCF files shipped in ``pregme/models/``
(for viewing them, e.g. ``python -m mujoco.viewer --mjcf=.../scene_default.xml``); the simulator
itself always builds from the table, and a test checks the shipped files are up to date.
"""

from __future__ import annotations

import functools
import math
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from pregme.errors import ConfigError
from pregme.sim import vehicle_file

SCENES = ("default", "cart")
PAYLOADS = (None, "shaker", "staff")

# Collision filtering: the floor (contype 1) touches everything; vehicle parts (contype 2) and
# objects (contype 4) have conaffinity 1, so they touch the floor only, never each other.
_FLOOR_BITS = {"contype": "1", "conaffinity": "1"}
_VEHICLE_BITS = {"contype": "2", "conaffinity": "1"}
_OBJECT_BITS = {"contype": "4", "conaffinity": "1"}


def available_vehicles() -> list[str]:
    """Names of the parameter tables shipped in ``pregme/models`` (``vehicle_<name>.toml``)."""
    root = resources.files("pregme.models")
    return sorted(p.name[len("vehicle_"):-len(".toml")] for p in root.iterdir()
                  if p.name.startswith("vehicle_") and p.name.endswith(".toml"))


#: Variants a vehicle name may carry after a colon, e.g. ``"q940:no-arm-gravity"``.
VEHICLE_VARIANTS = {"no-arm-gravity": "arm links A-F without gravity (as the q940 Gazebo model has them)"}


def split_vehicle_name(vehicle: str) -> tuple[str, tuple[str, ...]]:
    """``"q940:no-arm-gravity"`` -> ``("q940", ("no-arm-gravity",))``: the table and its variants.

    Raises
    ------
    ConfigError
        If a variant is not one of :data:`VEHICLE_VARIANTS`.
    """
    if not isinstance(vehicle, str):
        raise ConfigError(f"vehicle={vehicle!r} must be a vehicle name")
    table, *variants = vehicle.split(":")
    for v in variants:
        if v not in VEHICLE_VARIANTS:
            raise ConfigError(f"vehicle={vehicle!r}: variant {v!r} is not known; valid: {sorted(VEHICLE_VARIANTS)}, "
                              "or a model-error setting key=value (pregme.sim.model_error)")
    return table, tuple(variants)


def load_parameters(vehicle: str = "paper") -> dict:
    """The parameter table of a vehicle, as nested dicts (SI units, MuJoCo frames).

    ``vehicle`` is a shipped table's name or a vehicle file's path (``PATH.toml``, the same format,
    :mod:`pregme.sim.vehicle_file`), optionally with variants after colons (:data:`VEHICLE_VARIANTS`):
    ``"no-arm-gravity"`` sets ``arm.gravity = false``; and model-error settings ``key=value``
    (:mod:`pregme.sim.model_error`), which change the table (the plant) but not what
    :class:`~pregme.sim.plant.Plant` tells the controllers. Each call returns a fresh copy that the
    caller may modify; the TOML text of each table is parsed once per process.

    Raises
    ------
    ConfigError
        If no table ``vehicle_<vehicle>.toml`` is shipped, the file does not exist or fails
        validation (one line naming the key and its value), or a variant is unknown.
    """
    from pregme.sim.model_error import split_model_error

    nominal, error = split_model_error(vehicle)
    table, variants = split_vehicle_name(nominal)
    if vehicle_file.is_vehicle_path(table):
        params = vehicle_file.read(table)
    else:
        names = available_vehicles()
        if table not in names:
            raise ConfigError(f"vehicle={vehicle!r} is not a known vehicle; valid: {names}, "
                              "or a vehicle file PATH.toml (docs/vehicles.md)")
        params = _copy_table(_parsed_table(table))
    if "no-arm-gravity" in variants:
        if not has_arm(params):
            raise ConfigError(f"vehicle={vehicle!r}: variant 'no-arm-gravity' needs an arm; this vehicle has none")
        params["arm"]["gravity"] = False
    if not error.is_nominal:
        error.apply(params)
    return params


@functools.lru_cache(maxsize=None)
def _parsed_table(table: str) -> dict:
    """``vehicle_<table>.toml`` parsed and validated (cached: never hand it out, only :func:`_copy_table` of it)."""
    params = tomllib.loads(resources.files("pregme.models").joinpath(f"vehicle_{table}.toml").read_text())
    vehicle_file.validate(params, where=f"vehicle_{table}.toml")
    return params


def _copy_table(value):
    """A deep copy of a parsed TOML value (dicts, lists and immutable scalars only)."""
    if isinstance(value, dict):
        return {k: _copy_table(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_copy_table(v) for v in value]
    return value


# ----------------------------------------------------------------------------------------------
# Rigid-body helpers


def rpy_to_quat(rpy) -> np.ndarray:
    """URDF roll-pitch-yaw (fixed axes: X by roll, then Y by pitch, then Z by yaw) to a scalar-first quaternion."""
    r, p, y = (0.5 * float(a) for a in rpy)
    qx = np.array([math.cos(r), math.sin(r), 0.0, 0.0])
    qy = np.array([math.cos(p), 0.0, math.sin(p), 0.0])
    qz = np.array([math.cos(y), 0.0, 0.0, math.sin(y)])
    return quat_mul(qz, quat_mul(qy, qx))


def quat_mul(a, b) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` of scalar-first quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw])


def _yaw_mat(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class MassProperties:
    """Mass (kg), centre of mass (m, (3,)) and inertia about the centre of mass (kg·m², (3, 3))."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


def box_components_mass_properties(components: list[dict]) -> MassProperties:
    """Sum of solid boxes (``mass``, full edge lengths ``size``, centre ``pos``, ``yaw``).

    Each box has inertia ``m/12 (b² + c²)`` about its own axes; it is rotated by its yaw and moved
    to the common centre of mass with the parallel-axis theorem.
    """
    masses = np.array([c["mass"] for c in components], dtype=float)
    positions = np.array([c["pos"] for c in components], dtype=float)
    mass = float(masses.sum())
    com = masses @ positions / mass
    inertia = np.zeros((3, 3))
    for c, m, p in zip(components, masses, positions):
        a, b, h = c["size"]
        local = m / 12.0 * np.diag([b * b + h * h, a * a + h * h, a * a + b * b])
        R = _yaw_mat(c.get("yaw", 0.0))
        r = p - com
        inertia += R @ local @ R.T + m * (r @ r * np.eye(3) - np.outer(r, r))
    return MassProperties(mass, com, inertia)


def link_inertia(link: dict) -> np.ndarray:
    """The link's inertia tensor ``[ixx, iyy, izz, ixy, ixz, iyz]`` (kg·m²): CAD tensor × mass/cad_mass."""
    return np.asarray(link["cad_inertia"], dtype=float) * (link["mass"] / link["cad_mass"])


def rotor_values(rot: dict, key: str, default: str | None = None) -> np.ndarray:
    """``rotors.<key>`` as N floats, one per rotor: a scalar applies to every rotor, a list gives each
    its own. ``default`` names the key whose values stand in when ``key`` is absent."""
    n = len(rot["motor_components"])
    value = rot[key] if key in rot or default is None else rot[default]
    out = np.broadcast_to(np.asarray(value, dtype=float), (n,)) if np.ndim(value) == 0 else np.asarray(value, float)
    if out.shape != (n,):
        raise ConfigError(f"rotors.{key}={value!r} must be one number or {n} (one per rotor)")
    return np.array(out)


def has_arm(params: dict) -> bool:
    """Whether the table has an arm (``[arm]`` with at least one link): k > 0."""
    return bool(params.get("arm")) and bool(params["arm"].get("links"))


def grasp_point(params: dict) -> list | None:
    """Where a grasped object is held, in the gripper body's frame (the last link's flange): the
    ``[gripper]`` block's ``grasp_site_pos``, else ``arm.grasp_site_pos``; None: the vehicle cannot
    hold anything (no arm, or an arm without a grasp site)."""
    if not has_arm(params):
        return None
    if "gripper" in params:
        return params["gripper"]["grasp_site_pos"]
    return params["arm"].get("grasp_site_pos")


def rotor_axes_flu(params: dict) -> np.ndarray | None:
    """Unit thrust axis of each rotor, base frame FLU, (N, 3); None when the table has no ``tilt_rad``.

    Rotor i's axis is +z turned by ``tilt_rad[i]`` (right-hand rule) about the outward radial line
    from the hub centre through its motor (horizontal, in the table's coordinates):
    ``a = (sin θ e_y, -sin θ e_x, cos θ)`` for the radial unit vector ``e = (e_x, e_y, 0)``.
    """
    rot = params["rotors"]
    if "tilt_rad" not in rot:
        return None
    by_name = {c["name"]: c for c in params["base"]["components"]}
    axes = []
    for name, tilt in zip(rot["motor_components"], rotor_values(rot, "tilt_rad")):
        x, y = (float(v) for v in by_name[name]["pos"][:2])
        r = math.hypot(x, y)
        if r == 0.0 and tilt != 0.0:
            raise ConfigError(f"rotors.tilt_rad: rotor {name!r} sits on the hub centre, so it has no radial "
                              "line to tilt about; valid: 0 there")
        ex, ey = (x / r, y / r) if r > 0.0 else (1.0, 0.0)
        s, c = math.sin(tilt), math.cos(tilt)
        axes.append([s * ey, -s * ex, c])
    return np.array(axes)


# ----------------------------------------------------------------------------------------------
# XML helpers


def _f(x) -> str:
    """Numbers as MJCF text: shortest round-trip repr, so the XML carries the table's exact values."""
    return " ".join(repr(float(v)) for v in np.atleast_1d(np.asarray(x, dtype=float)))


def _sub(parent, tag, **attrs):
    return ET.SubElement(parent, tag, {k: str(v) for k, v in attrs.items()})


def _full_inertia_attr(I: np.ndarray) -> str:
    return _f([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])


def _add_boxes(body, components, offset, rgba, bits):
    for c in components:
        q = rpy_to_quat([0.0, 0.0, c.get("yaw", 0.0)])
        _sub(body, "geom", name=c["name"], type="box", size=_f(np.asarray(c["size"]) / 2),
             pos=_f(np.asarray(c["pos"]) - offset), quat=_f(q), rgba=rgba, **bits)


# ----------------------------------------------------------------------------------------------
# The vehicle


def base_mass_properties(params: dict) -> MassProperties:
    """Mass, centre of mass (relative to the hub centre) and inertia of the quadcopter base."""
    return box_components_mass_properties(params["base"]["components"])


def gripper_mass_properties(params: dict) -> MassProperties:
    """Mass, centre of mass (flange frame) and inertia of the gripper."""
    return box_components_mass_properties(params["gripper"]["components"])


def vehicle_xml(params: dict, *, physics_dt: float = 0.001, name: str = "paper") -> str:
    """The vehicle's MJCF (base, rotors, arm, gripper, actuators) as text."""
    base = params["base"]
    rot = params["rotors"]
    props = base_mass_properties(params)
    com = props.com

    root = ET.Element("mujoco", model=f"aerial_manipulator_{name}")
    _sub(root, "compiler", angle="radian", autolimits="true")
    # Semi-implicit Euler with the joint damping explicit (eulerdamp off): then data.qacc is
    # exactly the acceleration that moves the state in a step, which is what the ground-truth
    # coupling is computed from. (With MuJoCo's default implicit damping the velocity change
    # differs from qacc by up to 1 m/s² on the base here.) Explicit damping is stable by far:
    # dt · damping / inertia <= 0.03 for every joint.
    opt = _sub(root, "option", timestep=repr(float(physics_dt)), integrator="Euler",
               gravity=_f([0.0, 0.0, -params["scene"]["gravity_mps2"]]))
    _sub(opt, "flag", eulerdamp="disable")
    wb = _sub(root, "worldbody")
    body = _sub(wb, "body", name="base", pos="0 0 1.5")
    _sub(body, "freejoint", name="base_free")
    # Model error (pregme.sim.model_error; absent from the shipped tables): the inertia scaled, the
    # centre of mass moved off the body frame (which the rest of the vehicle is placed from).
    inertia = props.inertia * base["inertia_scale"] if "inertia_scale" in base else props.inertia
    com_offset = _f(base["com_offset_flu"]) if "com_offset_flu" in base else "0 0 0"
    _sub(body, "inertial", pos=com_offset, mass=_f(props.mass),
         fullinertia=_full_inertia_attr(inertia))
    _add_boxes(body, base["components"], com, "0.25 0.25 0.3 1", _VEHICLE_BITS)
    by_name = {c["name"]: c for c in base["components"]}
    axes = rotor_axes_flu(params)
    for i, comp_name in enumerate(rot["motor_components"], start=1):
        c = by_name[comp_name]
        site_pos = np.asarray(c["pos"]) - com + [0.0, 0.0, rot["thrust_site_height"]]
        site = _sub(body, "site", name=f"rotor{i}", pos=_f(site_pos), type="cylinder",
                    size=_f([rot["propeller_radius_m"], 0.004]),
                    rgba="0.8 0.2 0.2 0.3" if rot["spin"][i - 1] > 0 else "0.2 0.2 0.8 0.3")
        if axes is not None:  # the site's z is the thrust axis: +z turned about the radial line
            a = axes[i - 1]
            half = 0.5 * math.atan2(math.hypot(a[0], a[1]), a[2])
            n = math.hypot(a[0], a[1])
            ex, ey = (-a[1] / n, a[0] / n) if n > 0.0 else (1.0, 0.0)
            site.set("quat", _f([math.cos(half), ex * math.sin(half), ey * math.sin(half), 0.0]))
    _sub(body, "site", name="imu", pos="0 0 0", size="0.01")
    if has_arm(params):
        _add_arm(body, params, com)
    _add_actuators(root, params)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def _add_arm(body, params: dict, com: np.ndarray) -> None:
    """The arm's base plate at its mount, its k links in a chain, the gripper on the last one."""
    base = params["base"]
    arm = params["arm"]
    drive = arm["drive"]
    grip = params.get("gripper")
    # The arm, hanging underneath.
    mount = _sub(body, "body", name="arm_base", pos=_f(np.asarray(base["arm_mount_pos"]) - com),
                 quat=_f(rpy_to_quat(base["arm_mount_rpy"])))
    bl = arm["base_link"]
    _sub(mount, "inertial", pos=_f(bl["com"]), mass=_f(bl["mass"]), fullinertia=_f(link_inertia(bl)))
    _sub(mount, "geom", type="capsule", fromto=_f([0, 0, 0, *bl["capsule_to"]]), size=_f(bl["capsule_radius"]),
         rgba="0.85 0.85 0.9 1", **_VEHICLE_BITS)
    parent = mount
    for j, link in enumerate(arm["links"]):
        b = _sub(parent, "body", name=link["name"], pos=_f(link["pos"]), quat=_f(rpy_to_quat(link["rpy"])))
        _sub(b, "inertial", pos=_f(link["com"]), mass=_f(link["mass"]), fullinertia=_f(link_inertia(link)))
        if not arm.get("gravity", True):
            b.set("gravcomp", "1")  # MuJoCo cancels gravity on this body (Gazebo's <gravity>false</gravity>)
        _sub(b, "joint", name=link["joint"], type="hinge", axis=_f(link.get("axis", [0.0, 0.0, 1.0])),
             range=_f(link["range"]),
             damping=_f(drive["damping"][j]), frictionloss=_f(drive["frictionloss"][j]),
             armature=_f(drive["armature"][j]),
             # the torque limit on the sum of the joint's actuators (PID and rate feed-forward)
             actuatorfrcrange=_f([-drive["torque_limit_Nm"][j], drive["torque_limit_Nm"][j]]))
        _sub(b, "geom", type="capsule", fromto=_f([0, 0, 0, *link["capsule_to"]]), size=_f(link["capsule_radius"]),
             rgba="0.8 0.82 0.93 1" if j % 2 == 0 else "0.9 0.92 0.93 1", **_VEHICLE_BITS)
        parent = b
    if grip is None:
        # No [gripper] block: a massless "gripper" frame at the last link's origin carries the
        # end-effector point (the grasp site if there is one, else the end of the link's capsule).
        g = _sub(parent, "body", name="gripper", pos="0 0 0")
        grasp = arm.get("grasp_site_pos")
        _sub(g, "site", name="ee", pos=_f(grasp if grasp is not None else arm["links"][-1]["capsule_to"]),
             size="0.01", rgba="1 0.5 0 1")
        if grasp is not None:
            _sub(g, "site", name="grasp", pos=_f(grasp), size="0.008", rgba="0 1 0 1")
        extra = arm.get("unmodelled_payload", {"mass": 0.0})
    else:
        # Gripper on the flange of the last link; its z axis points out of the flange.
        gp = gripper_mass_properties(params)
        g = _sub(parent, "body", name="gripper", pos=_f(grip.get("mount_pos", [0.0, 0.0, 0.0])),
                 quat=_f(rpy_to_quat(grip.get("mount_rpy", [0.0, 0.0, 0.0]))))
        _sub(g, "inertial", pos=_f(gp.com), mass=_f(gp.mass), fullinertia=_full_inertia_attr(gp.inertia))
        _add_boxes(g, grip["components"], np.zeros(3), "0.15 0.15 0.15 1", _VEHICLE_BITS)
        _sub(g, "site", name="ee", pos=_f(grip["ee_site_pos"]), size="0.01", rgba="1 0.5 0 1")
        _sub(g, "site", name="grasp", pos=_f(grip["grasp_site_pos"]), size="0.008", rgba="0 1 0 1")
        extra = grip.get("unmodelled_payload", {"mass": 0.0})
    if extra["mass"] > 0.0:  # model error: a solid sphere held at the grasp point, no collision
        i = 0.4 * extra["mass"] * extra["radius"] ** 2
        pb = _sub(g, "body", name="unmodelled_payload", pos=_f(grasp_point(params)))
        _sub(pb, "inertial", pos="0 0 0", mass=_f(extra["mass"]), diaginertia=_f([i, i, i]))
        _sub(pb, "geom", type="sphere", size=_f(extra["radius"]), rgba="0.9 0.3 0.1 1", contype="0",
             conaffinity="0")


def _add_actuators(root, params: dict) -> None:
    """Rotors with their motor lag and the arm's joint PID, all inside MuJoCo (no Python per step).

    * ``thrust<i>`` (ctrl = commanded thrust, N; act = thrust, N): first-order lag with MuJoCo's
      exact discretisation (``filterexact``, time constant ``motor_time_constant_s``):
      ``f_k+1 = f_k + (u - f_k)(1 - exp(-dt/tau))``; ``actearly`` applies ``f_k+1`` during the step.
    * ``tau_<joint>`` (ctrl = angle reference, rad): MuJoCo's ``mujoco.pid`` actuator plugin,
      ``kp e + ki I + kd (-qd)`` with ``I_k+1 = clip(I_k + e dt, ±integral_limit_Nm / ki)`` (its
      one activation, absent when ``ki = 0``) used in the same step;
    * ``ff_<joint>`` (ctrl = ``kd qd_ref``, N·m): the PID's rate-reference term as a plain torque;
    * the sum of the two on a joint is clipped to ``±torque_limit_Nm`` by the joint's
      ``actuatorfrcrange``.
    """
    rot = params["rotors"]
    links = params["arm"]["links"] if has_arm(params) else []
    pid = params["arm_pid"] if links else {}
    for key in ("kp", "ki", "kd", "integral_limit_Nm") if links else ():
        vals = pid[key]
        if len(vals) != len(links) or any(not (math.isfinite(v) and v >= 0.0) for v in vals):
            raise ConfigError(f"arm_pid.{key}={vals!r} must be {len(links)} finite numbers >= 0")
    tau_m = rotor_values(rot, "motor_time_constant_s")  # a number for all, or one per rotor
    if not all(math.isfinite(t) and t > 0.0 for t in tau_m):
        raise ConfigError(f"rotors.motor_time_constant_s={rot['motor_time_constant_s']!r} must be > 0 s")
    kappa, lo, hi = (rotor_values(rot, k) for k in ("yaw_moment_coeff_m", "thrust_min_N", "thrust_max_N"))
    if links:
        ext = _sub(_sub(root, "extension"), "plugin", plugin="mujoco.pid")
    for j, link in enumerate(links):
        inst = _sub(ext, "instance", name=f"pid_{link['joint']}")
        for key, val in (("kp", pid["kp"][j]), ("ki", pid["ki"][j]), ("kd", pid["kd"][j]),
                         ("imax", pid["integral_limit_Nm"][j])):
            _sub(inst, "config", key=key, value=repr(float(val)))
    act = _sub(root, "actuator")
    for i, spin in enumerate(rot["spin"]):
        # Site frame (z the thrust axis, +z of the FLU body when upright): thrust along +z; the drag
        # torque about +z is -spin·κ·f (CCW drag turns the frame CW).
        _sub(act, "general", name=f"thrust{i + 1}", site=f"rotor{i + 1}",
             gear=_f([0, 0, 1, 0, 0, -spin * kappa[i]]),
             ctrlrange=_f([lo[i], hi[i]]),
             dyntype="filterexact", dynprm=_f(tau_m[i]), actearly="true")
    for j, link in enumerate(links):
        _sub(act, "plugin", name=f"tau_{link['joint']}", plugin="mujoco.pid", instance=f"pid_{link['joint']}",
             joint=link["joint"], actdim="1" if pid["ki"][j] > 0.0 else "0")
    for link in links:
        _sub(act, "motor", name=f"ff_{link['joint']}", joint=link["joint"], gear="1")


# ----------------------------------------------------------------------------------------------
# Scenes


def _validate(scene: str, payload: str | None) -> None:
    if scene not in SCENES:
        raise ConfigError(f"scene={scene!r} is not a known scene; valid: {list(SCENES)}")
    if payload not in PAYLOADS:
        raise ConfigError(f"payload={payload!r} is not a known payload; valid: {list(PAYLOADS)}")


def _what_needs(scene: str, payload: str | None) -> str:
    """What of the scene needs the vehicle to hold something, for its error messages."""
    return f"payload={payload!r}" if payload is not None else f"scene={scene!r}"


def scene_file_name(scene: str, payload: str | None) -> str:
    """File name of a scene's MJCF: ``scene_<scene>.xml`` or ``scene_<scene>_<payload>.xml``."""
    _validate(scene, payload)
    return f"scene_{scene}.xml" if payload is None else f"scene_{scene}_{payload}.xml"


def vehicle_file_name(vehicle: str) -> str:
    """``aerial_manipulator_<vehicle>.xml`` with every character but letters, digits, ``.`` and ``-``
    as ``_`` (a vehicle name may carry variants and model-error settings)."""
    safe = "".join(c if c.isalnum() or c in ".-" else "_" for c in vehicle)
    return f"aerial_manipulator_{safe}.xml"


def _add_payload(wb, equality, name: str, spec: dict) -> None:
    b = _sub(wb, "body", name=name, pos="0 0 0.5")
    _sub(b, "freejoint", name=f"{name}_free")
    m = spec["mass"]
    r = spec["radius"]
    if name == "shaker":
        h = spec["half_height"]  # thin-walled cylinder with a base: I as for a thin shell of height 2h
        izz = m * r * r
        ixx = m * (r * r / 2 + (2 * h) ** 2 / 12)
        _sub(b, "geom", type="cylinder", size=_f([r, h]), rgba="0.75 0.75 0.8 1", **_OBJECT_BITS)
    else:
        h = spec["half_length"]  # solid rod
        izz = m * r * r / 2
        ixx = m * (3 * r * r + (2 * h) ** 2) / 12
        _sub(b, "geom", type="capsule", size=_f([r, h]), rgba="0.55 0.35 0.15 1", **_OBJECT_BITS)
    _sub(b, "inertial", pos="0 0 0", mass=_f(m), diaginertia=_f([ixx, ixx, izz]))
    _sub(b, "site", name=f"{name}_grasp", pos=_f(spec["grasp_offset"]),
         quat=_f(rpy_to_quat(spec["grasp_rpy"])), size="0.006")
    _sub(equality, "weld", name=f"grasp_{name}", body1="gripper", body2=name, active="false",
         solref="0.004 1")


def _add_cart(wb, equality, spec: dict, grasp_site_pos) -> None:
    x, y = spec["position"]
    body = _sub(wb, "body", name="cart", pos=_f([x, y, spec["chassis_height"]]))
    w = spec["mass_chassis"] + spec["mass_handle"]
    crr_force = spec["rolling_resistance_coeff"] * w * 9.81
    for axis, vec in (("x", "1 0 0"), ("y", "0 1 0")):
        _sub(body, "joint", name=f"cart_{axis}", type="slide", axis=vec, frictionloss=_f(crr_force),
             damping=_f(spec["damping_Ns_per_m"]))
    _sub(body, "joint", name="cart_z", type="slide", axis="0 0 1")
    _sub(body, "joint", name="cart_yaw", type="hinge", axis="0 0 1", frictionloss=_f(spec["yaw_frictionloss_Nm"]))
    a, b_, c = spec["chassis_size"]
    mc = spec["mass_chassis"]
    _sub(body, "inertial", pos="0 0 0", mass=_f(mc),
         diaginertia=_f([mc * (b_ * b_ + c * c) / 12, mc * (a * a + c * c) / 12, mc * (a * a + b_ * b_) / 12]))
    _sub(body, "geom", type="box", size=_f([a / 2, b_ / 2, c / 2]), rgba="0.5 0.3 0.1 1", **_OBJECT_BITS)
    rw = spec["wheel_radius"]
    wheel_z = rw - spec["chassis_height"]
    for sx in (-1, 1):
        for sy in (-1, 1):
            _sub(body, "geom", type="sphere", size=_f(rw), pos=_f([sx * (a / 2 - rw), sy * (b_ / 2 - rw), wheel_z]),
                 condim="1", priority="1", rgba="0.1 0.1 0.1 1", **_OBJECT_BITS)  # priority: its condim wins
    # Handle: a post on the leading edge (pulled from ahead of its centre, the cart trails
    # stably), with the grasp point at its top.
    top = spec["handle_height"] - spec["chassis_height"]
    handle = _sub(body, "body", name="cart_handle", pos=_f([*spec["handle_xy"], 0.0]))
    mh = spec["mass_handle"]
    _sub(handle, "inertial", pos=_f([0, 0, top / 2]), mass=_f(mh),
         diaginertia=_f([mh * top * top / 12, mh * top * top / 12, 1e-4]))
    _sub(handle, "geom", type="capsule", fromto=_f([0, 0, 0, 0, 0, top]), size="0.015",
         rgba="0.3 0.3 0.3 1", **_OBJECT_BITS)
    _sub(handle, "site", name="cart_grasp", pos=_f([0, 0, top]), size="0.01")
    # The fingers hold the handle's bar but let it pivot (a ball joint at the grasp point): force
    # passes, torque does not, so the arm and base are not clamped to the cart's attitude.
    _sub(equality, "connect", name="grasp_cart", body1="gripper", body2="cart_handle",
         anchor=_f(grasp_site_pos), active="false", solref="0.004 1")


def scene_xml(params: dict, *, scene: str = "default", payload: str | None = None,
              vehicle: str = "paper") -> str:
    """A scene's MJCF (floor, light, objects, grasp constraints) that includes the vehicle's file."""
    _validate(scene, payload)
    if (payload is not None or scene == "cart") and grasp_point(params) is None:
        why = "has no arm" if not has_arm(params) else "has no grasp site ([gripper] or arm.grasp_site)"
        raise ConfigError(f"{_what_needs(scene, payload)} needs a grasp point to hold it; vehicle={vehicle!r} {why}")
    for table in ([f"payloads.{payload}"] if payload is not None else []) + (["cart"] if scene == "cart" else []):
        group, _, name = table.partition(".")
        if (name and name not in params.get(group, {})) or (not name and group not in params):
            raise ConfigError(f"{_what_needs(scene, payload)} needs the vehicle file's [{table}] table; "
                              f"vehicle={vehicle!r} has none")
    vehicle_file.check_payload_margin(params, scene=scene, payload=payload, where=f"vehicle={vehicle!r}")
    root = ET.Element("mujoco", model=scene_file_name(scene, payload)[:-4] + f"_{vehicle}")
    _sub(root, "include", file=vehicle_file_name(vehicle))
    _sub(root, "visual").append(ET.Element("global", offwidth="1280", offheight="720"))
    wb = _sub(root, "worldbody")
    _sub(wb, "light", pos="0 0 6", dir="0 0 -1", directional="true")
    fx, fy = params["scene"]["floor_size"]
    _sub(wb, "geom", name="floor", type="plane", size=_f([fx / 2, fy / 2, 0.1]), rgba="0.6 0.65 0.6 1",
         **_FLOOR_BITS)
    equality = _sub(root, "equality")
    # Holds the base fixed in the world (arm-only tests and benchmarks); off in flight.
    _sub(equality, "weld", name="hold_base", body1="base", active="false", solref="0.004 1")
    if payload is not None:
        _add_payload(wb, equality, payload, params["payloads"][payload])
    if scene == "cart":
        _add_cart(wb, equality, params["cart"], grasp_point(params))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def build_xml(vehicle: str = "paper", *, scene: str = "default", payload: str | None = None,
              physics_dt: float = 0.001, params: dict | None = None) -> tuple[str, dict[str, bytes]]:
    """The scene's MJCF text and the assets it includes, ready for ``MjModel.from_xml_string``.

    ``params`` is ``vehicle``'s table if the caller has already loaded it (:func:`load_parameters`;
    it is only read), else it is loaded here. ``vehicle`` names the model and its file either way.
    """
    if not (isinstance(physics_dt, (int, float)) and 1e-5 <= physics_dt <= 0.005):
        raise ConfigError(f"physics_dt={physics_dt!r} s is out of range; valid: 1e-5 to 0.005 s")
    if params is None:
        params = load_parameters(vehicle)
    xml = scene_xml(params, scene=scene, payload=payload, vehicle=vehicle)
    assets = {vehicle_file_name(vehicle): vehicle_xml(params, physics_dt=physics_dt, name=vehicle).encode()}
    return xml, assets


def write_model_files(out_dir: str | Path | None = None, vehicle: str = "paper") -> list[Path]:
    """Write the vehicle file and every scene file (default physics_dt) into ``out_dir``."""
    out = Path(out_dir) if out_dir is not None else Path(str(resources.files("pregme.models")))
    params = load_parameters(vehicle)
    written = [out / vehicle_file_name(vehicle)]
    written[0].write_text(vehicle_xml(params, name=vehicle))
    for scene in SCENES:
        for payload in PAYLOADS:
            path = out / scene_file_name(scene, payload)
            path.write_text(scene_xml(params, scene=scene, payload=payload, vehicle=vehicle))
            written.append(path)
    return written


if __name__ == "__main__":
    for p in write_model_files():
        print(p)

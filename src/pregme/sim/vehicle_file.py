"""The vehicle file: one TOML table per aerial manipulator, its every key, unit and valid range.

The shipped vehicles (``pregme/models/vehicle_<name>.toml``) and a user's own file
(``--vehicle PATH.toml``) are the same format and go through the same checks: :func:`validate`
walks :data:`SCHEMA` key by key and raises one :class:`~pregme.errors.ConfigError` naming the key
and its value for the first problem: an unknown or missing key, a value of the wrong kind or out of
range, a list of the wrong length, an arm link whose inertia is not positive definite (or breaks
the triangle inequality), a rotor that does not sit on the frame. ``docs/vehicles.md`` is the
reader's version of :data:`SCHEMA` (a test checks that every key is documented there).

Frames are MuJoCo's inside the file (x forward, y left, z up; FLU), SI units. Model error
(``my.toml:arm-mass=1.2``, :mod:`pregme.sim.model_error`) is applied after validation and is not
part of the file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pregme.errors import ConfigError

_TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi
_INF = math.inf


@dataclass(frozen=True)
class Key:
    """One key: its kind, unit, valid range (per element for lists) and whether it may be left out.

    kind: ``float``, ``bool``, ``str``, ``vec2``, ``vec3``, ``vec6`` (fixed-length float
    lists), ``floats`` (one float per arm joint), ``strs``/``ints``/``rotor_floats`` (one per
    rotor), ``per_rotor`` (one float for every rotor, or a list of one per rotor).
    ``lo``/``hi`` bound the value; ``lo_open``/``hi_open`` exclude the bound itself.
    """

    kind: str
    unit: str
    lo: float = -_INF
    hi: float = _INF
    doc: str = ""
    required: bool = True
    lo_open: bool = False
    hi_open: bool = False

    def range_text(self) -> str:
        if self.kind in ("str", "strs", "bool"):
            return "-"
        left = "(" if self.lo_open else "["
        right = ")" if self.hi_open else "]"
        lo = "-inf" if self.lo == -_INF else f"{self.lo:g}"
        hi = "inf" if self.hi == _INF else f"{self.hi:g}"
        return f"{left}{lo}, {hi}{right}"


def _pos(unit, hi=_INF, doc="", **kw):  # a positive quantity
    return Key("float", unit, 0.0, hi, doc, lo_open=True, **kw)


_BOX = {  # a solid box of the base or the gripper
    "name": Key("str", "", doc="unique within its list"),
    "mass": _pos("kg", 100.0, "its mass"),
    "size": Key("vec3", "m", 0.0, 5.0, "full edge lengths", lo_open=True),
    "pos": Key("vec3", "m", -5.0, 5.0, "centre, relative to the hub centre (gripper: the flange)"),
    "yaw": Key("float", "rad", -_TWO_PI, _TWO_PI, "about z", required=False),
}

_INERTIAL = {  # an arm link's mass properties and its capsule (collision, drawing, strike check)
    "mass": _pos("kg", 50.0, "its mass"),
    "cad_mass": _pos("kg", 50.0, "the mass the tensor was given for: the tensor is scaled by mass / cad_mass"),
    "com": Key("vec3", "m", -2.0, 2.0, "centre of mass, link frame"),
    "cad_inertia": Key("vec6", "kg m^2", -10.0, 10.0, "[ixx, iyy, izz, ixy, ixz, iyz] about the CoM, link frame"),
    "capsule_radius": _pos("m", 0.5, "radius of the link's capsule"),
    "capsule_to": Key("vec3", "m", -2.0, 2.0, "the capsule runs from the link origin to this point"),
}

#: Every table and key of the vehicle file. A dict is a table; ``[dict]`` an array of tables.
SCHEMA: dict = {
    "base": {
        "components": [_BOX],
        "arm_mount_pos": Key("vec3", "m", -2.0, 2.0, "the arm's base plate, relative to the hub centre (with an "
                             "arm)", required=False),
        "arm_mount_rpy": Key("vec3", "rad", -_TWO_PI, _TWO_PI, "its orientation, roll-pitch-yaw about fixed x, y, z "
                             "(with an arm)", required=False),
    },
    "rotors": {
        "motor_components": Key("strs", "", doc="the base component each rotor sits on, in the controllers' rotor "
                                "order (4, 6 or 8 rotors; a component named twice carries a coaxial pair)"),
        "spin": Key("ints", "", -1, 1, "+1 counter-clockwise seen from above, -1 clockwise"),
        "tilt_rad": Key("rotor_floats", "rad", -_HALF_PI, _HALF_PI, "the thrust axis turned by this angle about "
                        "the outward radial line from the base centre through the rotor (right-hand rule; 0 = "
                        "upright)", required=False, lo_open=True, hi_open=True),
        "thrust_site_height": Key("float", "m", 0.0, 0.5, "the rotor plane above the motor box centre"),
        "propeller_radius_m": _pos("m", 1.0, "the rotor disc (drawing, the arm's strike check)"),
        "thrust_max_N": Key("per_rotor", "N", 0.0, 1000.0, "per rotor", lo_open=True),
        "thrust_min_N": Key("per_rotor", "N", 0.0, 1000.0, "per rotor; below thrust_max_N"),
        "yaw_moment_coeff_m": Key("per_rotor", "m", 0.0, 0.2, "drag torque per unit thrust", lo_open=True),
        "motor_time_constant_s": Key("per_rotor", "s", 0.0, 1.0, "first-order lag of the thrust (spinning up)",
                                     lo_open=True),
        "motor_time_constant_down_s": Key("per_rotor", "s", 0.0, 1.0, "spinning down, when it differs",
                                          required=False, lo_open=True),
        "esc_omega_min_ratio": Key("float", "", 0.0, 1.0, "the ESC's idle speed / its top speed "
                                   "(a normalised output o gives thrust_max (r + (1 - r) o)^2)",
                                   required=False, hi_open=True),
    },
    "arm": {
        "urdf": Key("str", "", doc="the arm from a URDF file, relative to the vehicle file (instead of "
                    "base_link and links; pregme.sim.arm_import)", required=False),
        "mjcf": Key("str", "", doc="the arm from an MJCF file, likewise", required=False),
        "link_radius_m": _pos("m", 0.5, "capsule radius of an imported link that has no primitive geom",
                              required=False),
        "grasp_site": Key("str", "", doc="a site (MJCF) or a link fixed to the last link (URDF) of the arm file where "
                          "a grasped object is held (instead of a [gripper] block)", required=False),
        "grasp_site_pos": Key("vec3", "m", -1.0, 1.0, "where a grasped object is held, last link's frame (without a "
                              "[gripper] block; set by arm.grasp_site for an imported arm)", required=False),
        "gravity": Key("bool", "", doc="false: the arm links feel no gravity (as the q940 Gazebo model)", required=False),
        "base_link": dict(_INERTIAL),
        "links": [dict(_INERTIAL, **{
            "name": Key("str", "", doc="unique"),
            "joint": Key("str", "", doc="the revolute joint that moves the link; unique"),
            "pos": Key("vec3", "m", -2.0, 2.0, "the joint's origin in the parent link's frame"),
            "rpy": Key("vec3", "rad", -_TWO_PI, _TWO_PI, "the joint frame's orientation in the parent's"),
            "axis": Key("vec3", "", -1.0, 1.0, "the joint axis in its frame (default z)", required=False),
            "range": Key("vec2", "rad", -_TWO_PI, _TWO_PI, "joint limits, low < high"),
        })],
        "drive": {
            "damping": Key("floats", "N m s/rad", 0.0, 1e3, "joint damping"),
            "frictionloss": Key("floats", "N m", 0.0, 1e3, "dry friction"),
            "armature": Key("floats", "kg m^2", 0.0, 10.0, "reflected rotor inertia"),
            "torque_limit_Nm": Key("floats", "N m", 0.0, 1e4, "servo torque limit", lo_open=True),
        },
    },
    "arm_pid": {
        "kp": Key("floats", "N m/rad", 0.0, 1e5, "the servos' position gain"),
        "ki": Key("floats", "N m/(rad s)", 0.0, 1e5, "integral gain"),
        "kd": Key("floats", "N m s/rad", 0.0, 1e4, "derivative gain"),
        "integral_limit_Nm": Key("floats", "N m", 0.0, 1e4, "the integral term's clamp"),
    },
    "gripper": {
        "mount_pos": Key("vec3", "m", -1.0, 1.0, "on the last link's flange (default 0)", required=False),
        "mount_rpy": Key("vec3", "rad", -_TWO_PI, _TWO_PI, "its orientation on the flange (default 0)", required=False),
        "components": [_BOX],
        "ee_site_pos": Key("vec3", "m", -1.0, 1.0, "the end-effector point, flange frame"),
        "grasp_site_pos": Key("vec3", "m", -1.0, 1.0, "where a grasped object is held, flange frame"),
    },
    "payloads": {
        "shaker": {
            "mass": _pos("kg", 20.0, "the mixology scenario's shaker"),
            "radius": _pos("m", 1.0, "a cylinder"),
            "half_height": _pos("m", 2.0, ""),
            "grasp_offset": Key("vec3", "m", -2.0, 2.0, "grasp point from its centre, its frame"),
            "grasp_rpy": Key("vec3", "rad", -_TWO_PI, _TWO_PI, "its frame relative to the grasp frame"),
        },
        "staff": {
            "mass": _pos("kg", 20.0, "the staff scenario's rod"),
            "radius": _pos("m", 1.0, ""),
            "half_length": _pos("m", 5.0, ""),
            "grasp_offset": Key("vec3", "m", -5.0, 5.0, "grasp point from its centre, its frame"),
            "grasp_rpy": Key("vec3", "rad", -_TWO_PI, _TWO_PI, "its frame relative to the grasp frame"),
        },
    },
    "cart": {
        "mass_chassis": _pos("kg", 1e3, "the cart scenario's cart"),
        "mass_handle": _pos("kg", 1e2, ""),
        "chassis_size": Key("vec3", "m", 0.0, 10.0, "full edge lengths", lo_open=True),
        "chassis_height": _pos("m", 5.0, "floor to chassis centre"),
        "wheel_radius": _pos("m", 1.0, ""),
        "rolling_resistance_coeff": Key("float", "", 0.0, 1.0, "C_rr"),
        "damping_Ns_per_m": Key("float", "N s/m", 0.0, 1e4, "viscous, on each horizontal axis"),
        "yaw_frictionloss_Nm": Key("float", "N m", 0.0, 1e4, ""),
        "handle_height": _pos("m", 5.0, "floor to the handle's grasp point"),
        "handle_xy": Key("vec2", "m", -10.0, 10.0, "handle post, cart frame"),
        "position": Key("vec2", "m", -100.0, 100.0, "cart centre on the floor (x, y)"),
    },
    "scene": {
        "gravity_mps2": _pos("m/s^2", 30.0, ""),
        "floor_size": Key("vec2", "m", 0.0, 1e3, "", lo_open=True),
    },
}

#: Tables that may be left out: a vehicle without an arm has none of ``arm``, ``arm_pid``,
#: ``gripper``; one without ``payloads`` or ``cart`` does not fly the scenarios that need them.
OPTIONAL_TABLES = ("arm", "arm_pid", "gripper", "payloads", "payloads.shaker", "payloads.staff", "cart")
#: Rotor counts (the controllers' allocation and the compiled loop: kMaxRotors = 8).
ROTOR_COUNTS = (4, 6, 8)
#: The most arm joints (kMaxArmJoints); 0 is a vehicle without an arm.
MAX_ARM_JOINTS = 8
_ROTOR_ON_FRAME_TOL_M = 0.01


def _fail(where: str, key: str, value, why: str):
    raise ConfigError(f"{where}: {key} = {value!r} {why}")


def _check_number(where: str, name: str, x, key: Key):
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        _fail(where, name, x, "must be a number")
    if not math.isfinite(x):
        _fail(where, name, x, f"must be finite; valid: {key.range_text()} {key.unit}".rstrip())
    below = x <= key.lo if key.lo_open else x < key.lo
    above = x >= key.hi if key.hi_open else x > key.hi
    if below or above:
        _fail(where, name, x, f"is out of range; valid: {key.range_text()} {key.unit}".rstrip())


def _check_value(where: str, name: str, value, key: Key, *, n_joints: int, n_rotors: int):
    kind = key.kind
    if kind == "per_rotor" and not isinstance(value, list):
        kind = "float"
    if kind == "str":
        if not isinstance(value, str) or not value:
            _fail(where, name, value, "must be a non-empty string")
    elif kind == "bool":
        if not isinstance(value, bool):
            _fail(where, name, value, "must be true or false")
    elif kind == "float":
        _check_number(where, name, value, key)
    else:
        length = {"vec2": 2, "vec3": 3, "vec6": 6, "floats": n_joints, "strs": None, "ints": n_rotors,
                  "rotor_floats": n_rotors, "per_rotor": n_rotors}[kind]
        if not isinstance(value, list):
            _fail(where, name, value, "must be a list")
        if length is not None and len(value) != length:
            what = {"floats": "one per arm joint", "ints": "one per rotor", "rotor_floats": "one per rotor",
                    "per_rotor": "one per rotor, or one number for all"}.get(kind, "elements")
            _fail(where, name, value, f"must have {length} entries ({what})")
        for i, x in enumerate(value):
            if kind == "strs":
                if not isinstance(x, str) or not x:
                    _fail(where, f"{name}[{i}]", x, "must be a non-empty string")
            elif kind == "ints":
                if isinstance(x, bool) or x not in (-1, 1):
                    _fail(where, f"{name}[{i}]", x, "must be +1 or -1")
            else:
                _check_number(where, f"{name}[{i}]", x, key)


def _walk(where: str, path: str, table, schema: dict, *, n_joints: int, n_rotors: int):
    if not isinstance(table, dict):
        _fail(where, path.rstrip(".") or "the file", table, "must be a table")
    for k in table:
        if k not in schema:
            _fail(where, f"{path}{k}", table[k], f"is not a known key here; valid: {sorted(schema)}")
    for k, sub in schema.items():
        name = f"{path}{k}"
        if k not in table:
            if (isinstance(sub, Key) and not sub.required) or name in OPTIONAL_TABLES:
                continue
            raise ConfigError(f"{where}: {name} is missing (docs/vehicles.md lists every key)")
        value = table[k]
        if isinstance(sub, Key):
            _check_value(where, name, value, sub, n_joints=n_joints, n_rotors=n_rotors)
        elif isinstance(sub, list):
            if not isinstance(value, list) or not value:
                _fail(where, name, value, "must be a non-empty array of tables")
            for i, item in enumerate(value):
                _walk(where, f"{name}[{i}].", item, sub[0], n_joints=n_joints, n_rotors=n_rotors)
        else:
            _walk(where, f"{name}.", value, sub, n_joints=n_joints, n_rotors=n_rotors)


def link_inertia_tensor(link: dict) -> np.ndarray:
    """The link's 3x3 inertia about its CoM (kg m^2): the CAD tensor scaled by mass / cad_mass."""
    ixx, iyy, izz, ixy, ixz, iyz = (float(v) for v in link["cad_inertia"])
    scale = float(link["mass"]) / float(link["cad_mass"])
    return scale * np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def _check_inertia(where: str, name: str, link: dict):
    inertia = link_inertia_tensor(link)
    eig = np.linalg.eigvalsh(inertia)
    if not eig[0] > 0.0:
        _fail(where, f"{name}.cad_inertia", link["cad_inertia"],
              f"is not positive definite (smallest principal moment {eig[0]:.3g} kg m^2)")
    a, b, c = eig
    if a + b < c * (1.0 - 1e-9):  # a real body's principal moments obey the triangle inequality
        _fail(where, f"{name}.cad_inertia", link["cad_inertia"],
              f"breaks the triangle inequality of principal moments ({a:.3g} + {b:.3g} < {c:.3g} kg m^2)")


def _box_corners_xy(comp: dict) -> np.ndarray:
    sx, sy = 0.5 * comp["size"][0], 0.5 * comp["size"][1]
    yaw = comp.get("yaw", 0.0)
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[sx, sy], [sx, -sy], [-sx, sy], [-sx, -sy]])
    return local @ np.array([[c, s], [-s, c]]) + np.array(comp["pos"][:2])


def _boxes_touch_xy(a: dict, b: dict, tol: float) -> bool:
    """Whether two yawed boxes overlap in the horizontal plane (separating-axis test), within tol."""
    ca, cb = _box_corners_xy(a), _box_corners_xy(b)
    for comp in (a, b):
        yaw = comp.get("yaw", 0.0)
        for axis in (np.array([math.cos(yaw), math.sin(yaw)]), np.array([-math.sin(yaw), math.cos(yaw)])):
            pa, pb = ca @ axis, cb @ axis
            if pa.max() + tol < pb.min() or pb.max() + tol < pa.min():
                return False
    return True


def _unique_names(where: str, table: str, comps: list[dict]):
    names = [c["name"] for c in comps]
    for i, n in enumerate(names):
        if names.index(n) != i:
            _fail(where, f"{table}[{i}].name", n, "is used twice")


def _check_rotors(where: str, params: dict):
    comps = params["base"]["components"]
    names = [c["name"] for c in comps]
    rot = params["rotors"]
    motors = rot["motor_components"]
    if len(motors) not in ROTOR_COUNTS:
        _fail(where, "rotors.motor_components", motors,
              f"has {len(motors)} rotors; valid: {', '.join(map(str, ROTOR_COUNTS))}")
    for i, m in enumerate(motors):
        if m not in names:
            _fail(where, f"rotors.motor_components[{i}]", m, f"is not a base component; valid: {names}")
        first = motors.index(m)
        if first != i:  # a coaxial pair: two rotors on one motor component, spinning opposite ways
            if motors.count(m) > 2:
                _fail(where, "rotors.motor_components", motors, f"names {m!r} {motors.count(m)} times; a component "
                      "carries one rotor, or two (a coaxial pair)")
            if rot["spin"][first] == rot["spin"][i]:
                _fail(where, f"rotors.spin[{i}]", rot["spin"][i], f"must be opposite to rotors.spin[{first}] (rotors "
                      f"{first + 1} and {i + 1} are a coaxial pair on {m!r})")
    frame = [c for c in comps if c["name"] not in motors]
    for i, m in enumerate(motors):
        motor = comps[names.index(m)]
        if not any(_boxes_touch_xy(motor, f, _ROTOR_ON_FRAME_TOL_M) for f in frame):
            _fail(where, f"rotors.motor_components[{i}]", m,
                  f"sits at {motor['pos']} m, outside the frame: its box touches no other base component")
    from pregme.sim.model_builder import rotor_values

    lo, hi = rotor_values(rot, "thrust_min_N"), rotor_values(rot, "thrust_max_N")
    for i in range(len(motors)):
        if not lo[i] < hi[i]:
            idx = f"[{i}]" if isinstance(rot["thrust_min_N"], list) else ""
            _fail(where, f"rotors.thrust_min_N{idx}", float(lo[i]), f"must be below rotors.thrust_max_N = {float(hi[i])!r}")
    _check_allocation(where, params)


def rotor_geometry_B(params: dict) -> tuple[np.ndarray, np.ndarray]:
    """Rotor positions (N, 3; FRD, m, from the base's centre of mass) and unit thrust directions
    (N, 3; FRD, −z_B when upright) from the table, for the checks here (the simulator reads them
    from the built model)."""
    from pregme.sim.model_builder import rotor_axes_flu

    comps = params["base"]["components"]
    rot = params["rotors"]
    mass = np.array([c["mass"] for c in comps], dtype=float)
    com = mass @ np.array([c["pos"] for c in comps], dtype=float) / mass.sum()
    by_name = {c["name"]: c for c in comps}
    pos = np.array([by_name[m]["pos"] for m in rot["motor_components"]], dtype=float)
    axis_flu = rotor_axes_flu(params)
    if axis_flu is None:
        axis_flu = np.tile([0.0, 0.0, 1.0], (len(pos), 1))
    r_flu = pos - com + np.array([0.0, 0.0, rot["thrust_site_height"]])
    flip = np.array([1.0, -1.0, -1.0])  # FLU -> FRD
    return r_flu * flip, -axis_flu * np.array([-1.0, 1.0, 1.0])


def wrench_matrix_B(params: dict) -> np.ndarray:
    """(4, N): rows roll, pitch, yaw torque (FRD, N m) and collective thrust (N) per newton of each
    rotor's thrust (the formula of :func:`pregme.vehicle.rotor_wrench_matrix`, per-rotor κ)."""
    r, a = rotor_geometry_B(params)
    rot = params["rotors"]
    from pregme.sim.model_builder import rotor_values

    kappa = rotor_values(rot, "yaw_moment_coeff_m")
    spin = np.asarray(rot["spin"], dtype=float)
    tau = np.cross(r, a) - (spin * kappa)[:, None] * a
    return np.vstack([tau.T, -a[:, 2]])


def table_mass_kg(params: dict) -> float:
    """Base, arm and gripper mass from the table, kg."""
    total = sum(c["mass"] for c in params["base"]["components"])
    arm = params.get("arm")
    if arm is not None and "links" in arm:
        total += arm["base_link"]["mass"] + sum(link["mass"] for link in arm["links"])
    if "gripper" in params:
        total += sum(c["mass"] for c in params["gripper"]["components"])
    return float(total)


_AXIS_WORDS = ("roll torque", "pitch torque", "yaw torque", "thrust")


def _check_allocation(where: str, params: dict):
    """The rotors make roll, pitch, yaw and thrust independently, and can hover the vehicle."""
    from pregme.sim.model_builder import rotor_values

    W = wrench_matrix_B(params)
    motors = params["rotors"]["motor_components"]
    scale = np.array([1.0, 1.0, 1.0, 0.1])  # torques (N m per N) and thrust on comparable scales
    U, sv, _ = np.linalg.svd(W * scale[:, None])
    if sv[-1] < 1e-6 * sv[0]:
        u = U[:, -1] * scale  # u @ (W f) = 0 for every f: this combination never changes
        u = u / u[np.argmax(np.abs(u))]
        terms = " ".join(f"{'+' if c > 0 else '-'} {'' if abs(abs(c) - 1) < 1e-9 else f'{abs(c):.3g} '}{w}"
                         for c, w in zip(u, _AXIS_WORDS) if abs(c) > 1e-6).lstrip("+ ")
        _fail(where, "rotors.motor_components", motors,
              f"cannot make roll, pitch, yaw and thrust independently: {terms} is zero for every set of rotor "
              f"thrusts (check rotors.spin and the rotor positions)")
    rot = params["rotors"]
    lo, hi = rotor_values(rot, "thrust_min_N"), rotor_values(rot, "thrust_max_N")
    weight = table_mass_kg(params) * params["scene"]["gravity_mps2"]
    lift = float(W[3] @ hi)
    if lift <= weight:
        _fail(where, "rotors.thrust_max_N", rot["thrust_max_N"],
              f"lifts {lift:.1f} N with every rotor at its maximum; the vehicle weighs {weight:.1f} N")
    target = np.array([0.0, 0.0, 0.0, weight])
    f = np.linalg.pinv(W) @ target
    if np.all(f >= lo - 1e-9) and np.all(f <= hi + 1e-9):
        return
    from scipy.optimize import linprog

    res = linprog(np.zeros(len(lo)), A_eq=W, b_eq=target, bounds=list(zip(lo, hi)), method="highs")
    if res.status != 0:
        _fail(where, "rotors.motor_components", motors,
              f"cannot hover: no rotor thrusts within their limits give zero torque and the weight {weight:.1f} N "
              "(the rotors sit too far to one side of the centre of mass)")


def _check_arm_presence(where: str, params: dict):
    """Which arm tables come together, and how many joints (before the key-by-key walk, whose
    per-joint lists take their length from it)."""
    has_arm = isinstance(params.get("arm"), dict)
    for table in ("arm_pid", "gripper"):
        if table in params and not has_arm:
            _fail(where, table, "{...}", "is given without an [arm]")
    base = params.get("base") if isinstance(params.get("base"), dict) else {}
    if not has_arm:
        for key in ("arm_mount_pos", "arm_mount_rpy"):
            if key in base:
                _fail(where, f"base.{key}", base[key], "is given without an [arm]")
        return
    for key in ("base.arm_mount_pos", "base.arm_mount_rpy", "arm_pid"):
        table, _, sub = key.partition(".")
        if (sub and sub not in base) or (not sub and table not in params):
            raise ConfigError(f"{where}: {key} is missing (a vehicle with an arm needs it; docs/vehicles.md)")
    links = params["arm"].get("links")
    if isinstance(links, list) and len(links) > MAX_ARM_JOINTS:
        _fail(where, "arm.links", [link.get("name") if isinstance(link, dict) else link for link in links],
              f"has {len(links)} joints; valid: 1 to {MAX_ARM_JOINTS} (no [arm] at all for none)")


def _check_arm(where: str, params: dict):
    if "arm" not in params:
        return
    arm = params["arm"]
    _check_inertia(where, "arm.base_link", arm["base_link"])
    seen_names, seen_joints = set(), set()
    for i, link in enumerate(arm["links"]):
        _check_inertia(where, f"arm.links[{i}]", link)
        lo, hi = link["range"]
        if not lo < hi:
            _fail(where, f"arm.links[{i}].range", link["range"], "must be [low, high] with low < high")
        if "axis" in link and not np.linalg.norm(link["axis"]) > 0.5:
            _fail(where, f"arm.links[{i}].axis", link["axis"], "must be a unit vector")
        for key, seen in (("name", seen_names), ("joint", seen_joints)):
            if link[key] in seen:
                _fail(where, f"arm.links[{i}].{key}", link[key], "is used twice")
            seen.add(link[key])
    if "gripper" in params:
        _unique_names(where, "gripper.components", params["gripper"]["components"])
        if "grasp_site_pos" in arm:
            _fail(where, "arm.grasp_site_pos", arm["grasp_site_pos"], "is given beside a [gripper] block, which has "
                  "its own gripper.grasp_site_pos; give the grasp site once")


#: The thrust-to-weight a vehicle keeps with what a scenario makes it carry (the payload, or the
#: cart's handle and rolling resistance), else that scenario is refused.
PAYLOAD_THRUST_TO_WEIGHT_MIN = 1.2


def carried_kg(params: dict, *, scene: str = "default", payload: str | None = None) -> float:
    """What a scene makes the vehicle carry, kg: the payload's mass; for the cart, its handle's
    mass and its rolling resistance ``C_rr m g`` as an equivalent weight."""
    kg = float(params["payloads"][payload]["mass"]) if payload is not None else 0.0
    if scene == "cart":
        cart = params["cart"]
        kg += cart["mass_handle"] + cart["rolling_resistance_coeff"] * (cart["mass_chassis"] + cart["mass_handle"])
    return kg


def check_payload_margin(params: dict, *, scene: str = "default", payload: str | None = None, where: str) -> None:
    """Refuse a scene whose load leaves the vehicle less than PAYLOAD_THRUST_TO_WEIGHT_MIN (one line)."""
    from pregme.sim.model_builder import rotor_values

    kg = carried_kg(params, scene=scene, payload=payload)
    if kg == 0.0:
        return
    lift = float(wrench_matrix_B(params)[3] @ rotor_values(params["rotors"], "thrust_max_N"))
    ratio = lift / ((table_mass_kg(params) + kg) * params["scene"]["gravity_mps2"])
    if ratio < PAYLOAD_THRUST_TO_WEIGHT_MIN:
        what = f"payload={payload!r}" if payload is not None else f"scene={scene!r}"
        raise ConfigError(f"{where}: {what} makes it carry {kg:.3f} kg: thrust-to-weight {ratio:.2f}; valid: >= "
                          f"{PAYLOAD_THRUST_TO_WEIGHT_MIN:g} (rotors.thrust_max_N, or a lighter load)")


def _check_strike(where: str, params: dict):
    """The strike rule: an arm that can reach into a rotor disc within its joint ranges is refused."""
    from pregme.sim.arm_clearance import load_clearance

    c = load_clearance(params)
    if c is not None and c.strikes:
        joints = ", ".join(f"{x:+.2f}" for x in c.joint_pos)
        raise ConfigError(f"{where}: the arm can strike rotor {c.rotor}: {c.link} reaches {-c.clearance_m * 100:.1f} cm "
                          f"into its disc at joints ({joints}) rad; narrow arm.links[].range to exclude it "
                          "(pregme vehicle FILE measures the clearance)")


def _check_cross_keys(where: str, params: dict):
    _unique_names(where, "base.components", params["base"]["components"])
    _check_arm(where, params)
    _check_rotors(where, params)
    _check_strike(where, params)


def validate(params: dict, *, where: str) -> None:
    """Check a parsed vehicle table against :data:`SCHEMA` and the rules between keys.

    ``where`` names the table in every message (the file's path, or the shipped name).

    Raises
    ------
    ConfigError
        At the first problem, naming the key (dotted, with list indices) and its value.
    """
    if not isinstance(params, dict):
        _fail(where, "the file", params, "must be a table")
    links = params["arm"].get("links") if isinstance(params.get("arm"), dict) else None
    n_joints = len(links) if isinstance(links, list) else 0
    rotors = params.get("rotors", {})
    motors = rotors.get("motor_components") if isinstance(rotors, dict) else None
    n_rotors = len(motors) if isinstance(motors, list) else 0
    _check_arm_presence(where, params)
    _walk(where, "", params, SCHEMA, n_joints=n_joints, n_rotors=n_rotors)
    _check_cross_keys(where, params)


def is_vehicle_path(table: str) -> bool:
    """Whether a vehicle name is a file (it ends in ``.toml``) rather than a shipped name."""
    return table.endswith(".toml")


def read(path: str | Path) -> dict:
    """Parse and validate a vehicle file; the parsed table (a fresh dict).

    Raises
    ------
    ConfigError
        If the file does not exist or is not TOML (one line, with the path), or fails :func:`validate`.
    """
    import tomllib

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"vehicle={str(path)!r}: no such file")
    try:
        params = tomllib.loads(p.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ConfigError(f"vehicle={str(path)!r} is not valid TOML: {e}") from None
    arm = params.get("arm")
    if isinstance(arm, dict) and ("urdf" in arm or "mjcf" in arm):
        _import_arm(params, p, where=str(path))
    elif isinstance(arm, dict) and "grasp_site" in arm:
        _fail(str(path), "arm.grasp_site", arm["grasp_site"], "names a site of an arm file (arm.urdf or arm.mjcf); "
              "an arm given as arm.links gives arm.grasp_site_pos")
    validate(params, where=str(path))
    return params


def _import_arm(params: dict, path: Path, *, where: str) -> None:
    """Fill ``arm.base_link`` and ``arm.links`` from the arm file the table names."""
    from pregme.sim.arm_import import import_arm

    arm = params["arm"]
    kinds = [k for k in ("urdf", "mjcf") if k in arm]
    if len(kinds) > 1 or "base_link" in arm or "links" in arm:
        given = kinds + [k for k in ("base_link", "links") if k in arm]
        raise ConfigError(f"{where}: arm gives {given}; give the arm either as arm.urdf or arm.mjcf, or as "
                          "arm.base_link and arm.links")
    file = arm[kinds[0]]
    if not isinstance(file, str) or not file:
        _fail(where, f"arm.{kinds[0]}", file, "must be a file name")
    radius = arm.get("link_radius_m")
    site = arm.get("grasp_site")
    if site is not None and (not isinstance(site, str) or not site):
        _fail(where, "arm.grasp_site", site, "must be the name of a site or link in the arm file")
    if site is not None and "gripper" in params:
        _fail(where, "arm.grasp_site", site, "is given beside a [gripper] block, which has its own "
              "gripper.grasp_site_pos; give the grasp site once")
    imported = import_arm(path.parent / file, link_radius_m=radius if isinstance(radius, (int, float)) else None,
                          grasp_site=site, where=where)
    arm.update(imported)


def schema_rows() -> list[tuple[str, str, str, str, str]]:
    """``(key, kind, unit, valid range, meaning)`` for every key of :data:`SCHEMA`, in file order."""
    rows = []

    def walk(prefix: str, schema: dict):
        for k, sub in schema.items():
            if isinstance(sub, Key):
                req = "" if sub.required else " (optional)"
                rows.append((f"{prefix}{k}", sub.kind, sub.unit or "-", sub.range_text(), sub.doc + req))
            elif isinstance(sub, list):
                walk(f"{prefix}{k}[].", sub[0])
            else:
                walk(f"{prefix}{k}.", sub)

    walk("", SCHEMA)
    return rows

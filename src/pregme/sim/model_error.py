"""Model error: a plant that differs from what its controllers are told.

Written after the vehicle's name, each setting as ``:key=value``:
``paper:arm-mass=1.2:payload=0.3`` is the paper's vehicle whose arm links are 20 % heavier and that
carries 0.3 kg nobody told the controller about. The simulator builds the MuJoCo model from the
changed table, while :attr:`pregme.sim.plant.Plant.vehicle_info` (everything a controller is given,
and the nominal numbers of the ground-truth coupling Δ) comes from the unchanged one, so the
error shows up in Δ as a disturbance, as a real vehicle's would.

==================  ======================================================================  ===============
key                 what changes in the plant                                               valid
==================  ======================================================================  ===============
``arm-mass``        every moving arm link's mass (and its inertia with it) × the factor     (0.25, 4]
``base-inertia``    the base's inertia tensor × the factor (mass and centre of mass kept)   (0.25, 4]
``motor-tau``       the rotors' motor time constants (up and down) × the factor              (0.25, 4]
``com``             the base's centre of mass moved by ``x,y,z`` m, body FRD (the body       each in
                    frame, rotors, arm mount and the motion-capture point stay)             [-0.1, 0.1]
``payload``         a point-like mass (kg; a 3 cm sphere) rigidly in the gripper at its     [0, 2]
                    grasp point, not in the controller's total mass
==================  ======================================================================  ===============

A factor of 1, an offset of 0 and a mass of 0 are the nominal plant; the canonical spelling
(:meth:`ModelError.suffix`) lists only the keys that differ, in the table's order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pregme.errors import ConfigError

#: key -> (ModelError field, what it is)
MODEL_ERROR_KEYS = {
    "arm-mass": ("arm_mass_scale", "arm link masses and inertias x factor, (0.25, 4]"),
    "base-inertia": ("base_inertia_scale", "base inertia x factor, (0.25, 4]"),
    "motor-tau": ("motor_tau_scale", "motor time constants x factor, (0.25, 4]"),
    "com": ("com_offset_B", "base centre of mass moved by x,y,z m (FRD), each in [-0.1, 0.1]"),
    "payload": ("payload_kg", "unmodelled mass in the gripper, kg, [0, 2]"),
}
SCALE_RANGE = (0.25, 4.0)
COM_LIMIT_M = 0.1
PAYLOAD_MAX_KG = 2.0
PAYLOAD_RADIUS_M = 0.03


@dataclass(frozen=True)
class ModelError:
    """How the plant differs from the nominal vehicle (module docstring)."""

    arm_mass_scale: float = 1.0
    base_inertia_scale: float = 1.0
    motor_tau_scale: float = 1.0
    com_offset_B: tuple[float, float, float] = (0.0, 0.0, 0.0)
    payload_kg: float = 0.0

    @property
    def is_nominal(self) -> bool:
        return self == ModelError()

    def suffix(self) -> str:
        """The ``:key=value`` settings that differ from nominal (``""`` for the nominal plant)."""
        parts = []
        for key, (attr, _) in MODEL_ERROR_KEYS.items():
            value = getattr(self, attr)
            if value != getattr(ModelError(), attr):
                text = ",".join(f"{v:g}" for v in value) if key == "com" else f"{value:g}"
                parts.append(f":{key}={text}")
        return "".join(parts)

    def apply(self, params: dict) -> None:
        """Change the vehicle table ``params`` (a copy the caller owns) in place."""
        arm = params.get("arm") or {}
        from pregme.sim.model_builder import grasp_point

        if self.payload_kg > 0.0 and grasp_point(params) is None:
            raise ConfigError(f"model error payload={self.payload_kg:g} kg needs a grasp point to hold it; "
                              "this vehicle has no arm or no grasp site")
        for link in arm.get("links", []):
            link["mass"] = link["mass"] * self.arm_mass_scale  # model_builder.link_inertia scales with it
        rot = params["rotors"]
        for key in ("motor_time_constant_s", "motor_time_constant_down_s"):
            if key in rot:  # one number for every rotor, or one per rotor
                tau = rot[key]
                rot[key] = [t * self.motor_tau_scale for t in tau] if isinstance(tau, list) else tau * self.motor_tau_scale
        base = params["base"]
        base["inertia_scale"] = self.base_inertia_scale
        x, y, z = self.com_offset_B
        base["com_offset_flu"] = [x, -y, -z]  # FRD -> the table's FLU
        if arm.get("links"):  # on the gripper, else (an arm without a [gripper] block) on the arm's grasp frame
            holder = params["gripper"] if "gripper" in params else arm
            holder["unmodelled_payload"] = {"mass": self.payload_kg, "radius": PAYLOAD_RADIUS_M}


def _scale(where: str, text: str) -> float:
    lo, hi = SCALE_RANGE
    try:
        x = float(text)
    except ValueError:
        x = math.nan
    if not (math.isfinite(x) and lo < x <= hi):
        raise ConfigError(f"{where}={text!r} must be a factor in ({lo:g}, {hi:g}]")
    return x


def parse_model_error(settings, where: str = "vehicle") -> ModelError:
    """A :class:`ModelError` from ``["key=value", ...]`` (the parts after the vehicle's name).

    Raises
    ------
    ConfigError
        One line naming the setting, its value and what is valid.
    """
    fields: dict = {}
    for item in settings:
        key, sep, text = item.partition("=")
        if not sep or key not in MODEL_ERROR_KEYS:
            raise ConfigError(f"{where}: model-error setting {item!r} is not known; valid: "
                              + "; ".join(f"{k}=({what})" for k, (_, what) in MODEL_ERROR_KEYS.items()))
        attr = MODEL_ERROR_KEYS[key][0]
        if attr in fields:
            raise ConfigError(f"{where}: model-error setting {key!r} is given twice")
        name = f"{where} {key}"
        if key == "com":
            try:
                vec = tuple(float(v) for v in text.split(","))
            except ValueError:
                vec = ()
            if len(vec) != 3 or not all(math.isfinite(v) and abs(v) <= COM_LIMIT_M for v in vec):
                raise ConfigError(f"{name}={text!r} must be x,y,z in m (FRD), each in "
                                  f"[{-COM_LIMIT_M:g}, {COM_LIMIT_M:g}]")
            fields[attr] = vec
        elif key == "payload":
            try:
                x = float(text)
            except ValueError:
                x = math.nan
            if not (math.isfinite(x) and 0.0 <= x <= PAYLOAD_MAX_KG):
                raise ConfigError(f"{name}={text!r} must be a mass in [0, {PAYLOAD_MAX_KG:g}] kg")
            fields[attr] = x
        else:
            fields[attr] = _scale(name, text)
    return ModelError(**fields)


def split_model_error(vehicle: str) -> tuple[str, ModelError]:
    """``"q940:no-arm-gravity:payload=0.3"`` -> ``("q940:no-arm-gravity", ModelError(payload_kg=0.3))``:
    the nominal vehicle (what controllers are told) and how the plant differs from it."""
    if not isinstance(vehicle, str):
        raise ConfigError(f"vehicle={vehicle!r} must be a vehicle name")
    parts = vehicle.split(":")
    nominal = [p for p in parts if "=" not in p]
    return ":".join(nominal), parse_model_error([p for p in parts if "=" in p], where=f"vehicle={vehicle!r}")

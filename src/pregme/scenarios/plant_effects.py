"""What the real vehicle has that the ideal plant lacks: the effect magnitudes of a plant profile.

A profile (``ideal``, ``lab`` or a TOML file) is a :class:`PlantEffects`: one magnitude per
effect, each with its lab prior (the literature value, scaled to the paper's vehicle), its
physically plausible range and its source (:data:`MAGNITUDES`). A magnitude of 0 switches its
effect off; ``ideal`` has every magnitude at 0 and is the simulator as it was before these effects
(bit for bit). The models that use the numbers are in :mod:`pregme.sim.plant` (rotor drag,
blade flapping, frame drag, downwash on the arm and payload, rotor spread, thrust curve, battery,
servos),
:mod:`pregme.sim.sensors` (vibration through the IMU filter, the Wi-Fi link), and the same
command-path arithmetic in ``cpp/sim/trial.hpp``; ``docs/real-flights.md`` states each equation.

Profile TOML::

    [effects]
    rotor_drag_kd = 1.4e-3      # any subset of MAGNITUDES; the rest are 0 (off)
    ...
    [provenance]                # optional, free-form (pregme calibrate writes it)

No MuJoCo here (the ``scenarios`` layer describes a trial without running it).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from pregme.errors import ConfigError

# The paper vehicle's rotors (models/vehicle_paper.toml: 0.2286 m radius, 41.3 N maximum thrust).
# Rotor speed from thrust, omega = sqrt(T / K_T): K_T from an 18-inch propeller's static thrust
# coefficient C_T ~ 0.10 (T = C_T rho n^2 D^4) reaching 41.3 N at 553 rad/s (E: estimate, no
# propeller datasheet for the paper's vehicle).
ROTOR_THRUST_COEFF = 41.3 / 553.0**2   # N / (rad/s)^2
ROTOR_BLADES = 2
AIR_DENSITY = 1.204                    # kg/m^3, 20 degC sea level
ROTOR_RADIUS_M = 0.2286


@dataclass(frozen=True)
class Magnitude:
    """One effect magnitude: lab prior, plausible range [lo, hi] (0 is always allowed: off), unit, source."""

    prior: float
    lo: float
    hi: float
    unit: str
    source: str


#: Every magnitude of a profile. Scaling of RotorPy's Hummingbird coefficients (rotor radius about
#: 0.1 m) to the paper's 0.2286 m rotors: the H-force of blade-element theory grows as
#: rho A R (omega R) (v / omega R) ~ R^3 per unit rotor speed and airspeed, so x (0.2286/0.1)^3 = 12;
#: the flapping lever (k_flap / k_d) as R.
MAGNITUDES: dict[str, Magnitude] = {
    "rotor_drag_kd": Magnitude(
        1.4e-3, 4.0e-4, 4.0e-3, "N per (rad/s · m/s)",
        "rotor (induced) drag H = -k_d omega v_inplane per rotor; RotorPy Hummingbird k_d 1.19e-4 "
        "x 12 (R^3 scaling); Faessler et al. RA-L 2018"),
    "rotor_drag_kz": Magnitude(
        2.7e-3, 0.0, 8.0e-3, "N per (rad/s · m/s)",
        "rotor vertical drag -k_z omega v_axial (thrust lost climbing); RotorPy k_z 2.32e-4 x 12"),
    "flapping_lever_m": Magnitude(
        0.065, 0.0, 0.15, "m",
        "blade-flapping moment as the H-force acting this far above the disc (k_flap / k_d); "
        "RotorPy Hummingbird k_flap/k_d 0.028 m x 0.2286/0.1"),
    "frame_drag_cd": Magnitude(
        1.0, 0.3, 2.0, "-",
        "quadratic drag of the base, the arm links and the payload, F = -1/2 rho C_d A |v| v at each "
        "body's centre of mass, A the mean face of its equivalent inertia box (as MuJoCo's fluid "
        "model sizes it); C_d 1 a flat plate, RotorPy c_D range"),
    "downwash_cd": Magnitude(
        1.0, 0.5, 1.5, "-",
        "drag coefficient of the arm links, gripper and payload in the rotors' wake: F = 1/2 rho C_d A v^2 "
        "along the rotor axis, v the momentum-theory induced velocity below the disc "
        "v_h (1 + z / sqrt(z^2 + R^2)), v_h = sqrt(T / (2 rho pi R^2)); C_d of a cylinder in cross "
        "flow about 1 (Hoerner); the wake's magnitudes on an arm were never measured (Ollero et al. "
        "T-RO 2021 name the interaction)"),
    "rotor_thrust_spread": Magnitude(
        0.03, 0.0, 0.08, "relative SD",
        "per-rotor thrust coefficient drawn per trial N(1, sd^2); inference: motors and propellers "
        "of one batch (Eschmann et al. 2024 identify such differences in flight)"),
    "rotor_torque_spread": Magnitude(
        0.05, 0.0, 0.15, "relative SD", "per-rotor drag-torque coefficient, drawn per trial; inference"),
    "motor_tau_spread": Magnitude(
        0.10, 0.0, 0.30, "relative SD", "per-rotor motor time constant, drawn per trial; inference"),
    "thrust_curve_error": Magnitude(
        0.05, -0.15, 0.15, "-",
        "the plant's thrust per command against the controller's: u' = u (1 + c (u / T_hover - 1)) "
        "(exact at hover); PX4 THR_MDL_FAC identifies a curvature of this size"),
    "battery_start_deficit": Magnitude(
        0.04, 0.0, 0.12, "fraction",
        "thrust per command lost to the pack's state of charge at take-off, drawn per trial "
        "U(0, max); inference from LiPo voltage 4.2 -> 3.8 V per cell over a flight"),
    "battery_sag_per_min": Magnitude(
        0.01, 0.0, 0.04, "fraction per minute",
        "thrust per command lost as the pack drains during the flight; PX4 MC_BAT_SCALE_EN compensates it"),
    "servo_lag_s": Magnitude(
        0.015, 0.0, 0.08, "s",
        "first-order lag of each arm joint's position loop on its reference (UART -> CAN -> joint drive); "
        "inference"),
    "servo_backlash_rad": Magnitude(
        0.004, 0.0, 0.02, "rad",
        "backlash (dead band, full width) between each arm joint's reference and its drive; "
        "inference: harmonic/planetary joint gearing 0.1-1 deg"),
    "vibration_accel_mps2": Magnitude(
        2.0, 0.3, 8.0, "m/s² RMS per axis",
        "raw accelerometer vibration at the IMU: rotor and blade-pass harmonics plus broadband; "
        "PX4 vibration docs: well isolated airframes show a few m/s² raw"),
    "vibration_gyro_rad_s": Magnitude(
        0.08, 0.01, 0.5, "rad/s RMS per axis", "raw gyro vibration at the IMU; inference, same spectrum"),
    "imu_cutoff_hz": Magnitude(
        30.0, 10.0, 100.0, "Hz",
        "onboard IMU low-pass (2nd-order Butterworth) that the vibration passes through; PX4 "
        "IMU_GYRO_CUTOFF / IMU_ACCEL_CUTOFF default 30 Hz (the Pixhawk 4 runs every stack flown)"),
    "link_latency_median_s": Magnitude(
        0.004, 0.001, 0.02, "s",
        "Wi-Fi one-way latency X ~ lognormal(median m, log-SD s); the frame's latency is "
        "mocap_latency_s + X - m (median unchanged, a long tail); inference for 5 GHz 802.11 in a lab"),
    "link_latency_log_sd": Magnitude(
        0.8, 0.2, 1.5, "-", "log-SD of the Wi-Fi latency (its tail); inference"),
    "link_burst_prob": Magnitude(
        0.003, 0.0, 0.02, "per frame",
        "probability that a burst of lost frames starts (Gilbert-Elliott two-state channel); inference"),
    "link_burst_frames": Magnitude(
        4.0, 1.0, 20.0, "frames", "mean length of a burst of lost frames (geometric); inference"),
}

#: Effects whose magnitudes travel together: the effect is on when its first magnitude is non-zero.
EFFECTS = {
    "rotor_drag": ("rotor_drag_kd", "rotor_drag_kz", "flapping_lever_m"),
    "frame_drag": ("frame_drag_cd",),
    "downwash": ("downwash_cd",),
    "rotor_spread": ("rotor_thrust_spread", "rotor_torque_spread", "motor_tau_spread"),
    "thrust_curve": ("thrust_curve_error",),
    "battery": ("battery_start_deficit", "battery_sag_per_min"),
    "servos": ("servo_lag_s", "servo_backlash_rad"),
    "vibration": ("vibration_accel_mps2", "vibration_gyro_rad_s", "imu_cutoff_hz"),
    "link": ("link_latency_median_s", "link_latency_log_sd", "link_burst_prob", "link_burst_frames"),
}

PROFILES = ("ideal", "lab")


@dataclass(frozen=True)
class PlantEffects:
    """The magnitudes of one profile (:data:`MAGNITUDES`; 0 = off) and where they came from."""

    name: str = "ideal"
    values: tuple = ()          # ((magnitude, value), ...) of the non-zero ones, sorted
    provenance: tuple = ()      # ((key, value), ...) free-form, e.g. the calibration's

    def get(self, key: str) -> float:
        if key not in MAGNITUDES:
            raise ConfigError(f"plant effect {key!r} is not known; valid: {', '.join(MAGNITUDES)}")
        return dict(self.values).get(key, 0.0)

    def on(self, effect: str) -> bool:
        return self.get(EFFECTS[effect][0]) != 0.0

    @property
    def is_ideal(self) -> bool:
        return not self.values

    def as_dict(self) -> dict[str, float]:
        return {k: self.get(k) for k in MAGNITUDES}

    def replace(self, name: str | None = None, **changes) -> "PlantEffects":
        """A copy with some magnitudes changed (validated)."""
        vals = dict(self.values) | changes
        return make_effects(vals, name=self.name if name is None else name, provenance=dict(self.provenance))


def check_magnitude(key: str, value, where: str = "plant") -> float:
    """``value`` as a float if it is 0 or inside ``key``'s plausible range; else ConfigError (one line)."""
    if key not in MAGNITUDES:
        raise ConfigError(f"{where}.{key} is not a plant effect; valid: {', '.join(MAGNITUDES)}")
    spec = MAGNITUDES[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{where}.{key}={value!r} must be a finite number")
    v = float(value)
    if v != 0.0 and not spec.lo <= v <= spec.hi:
        raise ConfigError(f"{where}.{key}={value!r} is outside its plausible range [{spec.lo:g}, {spec.hi:g}] "
                          f"{spec.unit} (or 0: off)")
    return v


def make_effects(values: dict, *, name: str = "custom", provenance: dict | None = None,
                 where: str = "plant") -> PlantEffects:
    vals = {k: check_magnitude(k, v, where) for k, v in values.items()}
    for effect, keys in EFFECTS.items():  # an effect with its first magnitude off is off as a whole
        if vals.get(keys[0], 0.0) == 0.0:
            for k in keys[1:]:
                vals.pop(k, None)
    if vals.get("link_latency_median_s", 0.0) and not vals.get("link_latency_log_sd", 0.0):
        raise ConfigError(f"{where}.link_latency_log_sd must be given with link_latency_median_s")
    if vals.get("vibration_accel_mps2", 0.0) and not vals.get("imu_cutoff_hz", 0.0):
        raise ConfigError(f"{where}.imu_cutoff_hz must be given with vibration_accel_mps2")
    items = tuple(sorted((k, v) for k, v in vals.items() if v != 0.0))
    prov = tuple(sorted((str(k), _frozen(v)) for k, v in (provenance or {}).items()))
    return PlantEffects(name=name, values=items, provenance=prov)


def _frozen(v):
    if isinstance(v, dict):
        return tuple(sorted((str(k), _frozen(x)) for k, x in v.items()))
    if isinstance(v, list):
        return tuple(_frozen(x) for x in v)
    return v


def lab_prior() -> PlantEffects:
    """Every effect on at its literature prior (the calibration's starting point)."""
    return make_effects({k: m.prior for k, m in MAGNITUDES.items()}, name="lab-prior")


def profile_path(name: str) -> Path:
    return Path(str(resources.files("pregme.scenarios").joinpath("plants", f"{name}.toml")))


def load_plant(profile) -> PlantEffects:
    """``"ideal"``, ``"lab"``, a TOML path, or a :class:`PlantEffects` (returned as is).

    Raises
    ------
    ConfigError
        An unknown profile, an unreadable file, or a magnitude outside its range (one line each).
    """
    if isinstance(profile, PlantEffects):
        return profile
    if profile is None or profile == "ideal":
        return PlantEffects()
    if not isinstance(profile, (str, Path)):
        raise ConfigError(f"plant={profile!r} must be one of {', '.join(PROFILES)} or a .toml file")
    text = str(profile)
    if text in PROFILES:
        path, name = profile_path(text), text
    elif text.endswith(".toml"):
        path, name = Path(text), Path(text).stem
        if not path.is_file():
            raise ConfigError(f"plant={text!r}: no such file")
    else:
        raise ConfigError(f"plant={text!r} is not known; valid: {', '.join(PROFILES)} or FILE.toml")
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as err:
        raise ConfigError(f"plant={text!r}: cannot read it ({err})") from None
    unknown = set(data) - {"effects", "provenance"}
    if unknown:
        raise ConfigError(f"plant={text!r}: {sorted(unknown)[0]!r} is not a known table; valid: effects, provenance")
    eff = data.get("effects", {})
    if not isinstance(eff, dict):
        raise ConfigError(f"plant={text!r}: effects must be a table")
    return make_effects(eff, name=name, provenance=data.get("provenance"), where=f"{name}.effects")


def profile_toml(effects: PlantEffects, provenance: dict | None = None) -> str:
    """The TOML text of a profile (what :func:`load_plant` reads)."""
    lines = ["# A plant profile (pregme.scenarios.plant_effects): magnitudes, 0 or absent = off.", "[effects]"]
    for k, v in effects.as_dict().items():
        if v != 0.0:
            lines.append(f"{k} = {v!r}   # {MAGNITUDES[k].unit}")
    if provenance:
        lines.append("")
        lines.append("[provenance]")
        for k, v in provenance.items():
            lines.append(f"{k} = {_toml_value(v)}")
    return "\n".join(lines) + "\n"


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    s = str(v).replace("\\", "\\\\").replace('"', '\\"')
    return f'"{s}"'


def induced_velocity(thrust_N: float, z_below_m: float, rho: float = AIR_DENSITY,
                     radius_m: float = ROTOR_RADIUS_M) -> float:
    """Momentum theory: the axial induced velocity on a rotor's axis ``z_below_m`` below its disc,
    m/s: ``v_h (1 + z / sqrt(z² + R²))`` with the hover value ``v_h = sqrt(T / (2 rho A))``,
    ``A = pi R²`` (v_h at the disc, 2 v_h in the far wake). 0 above the disc."""
    if z_below_m <= 0.0:
        return 0.0
    v_h = math.sqrt(max(thrust_N, 0.0) / (2.0 * rho * math.pi * radius_m * radius_m))
    return v_h * (1.0 + z_below_m / math.sqrt(z_below_m * z_below_m + radius_m * radius_m))

"""Scenarios: the paper's experiments as TOML files shipped with the package, loaded and validated.

A scenario file (``src/pregme/scenarios/<name>.toml``) has these keys (NED, SI; every one checked):

``name``, ``description``            strings
``duration_s``                       trial length, s, (0, 3600]
``physics_dt_s``                     physics step, s, [1e-4, 1e-3] (default 0.001)
``payload``                          "none" | "shaker" | "staff" (default "none")
``payload_start_p_W``                where the payload's centre starts, free and at rest (m, NED);
                                     without it the payload starts held in the gripper
``scene``                            "default" | "cart" (default "default")
``start_p_W``, ``yaw_rad``           where the reference starts and the vehicle starts, at rest (m;
                                     rad, default 0)
``start_offset_m``                   the vehicle starts this far from the reference's start (m, NED,
                                     each in [-1, 1]; default 0): ``Scenario.start_p_W`` is then the
                                     vehicle's start, ``Scenario.reference_start_p_W`` the reference's
``metrics_window_s``                 [t0, t1] of the scored phase, s (default the whole trial)
``steady_band_m``                    per-axis band of the steady-state metric, m (default 0.05 = the
                                     paper's ρ∞ of position)
``settled_from_s``                   start of the settled window, s, inside ``metrics_window_s``: the
                                     fixed window of the settled metric (:mod:`pregme.metrics`),
                                     the same for every controller (default: none)
``[[segments]]``                     the reference of the base (see :mod:`pregme.scenarios.trajectories`):
                                     ``kind`` and its fields
``[[arm]]``                          ``t_s`` and ``profile`` (a name of :mod:`pregme.scenarios.arm_profiles`);
                                     the profile's clock starts at ``t_s``; the runner cross-fades
                                     from the previous profile over its first second
``[[events]]``                       ``t_s``, ``action`` ("attach" | "release") and ``object``
                                     ("shaker" | "cart", only for attach)
``[perturbation]``                   per-trial random changes: ``p0_sd_m`` (initial position SD per
                                     axis, m), ``yaw0_sd_rad``, ``arm_time_sd_s`` (shift of the arm
                                     profile clock), ``mocap_phase`` (random phase of the mocap clock,
                                     true/false)
``[limits]``                         when a trial stops: ``crash_height_m`` (base height above the
                                     ground), ``max_tilt_deg``, ``max_rate_rad_s``, ``flyaway_err_m``
                                     (distance from the reference)
``[sensors]``                        overrides of :class:`pregme.scenarios.sensors.SensorConfig`
``plant``                            the plant profile: ``"ideal"`` (default), ``"lab"`` or a .toml
                                     path (:mod:`pregme.scenarios.plant_effects`; ``--plant`` overrides it)
``[[faults]]``                       faults in flight: ``kind``, ``t_s``, ``duration_s``, ``magnitude``,
                                     ``target`` (see :mod:`pregme.scenarios.faults`)

Every invalid key or value raises :class:`pregme.errors.ConfigError` naming the key, the value and
what is valid.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path


from pregme.errors import ConfigError
from pregme.scenarios.sensors import SensorConfig
from pregme.scenarios.trajectories import Trajectory, build_trajectory

PAYLOADS = ("none", "shaker", "staff")
SCENES = ("default", "cart")
ACTIONS = ("attach", "release")
OBJECTS = ("shaker", "cart")
SEGMENT_FIELDS = {
    "hold": {"duration_s"},
    "step": {"duration_s", "to"},
    "move": {"duration_s", "to"},
    "cruise": {"to", "speed_mps", "ramp_s"},
    "circle": {"duration_s", "radius_m", "period_s", "direction", "ramp_in_s", "ramp_out_s"},
    "figure8": {"duration_s", "amp_x_m", "amp_y_m", "period_s", "ramp_in_s", "ramp_out_s"},
}


@dataclass(frozen=True)
class SegmentSpec:
    """One reference segment as written in the file (fields unused by its kind are None)."""

    kind: str
    duration_s: float | None = None
    to: tuple[float, float, float] | None = None
    speed_mps: float | None = None
    ramp_s: float | None = None
    radius_m: float | None = None
    period_s: float | None = None
    direction: int | None = None
    amp_x_m: float | None = None
    amp_y_m: float | None = None
    ramp_in_s: float | None = None
    ramp_out_s: float | None = None


@dataclass(frozen=True)
class ArmPhase:
    """From ``t_s`` (s) on, the arm follows ``profile`` with its clock starting at ``t_s``."""

    t_s: float
    profile: str


@dataclass(frozen=True)
class Event:
    """At ``t_s`` (s): ``attach`` ``object`` to the gripper, or ``release`` what it holds."""

    t_s: float
    action: str
    object: str | None = None


@dataclass(frozen=True)
class Perturbation:
    """Per-trial random perturbations (each trial draws them from its own Generator)."""

    p0_sd_m: float = 0.01
    yaw0_sd_rad: float = 0.01
    arm_time_sd_s: float = 0.02
    mocap_phase: bool = True


@dataclass(frozen=True)
class Limits:
    """A trial stops (with a non-OK ExitStatus) beyond these."""

    crash_height_m: float = 0.05
    max_tilt_deg: float = 80.0
    max_rate_rad_s: float = 30.0
    flyaway_err_m: float = 3.0


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see the module docstring for every field's meaning and range)."""

    name: str
    description: str
    duration_s: float
    start_p_W: tuple[float, float, float]
    segments: tuple[SegmentSpec, ...]
    arm: tuple[ArmPhase, ...] = (ArmPhase(0.0, "hold"),)
    events: tuple[Event, ...] = ()
    yaw_rad: float = 0.0
    physics_dt_s: float = 0.001
    payload: str = "none"
    payload_start_p_W: tuple[float, float, float] | None = None
    scene: str = "default"
    metrics_window_s: tuple[float, float] | None = None
    steady_band_m: float = 0.05
    settled_from_s: float | None = None
    perturbation: Perturbation = field(default_factory=Perturbation)
    limits: Limits = field(default_factory=Limits)
    sensors: SensorConfig = field(default_factory=SensorConfig)
    faults: tuple = ()   # of pregme.scenarios.faults.Fault
    source: str = ""
    reference_start_p_W: tuple[float, float, float] | None = None  # None: start_p_W
    plant: str = "ideal"   # plant profile (pregme.scenarios.plant_effects.load_plant)

    def trajectory(self) -> Trajectory:
        """The reference of the base, starting at ``reference_start_p_W`` (default ``start_p_W``)."""
        start = self.start_p_W if self.reference_start_p_W is None else self.reference_start_p_W
        return build_trajectory(start, self.segments)

    @property
    def window(self) -> tuple[float, float]:
        """The scored phase ``[t0, t1]``, s (the whole trial when the file gives none)."""
        return self.metrics_window_s if self.metrics_window_s is not None else (0.0, self.duration_s)

    def arm_phase_at(self, t: float) -> ArmPhase:
        """The arm phase active at time ``t`` (s)."""
        current = self.arm[0]
        for ph in self.arm:
            if ph.t_s <= t:
                current = ph
        return current


# ---------------------------------------------------------------- validation helpers

def _number(where: str, val, lo: float, hi: float, *, lo_open: bool = False, integer: bool = False):
    if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
        raise ConfigError(f"{where}={val!r} must be a finite number in {'(' if lo_open else '['}{lo}, {hi}]")
    if integer and val != int(val):
        raise ConfigError(f"{where}={val!r} must be an integer")
    if (val <= lo if lo_open else val < lo) or val > hi:
        raise ConfigError(f"{where}={val!r} is outside the valid range {'(' if lo_open else '['}{lo}, {hi}]")
    return int(val) if integer else float(val)


def _vec3(where: str, val, bound: float = 100.0) -> tuple[float, float, float]:
    if not isinstance(val, list) or len(val) != 3:
        raise ConfigError(f"{where}={val!r} must be a list of 3 numbers (m, NED)")
    return tuple(_number(f"{where}[{i}]", x, -bound, bound) for i, x in enumerate(val))


def _choice(where: str, val, valid: tuple[str, ...]) -> str:
    if val not in valid:
        raise ConfigError(f"{where}={val!r} is not valid; valid: {', '.join(valid)}")
    return val


def _check_keys(where: str, table: dict, allowed: set[str], required: set[str] = frozenset()):
    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be a table, not {table!r}")
    for k in table:
        if k not in allowed:
            raise ConfigError(f"{where}.{k} is not a known key; valid: {', '.join(sorted(allowed))}")
    for k in required:
        if k not in table:
            raise ConfigError(f"{where}.{k} is missing (required)")


def _segment(where: str, tab: dict) -> SegmentSpec:
    if not isinstance(tab, dict):
        raise ConfigError(f"{where} must be a table, not {tab!r}")
    kind = _choice(f"{where}.kind", tab.get("kind"), tuple(SEGMENT_FIELDS))
    allowed = SEGMENT_FIELDS[kind] | {"kind"}
    required = allowed - {"direction", "ramp_in_s", "ramp_out_s", "ramp_s", "kind"}
    _check_keys(where, tab, allowed, required)
    kw: dict = {"kind": kind}
    for k, v in tab.items():
        w = f"{where}.{k}"
        if k == "kind":
            continue
        if k == "to":
            kw[k] = _vec3(w, v)
        elif k == "direction":
            kw[k] = _number(w, v, -1, 1, integer=True)
            if kw[k] == 0:
                raise ConfigError(f"{w}=0 is not valid; valid: 1 (north to east) or -1")
        elif k in ("duration_s", "period_s"):
            kw[k] = _number(w, v, 0.0, 3600.0, lo_open=True)
        elif k in ("ramp_s", "ramp_in_s", "ramp_out_s"):
            kw[k] = _number(w, v, 0.0, 60.0)
        elif k == "speed_mps":
            kw[k] = _number(w, v, 0.0, 10.0, lo_open=True)
        else:  # radius_m, amp_x_m, amp_y_m
            kw[k] = _number(w, v, 0.0, 20.0, lo_open=True)
    spec = SegmentSpec(**kw)
    ramps = (spec.ramp_in_s or 0.0) + (spec.ramp_out_s or 0.0)
    if spec.duration_s is not None and ramps > spec.duration_s:
        raise ConfigError(f"{where}: ramp_in_s + ramp_out_s = {ramps!r} exceeds duration_s={spec.duration_s!r}")
    return spec


def _known_profiles() -> tuple[str, ...] | None:
    """Arm profile names, when the plant's profiles module is available (else no check here)."""
    try:
        from pregme.scenarios import arm_profiles
    except ImportError:
        return None
    names = getattr(arm_profiles, "PROFILES", None)
    return tuple(names) if names is not None else None


def parse_scenario(data: dict, source: str = "<dict>") -> Scenario:
    """Validate a scenario given as a parsed TOML table; see the module docstring."""
    top = {"name", "description", "duration_s", "physics_dt_s", "payload", "payload_start_p_W",
           "scene", "start_p_W", "start_offset_m",
           "yaw_rad", "metrics_window_s", "steady_band_m", "settled_from_s", "segments", "arm", "events",
           "perturbation", "limits", "sensors", "faults", "plant"}
    _check_keys("scenario", data, top, {"name", "duration_s", "start_p_W", "segments"})
    name = data["name"]
    if not isinstance(name, str) or not name:
        raise ConfigError(f"name={name!r} must be a non-empty string")
    duration = _number("duration_s", data["duration_s"], 0.0, 3600.0, lo_open=True)
    kw: dict = dict(name=name, description=str(data.get("description", "")), duration_s=duration,
                    start_p_W=_vec3("start_p_W", data["start_p_W"]), source=source)
    if "start_offset_m" in data:
        off = data["start_offset_m"]
        if not isinstance(off, list) or len(off) != 3:
            raise ConfigError(f"start_offset_m={off!r} must be a list of 3 numbers (m, NED)")
        offset = tuple(_number(f"start_offset_m[{i}]", x, -1.0, 1.0) for i, x in enumerate(off))
        kw["reference_start_p_W"] = kw["start_p_W"]
        kw["start_p_W"] = tuple(p + d for p, d in zip(kw["start_p_W"], offset))
    if "physics_dt_s" in data:
        kw["physics_dt_s"] = _number("physics_dt_s", data["physics_dt_s"], 1e-4, 1e-3)
    if "payload" in data:
        kw["payload"] = _choice("payload", data["payload"], PAYLOADS)
    if "payload_start_p_W" in data:
        if kw.get("payload", "none") == "none":
            raise ConfigError("payload_start_p_W is given but payload is 'none'; valid: a payload of "
                              f"{', '.join(PAYLOADS[1:])}")
        kw["payload_start_p_W"] = _vec3("payload_start_p_W", data["payload_start_p_W"])
    if "scene" in data:
        kw["scene"] = _choice("scene", data["scene"], SCENES)
    if "plant" in data:
        from pregme.scenarios.plant_effects import load_plant

        plant = data["plant"]
        if not isinstance(plant, str):
            raise ConfigError(f"plant={plant!r} must be a profile name or a .toml path")
        load_plant(plant)  # validated now: an unknown profile or bad magnitude is the file's error
        kw["plant"] = plant
    if "yaw_rad" in data:
        kw["yaw_rad"] = _number("yaw_rad", data["yaw_rad"], -math.pi, math.pi)
    if "steady_band_m" in data:
        kw["steady_band_m"] = _number("steady_band_m", data["steady_band_m"], 0.0, 10.0, lo_open=True)
    if "metrics_window_s" in data:
        w = data["metrics_window_s"]
        if not isinstance(w, list) or len(w) != 2:
            raise ConfigError(f"metrics_window_s={w!r} must be [t0, t1] in s")
        t0 = _number("metrics_window_s[0]", w[0], 0.0, duration)
        t1 = _number("metrics_window_s[1]", w[1], 0.0, duration)
        if not t1 > t0:
            raise ConfigError(f"metrics_window_s={w!r} must have t1 > t0, both in [0, duration_s={duration}]")
        kw["metrics_window_s"] = (t0, t1)

    segs = data["segments"]
    if not isinstance(segs, list) or not segs:
        raise ConfigError(f"segments={segs!r} must be a non-empty array of tables")
    kw["segments"] = tuple(_segment(f"segments[{i}]", s) for i, s in enumerate(segs))

    profiles = _known_profiles()
    if "arm" in data:
        arm = data["arm"]
        if not isinstance(arm, list) or not arm:
            raise ConfigError(f"arm={arm!r} must be a non-empty array of tables with t_s and profile")
        phases = []
        for i, ph in enumerate(arm):
            w = f"arm[{i}]"
            _check_keys(w, ph, {"t_s", "profile"}, {"t_s", "profile"})
            t = _number(f"{w}.t_s", ph["t_s"], 0.0, duration)
            prof = ph["profile"]
            if not isinstance(prof, str) or (profiles is not None and prof not in profiles):
                valid = ", ".join(profiles) if profiles is not None else "a profile name"
                raise ConfigError(f"{w}.profile={prof!r} is not valid; valid: {valid}")
            if phases and t <= phases[-1].t_s:
                raise ConfigError(f"{w}.t_s={t!r} must be later than arm[{i - 1}].t_s={phases[-1].t_s!r}")
            phases.append(ArmPhase(t, prof))
        if phases[0].t_s != 0.0:
            raise ConfigError(f"arm[0].t_s={phases[0].t_s!r} must be 0 (the arm needs a profile from the start)")
        kw["arm"] = tuple(phases)

    if "events" in data:
        evs = []
        for i, ev in enumerate(data["events"]):
            w = f"events[{i}]"
            _check_keys(w, ev, {"t_s", "action", "object"}, {"t_s", "action"})
            t = _number(f"{w}.t_s", ev["t_s"], 0.0, duration)
            action = _choice(f"{w}.action", ev["action"], ACTIONS)
            obj = ev.get("object")
            if action == "attach":
                obj = _choice(f"{w}.object", obj, OBJECTS)
            elif obj is not None:
                raise ConfigError(f"{w}.object={obj!r}: release takes no object")
            if evs and t < evs[-1].t_s:
                raise ConfigError(f"{w}.t_s={t!r} must not be earlier than events[{i - 1}].t_s={evs[-1].t_s!r}")
            evs.append(Event(t, action, obj))
        kw["events"] = tuple(evs)

    if "perturbation" in data:
        tab = data["perturbation"]
        _check_keys("perturbation", tab, {"p0_sd_m", "yaw0_sd_rad", "arm_time_sd_s", "mocap_phase"})
        pk = {}
        for k, v in tab.items():
            w = f"perturbation.{k}"
            if k == "mocap_phase":
                if not isinstance(v, bool):
                    raise ConfigError(f"{w}={v!r} must be true or false")
                pk[k] = v
            else:
                pk[k] = _number(w, v, 0.0, {"p0_sd_m": 0.5, "yaw0_sd_rad": 0.5, "arm_time_sd_s": 1.0}[k])
        kw["perturbation"] = Perturbation(**pk)

    if "limits" in data:
        tab = data["limits"]
        ranges = {"crash_height_m": (0.0, 10.0), "max_tilt_deg": (1.0, 180.0),
                  "max_rate_rad_s": (1.0, 1000.0), "flyaway_err_m": (0.01, 100.0)}
        _check_keys("limits", tab, set(ranges))
        kw["limits"] = Limits(**{k: _number(f"limits.{k}", v, *ranges[k]) for k, v in tab.items()})

    if "sensors" in data:
        tab = data["sensors"]
        if not isinstance(tab, dict):
            raise ConfigError(f"sensors must be a table, not {tab!r}")
        changes = {k: (tuple(tuple(w) for w in v) if k == "mocap_outages" else v) for k, v in tab.items()}
        kw["sensors"] = SensorConfig().replace(**changes)

    if "faults" in data:
        from pregme.scenarios.faults import parse_faults

        kw["faults"] = parse_faults(data["faults"], duration)

    sc = Scenario(**kw)
    traj = sc.trajectory()
    if traj.duration_s > duration + 1e-9:
        raise ConfigError(f"segments last {traj.duration_s:.3f} s, longer than duration_s={duration!r}")
    if traj.duration_s < duration - 1e-9 and not traj.ends_at_rest():
        raise ConfigError(f"segments last {traj.duration_s:.3f} s, less than duration_s={duration!r}, and the "
                          "last one ends moving; valid: segments that fill the trial, or a last one that "
                          "ends at rest (ramp_out_s, or a hold)")
    if "settled_from_s" in data:  # checked last: it must fall inside the scored window
        w0, w1 = sc.window
        return replace(sc, settled_from_s=_number("settled_from_s", data["settled_from_s"], w0, w1))
    return sc


def _scenario_dir():
    return resources.files(__name__)


#: The paper's six experiments (the other shipped scenarios are this project's additions).
PAPER_SCENARIOS = ("setpoint", "circle", "figure8", "staff", "mixology", "cart")


def list_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package, sorted."""
    return sorted(p.name[:-5] for p in _scenario_dir().iterdir() if p.name.endswith(".toml"))


def scenario_names(names, what: str = "scenario") -> tuple[str, ...]:
    """Shipped scenario names, ``"all"`` read as the paper's six, repeats dropped, in order; raises
    ConfigError naming ``what`` for a name that is not shipped."""
    out = tuple(dict.fromkeys(n for a in names for n in (PAPER_SCENARIOS if a == "all" else (a,))))
    for n in out:
        if n not in list_scenarios():
            raise ConfigError(f"{what}={n!r} is not a scenario; valid: 'all' or {', '.join(list_scenarios())}")
    return out


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a shipped scenario by name (``"setpoint"``) or any TOML file by path.

    Raises
    ------
    ConfigError
        Unknown name, unreadable TOML, or any invalid key or value.
    """
    text_path = str(name_or_path)
    if text_path.endswith(".toml") or "/" in text_path:
        path = Path(text_path)
        if not path.is_file():
            raise ConfigError(f"scenario={text_path!r}: no such file")
        text, source = path.read_text(), str(path)
    else:
        res = _scenario_dir() / f"{text_path}.toml"
        if not res.is_file():
            raise ConfigError(f"scenario={text_path!r} is not known; valid: {', '.join(list_scenarios())}")
        text, source = res.read_text(), f"pregme.scenarios/{text_path}.toml"
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"scenario file {source}: not valid TOML ({err})") from None
    try:
        return parse_scenario(data, source)
    except ConfigError as err:
        raise ConfigError(f"{source}: {err}") from None
    except ValueError as err:  # a geometric check inside the trajectory builder
        raise ConfigError(f"{source}: {err}") from None


def scenario_summary(sc: Scenario) -> str:
    """One line describing a scenario."""
    return f"{sc.name}: {sc.description} ({sc.duration_s:g} s)"


__all__ = ["Scenario", "SegmentSpec", "ArmPhase", "Event", "Perturbation", "Limits",
           "list_scenarios", "load_scenario", "parse_scenario", "scenario_summary"]


#: Where the scenarios that grasp an object (an ``attach`` event: mixology, cart) expect the
#: vehicle's grasp point: this far below its base's centre of mass with the arm in its zero pose,
#: m (the paper vehicle's hanging arm: 0.7686 m; q940's 0.7752 m).
GRASP_HANG_M = 0.769
#: A vehicle whose grasp point hangs within this of GRASP_HANG_M flies those scenarios as written, m.
GRASP_HANG_TOLERANCE_M = 0.01


def for_grasp_hang(sc: Scenario, hang_m: float | None) -> Scenario:
    """``sc`` for a vehicle whose grasp point hangs ``hang_m`` below its base's centre of mass.

    A scenario with an ``attach`` event was written for :data:`GRASP_HANG_M`; on a vehicle whose
    grasp point hangs more than :data:`GRASP_HANG_TOLERANCE_M` from it, every height the base is
    sent to (its start, the reference's start, each segment's ``to``) moves by the difference, so
    that its grasp point meets the objects where the paper vehicle's does (the objects stay where
    the file puts them). Any other scenario, or ``hang_m`` None (no grasp point), is ``sc`` itself.
    """
    if hang_m is None or not any(e.action == "attach" for e in sc.events):
        return sc
    dz = GRASP_HANG_M - float(hang_m)  # NED: a shorter arm puts the base lower (z grows)
    if abs(dz) <= GRASP_HANG_TOLERANCE_M:
        return sc

    def down(p):
        return None if p is None else (p[0], p[1], p[2] + dz)

    segments = tuple(replace(s, to=down(s.to)) for s in sc.segments)
    return replace(sc, start_p_W=down(sc.start_p_W), reference_start_p_W=down(sc.reference_start_p_W),
                               segments=segments)

"""Faults in flight: scheduled sensor and actuator failures that any scenario can add.

A scenario lists its faults as a ``[[faults]]`` table array (or ``pregme run --fault``)::

    [[faults]]
    kind = "motor_loss"   # one of FAULT_KINDS
    t_s = 8.0             # start, s after the trial's start, in [0, duration_s]
    duration_s = 0.5      # s; "inf" (or omitted, for kinds whose default is inf): to the end
    magnitude = 0.3       # kind-specific, see below
    target = 1            # kind-specific, see below

Kinds (defaults in brackets; "--" where a field does not apply and must be left out):

==================  =================================================  =====================  ============
kind                what happens                                       magnitude              target
==================  =================================================  =====================  ============
``mocap_dropout``   no motion-capture frame is taken (the sensors'     --                     --
                    ``mocap_outages``); duration [0.5 s]
``latency_spike``   frames taken in the window arrive ``magnitude``    extra latency, s,      --
                    later (in order: later frames queue behind them);  (0, 0.9] [0.15]
                    duration [0.5 s]
``imu_noise``       extra white noise on the gyro (SD ``magnitude``)   gyro SD, rad/s,        --
                    and accelerometer (SD 10·``magnitude`` m/s²),      (0, 10] [0.3]
                    undetected (``imu_valid`` stays True); [0.5 s]
``imu_dropout``     the IMU is reported invalid (``imu_valid`` False;   --                     --
                    the samples themselves go on); duration [0.1 s]
``motor_loss``      rotor ``target`` gives (1 − ``magnitude``) of its  fraction lost, (0, 1]  rotor 1–N,
                    commanded thrust (the command is scaled before     [0.3]                  rotor order [1]
                    MuJoCo's motor lag); duration [inf]
``payload_grab``    a shaker appears at rest at the gripper and is     payload mass, kg,      --
                    grasped (an impulsive grab); instantaneous         (0, 2] [the model's]
``payload_release`` the payload held from the start is let go;         --                     --
                    instantaneous
``joint_stuck``     arm joint ``target`` stays at its angle at ``t_s``  --                     joint 0–(k−1) [1]
                    (its reference is held there, the joint PID holds
                    it); duration [inf]
==================  =================================================  =====================  ============

``payload_grab`` needs a scenario without a payload (``payload = "none"``: the plant gets a free
shaker, parked far away on the floor); ``payload_release`` one whose payload is held from the start,
or one without a payload (it then starts holding the shaker). Instantaneous kinds take no duration.

For the recovery metric a fault *ends* at ``t_s + duration_s`` (at ``t_s`` for instantaneous and
permanent ones).

N and k are the vehicle's rotor and arm-joint counts: a fault is checked here against the most
any vehicle has (8 rotors, 8 joints) and, once the plant is built, against its own
(:meth:`pregme.sim.faults.FaultInjector.install`), one line naming the valid range either way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


from pregme.errors import ConfigError

INF = math.inf
# kind -> (default duration (None: instantaneous), magnitude (lo, hi, default) or None,
#          target (lo, hi, default) or None)
FAULT_KINDS: dict[str, tuple] = {
    "mocap_dropout": (0.5, None, None),
    "latency_spike": (0.5, (0.0, 0.9, 0.15), None),
    "imu_noise": (0.5, (0.0, 10.0, 0.3), None),
    "imu_dropout": (0.1, None, None),
    "motor_loss": (INF, (0.0, 1.0, 0.3), (1, 8, 1)),      # 1..N on the vehicle flown
    "payload_grab": (None, (0.0, 2.0, None), None),
    "payload_release": (None, None, None),
    "joint_stuck": (INF, None, (0, 7, 1)),                 # 0..k-1 on the vehicle flown
}
FAULT_KEYS = ("kind", "t_s", "duration_s", "magnitude", "target")
IMU_ACCEL_PER_GYRO_SD = 10.0      # accelerometer noise SD per gyro noise SD in a burst, (m/s²)/(rad/s)
PARKED_PAYLOAD_P_W = (10.0, 10.0, -0.1)   # where a payload waits before payload_grab, NED, m


@dataclass(frozen=True)
class Fault:
    """One scheduled fault (see the module docstring for each kind's fields).

    Attributes
    ----------
    kind : str
    t_s : float
        Start, s.
    duration_s : float
        s (``inf``: to the end of the trial; 0: instantaneous).
    magnitude : float or None
    target : int or None
    """

    kind: str
    t_s: float
    duration_s: float = 0.0
    magnitude: float | None = None
    target: int | None = None

    @property
    def end_s(self) -> float:
        """When the fault is over, s: ``t_s + duration_s``, or ``t_s`` if instantaneous or permanent."""
        return self.t_s if self.duration_s in (0.0, INF) else self.t_s + self.duration_s

    def active(self, t: float) -> bool:
        """Whether the fault acts at ``t`` (s); instantaneous faults: only at the tick they happen."""
        if self.duration_s == 0.0:
            return self.t_s <= t < self.t_s + 1e-2
        return self.t_s <= t < self.t_s + self.duration_s

    def spec(self) -> str:
        """The ``--fault`` form of this fault."""
        parts = [self.kind, f"{self.t_s:g}", "" if self.duration_s == 0.0 else f"{self.duration_s:g}",
                 "" if self.magnitude is None else f"{self.magnitude:g}",
                 "" if self.target is None else str(self.target)]
        while parts and parts[-1] == "":
            parts.pop()
        return ":".join(parts)


def _num(where: str, val, lo: float, hi: float, *, lo_open: bool = True, allow_inf: bool = False) -> float:
    if isinstance(val, str) and allow_inf and val.strip().lower() in ("inf", "infinity"):
        return INF
    if isinstance(val, bool) or not isinstance(val, (int, float)) or math.isnan(val) or \
            (math.isinf(val) and not allow_inf):
        valid = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]" + (' or "inf"' if allow_inf else "")
        raise ConfigError(f"{where}={val!r} must be a number in {valid}")
    if math.isinf(val) and val > 0:
        return INF
    if (val <= lo if lo_open else val < lo) or val > hi:
        valid = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]" + (' or "inf"' if allow_inf else "")
        raise ConfigError(f"{where}={val!r} is outside the valid range {valid}")
    return float(val)


def make_fault(where: str, kind, t_s, duration_s=None, magnitude=None, target=None, *,
               trial_duration_s: float = 3600.0) -> Fault:
    """A validated :class:`Fault`; ``where`` names it in error messages (e.g. ``faults[0]``).

    Raises
    ------
    ConfigError
        Unknown kind, a value out of range, or a field the kind does not take.
    """
    if kind not in FAULT_KINDS:
        raise ConfigError(f"{where}.kind={kind!r} is not valid; valid: {', '.join(FAULT_KINDS)}")
    default_dur, mag_range, tgt_range = FAULT_KINDS[kind]
    t = _num(f"{where}.t_s", t_s, 0.0, trial_duration_s, lo_open=False)
    if default_dur is None:
        if duration_s not in (None, 0, 0.0):
            raise ConfigError(f"{where}.duration_s={duration_s!r}: {kind} is instantaneous; valid: leave it out")
        dur = 0.0
    else:
        dur = default_dur if duration_s is None else _num(f"{where}.duration_s", duration_s, 0.0, 3600.0,
                                                          allow_inf=True)
    if mag_range is None:
        if magnitude is not None:
            raise ConfigError(f"{where}.magnitude={magnitude!r}: {kind} takes no magnitude; valid: leave it out")
        mag = None
    else:
        lo, hi, default = mag_range
        mag = default if magnitude is None else _num(f"{where}.magnitude", magnitude, lo, hi)
    if tgt_range is None:
        if target is not None:
            raise ConfigError(f"{where}.target={target!r}: {kind} takes no target; valid: leave it out")
        tgt = None
    else:
        lo, hi, default = tgt_range
        if target is None:
            tgt = default
        elif isinstance(target, bool) or not isinstance(target, int) or not lo <= target <= hi:
            what = "rotor number (rotor order)" if kind == "motor_loss" else "arm joint index"
            raise ConfigError(f"{where}.target={target!r} is not valid; valid: an integer {what} in [{lo}, {hi}]")
        else:
            tgt = int(target)
    return Fault(kind, t, dur, mag, tgt)


def parse_faults(value, trial_duration_s: float, where: str = "faults") -> tuple[Fault, ...]:
    """The ``[[faults]]`` array of a scenario file, validated (see the module docstring)."""
    if not isinstance(value, list):
        raise ConfigError(f"{where}={value!r} must be an array of tables ([[faults]])")
    out = []
    for i, tab in enumerate(value):
        w = f"{where}[{i}]"
        if not isinstance(tab, dict):
            raise ConfigError(f"{w} must be a table, not {tab!r}")
        for k in tab:
            if k not in FAULT_KEYS:
                raise ConfigError(f"{w}.{k} is not a known key; valid: {', '.join(FAULT_KEYS)}")
        for k in ("kind", "t_s"):
            if k not in tab:
                raise ConfigError(f"{w}.{k} is missing (required)")
        out.append(make_fault(w, tab["kind"], tab["t_s"], tab.get("duration_s"), tab.get("magnitude"),
                              tab.get("target"), trial_duration_s=trial_duration_s))
    check_combination(out, where)
    return tuple(out)


def parse_fault_spec(text: str, trial_duration_s: float = 3600.0) -> Fault:
    """A fault from ``KIND[:t_s[:duration_s[:magnitude[:target]]]]`` (empty fields: defaults;
    ``t_s`` defaults to 5 s)."""
    where = f"--fault {text!r}"
    if not isinstance(text, str) or not text:
        raise ConfigError(f"--fault={text!r}: valid: KIND[:t_s[:duration_s[:magnitude[:target]]]], "
                          f"KIND one of {', '.join(FAULT_KINDS)}")
    parts = text.split(":")
    if len(parts) > 5:
        raise ConfigError(f"{where}: {len(parts)} fields; valid: KIND[:t_s[:duration_s[:magnitude[:target]]]]")
    parts += [""] * (5 - len(parts))
    kind, t_s, dur, mag, tgt = parts

    def number(name: str, s: str):
        if s == "":
            return None
        if name == "duration_s" and s.strip().lower() in ("inf", "infinity"):
            return INF
        try:
            return float(s)
        except ValueError:
            raise ConfigError(f"{where}.{name}={s!r} must be a number") from None

    target = None
    if tgt != "":
        try:
            target = int(tgt)
        except ValueError:
            raise ConfigError(f"{where}.target={tgt!r} must be an integer") from None
    t = number("t_s", t_s)
    return make_fault(where, kind, 5.0 if t is None else t, number("duration_s", dur), number("magnitude", mag),
                      target, trial_duration_s=trial_duration_s)


def check_combination(faults, where: str = "faults") -> None:
    """Reject combinations that cannot both happen (one payload: not grabbed and released at once)."""
    kinds = [f.kind for f in faults]
    if "payload_grab" in kinds and "payload_release" in kinds:
        raise ConfigError(f"{where}: payload_grab and payload_release together; valid: at most one payload fault")
    for k in ("payload_grab", "payload_release"):
        if kinds.count(k) > 1:
            raise ConfigError(f"{where}: {kinds.count(k)} {k} faults; valid: at most one")

"""One closed-loop trial: plant, sensors, onboard estimator, controller, reference, recording.

Timing (multi-rate, all on the physics clock of ``Plant.physics_dt``):

* physics every step; arm joint references every ``ARM_REF_PERIOD_S`` (the joint PID runs every step);
* IMU samples and the velocity estimator's prediction at ``SensorConfig.imu_rate_hz`` (default:
  at every controller tick); arrived motion-capture frames are fused at the same ticks;
* motion-capture frames are *taken* on their own clock (``mocap_rate_hz``, random phase per trial);
* ``controller.update`` at ``controller.rate_hz``; its command holds until the next update;
* recording (and the stop checks) at ``record_hz``.

Between two boundaries where something of the above is due (or a scripted event), the physics
advances in one ``Plant.step(n)`` (one MuJoCo call; motor lag and joint PID run inside MuJoCo),
which is the same as ``n`` single steps with the commands held.

Every rate must divide the physics rate (checked). The controller sees only
:class:`~pregme.controllers.base.SensorData`. Randomness: one ``numpy.random.SeedSequence(seed)``
spawns independent streams for the initial state, the timing, the mocap, the IMU and the encoders,
so the same seed gives the same trial bit for bit and changing one source leaves the others alone.

Two loops fly a trial set up here (``run_trial(..., runner=...)``): the Python loop below, the
reference, which flies any :class:`~pregme.controllers.base.Controller`; and the same loop in C++
(:mod:`pregme.sim.compiled`, ``cpp/sim/``) for the registered C++ controllers, the default where it
can fly the trial, with the same random draws and the same arithmetic: the same trial bit for bit
(a few recorded-only series to rounding; ``tests/test_sim_compiled.py``).

A trial that goes wrong stops early and returns its result with the status; it never raises for it:
``NAN`` (a non-finite command or state, or MuJoCo's bad-state warnings), ``CRASHED`` (a part
of the vehicle touched the floor, or the base is lower than ``limits.crash_height_m``), ``DIVERGED`` (tilt beyond ``max_tilt_deg``,
rate beyond ``max_rate_rad_s``, or a scripted grasp that found nothing to grasp), ``FLYAWAY`` (farther
than ``flyaway_err_m`` from the reference).
"""

from __future__ import annotations

import bisect
import enum
import importlib
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from pregme.controllers.base import Controller, Reference, SensorData
from pregme.errors import ConfigError
from pregme.metrics import compute_metrics
from pregme.scenarios import Scenario, load_scenario
from pregme.sim import compiled
from pregme.sim.estimator import VelocityEstimator
from pregme.sim.sensors import Imu, JointEncoders, Mocap, MocapFrame, imu_vibration
from pregme.scenarios.plant_effects import load_plant
from pregme.scenarios.sensors import SensorConfig

ARM_REF_PERIOD_S = 0.004   # arm joint references at 250 Hz (with rate feed-forward; the PID runs every step)
ARM_BLEND_S = 1.0          # quintic cross-fade from one arm profile to the next, s
GROUND_Z_NED = 0.0         # the floor, NED z (m)
# MuJoCo's warnings for a blown-up state; on each of them mj_step also resets the state to qpos0.
_BADQPOS, _BADQVEL, _BADQACC = (int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS,
                                                  mujoco.mjtWarning.mjWARN_BADQVEL,
                                                  mujoco.mjtWarning.mjWARN_BADQACC))

RUNNERS = ("auto", "compiled", "python")  # run_trial(runner=...)

# Series always present (NaN where a value is absent), with their row shapes: those of the shipped
# vehicles (4 rotors, 6 joints); "rotor_*" have N columns and "joint_*" k on another (_series_shapes).
_SERIES = {
    "t": (), "p": (3,), "v": (3,), "q": (4,), "omega": (3,), "p_d": (3,), "v_d": (3,), "a_d": (3,),
    "err": (3,), "rho_p": (3,), "beta_p": (3,), "rho_q": (3,), "beta_q": (3,), "q_err_v": (3,),
    "T": (), "tau": (3,), "rotor_thrust": (4,), "T_cmd": (), "tau_cmd": (3,), "rotor_cmd": (4,),
    "joint_pos": (6,), "joint_ref": (6,), "ee_vel_rel": (3,), "ee_acc_rel": (3,),
    "delta_v": (3,), "delta_w": (3,), "delta_hat_v": (3,), "delta_hat_w": (3,),
    "v_est": (3,), "p_meas": (3,), "mocap_stamp": (), "mocap_valid": (), "ctrl_status": (),
    "fault_active": (),
}
# Series of each object of the scene, only in scenes that have objects (``obj_<name>_<key>``).
_OBJECT_SERIES = {"p": (3,), "q": (4,), "held": ()}
_FLIP = np.array([1.0, -1.0, -1.0])  # frames.vec_mj_to_ned as a factor


def _series_shapes(n_rotors: int, n_joints: int) -> dict[str, tuple]:
    """:data:`_SERIES` for a vehicle of N rotors and k arm joints."""
    sized = {"rotor_thrust": (n_rotors,), "rotor_cmd": (n_rotors,), "joint_pos": (n_joints,),
             "joint_ref": (n_joints,)}
    return {k: sized.get(k, shape) for k, shape in _SERIES.items()}


# Command.log keys copied into the series of the same name.
_LOG_KEYS = ("rho_p", "beta_p", "rho_q", "beta_q", "q_err_v", "delta_hat_v", "delta_hat_w")


class ExitStatus(enum.Enum):
    """How a trial ended (see the module docstring)."""

    OK = "ok"
    CRASHED = "crashed"
    DIVERGED = "diverged"
    NAN = "nan"
    FLYAWAY = "flyaway"
    # Link faults of a trial flown by PX4 (pregme.sim.px4_sitl); run_trial never returns them.
    NO_PEER = "no_peer"              # PX4 never connected
    DISCONNECTED = "disconnected"    # PX4 closed the link
    STALLED = "stalled"              # no actuator message within the timeout
    BAD_MESSAGE = "bad_message"      # malformed, out-of-order or non-finite message
    NOT_ARMED = "not_armed"          # PX4 never armed (or disarmed in flight)
    NO_OFFBOARD = "no_offboard"      # PX4 armed but never entered offboard (or left it)
    NO_TAKEOFF = "no_takeoff"        # PX4 never lifted off and settled at the start


@dataclass
class TrialResult:
    """One trial: what happened, its time series (recorded at ``record_hz``) and its metrics.

    ``series`` holds arrays with one row per recorded sample (NED/FRD, SI; ``err = p - p_d`` of the
    true position; ``T``/``tau``/``rotor_thrust`` applied, ``*_cmd`` commanded; ``v_est`` the onboard
    velocity estimate, ``p_meas`` the newest mocap position the controller saw and ``mocap_stamp`` the
    time it was taken, ``ctrl_status`` the
    controller's ``log["status"]`` flags, ``fault_active`` how many scheduled faults act
    (:mod:`pregme.sim.faults`)). See ``_SERIES``.

    Scenes with objects (a payload, the cart) add, per object ``<name>`` ("shaker", "staff",
    "cart"; :meth:`Plant.object_poses_W <pregme.sim.plant.Plant.object_poses_W>`):
    ``obj_<name>_p`` (N, 3) its body frame's origin, NED, m; ``obj_<name>_q`` (N, 4) its attitude,
    scalar-first, body to NED (flipped as the base's, ``R_ned = C R_mj C``); ``obj_<name>_held``
    (N,) 1.0 if the gripper holds it when the sample is taken, else 0.0 (a scenario event due at
    a sample's instant acts after that sample; a fault's grab or release at the controller tick
    before it). Scenes without objects have none of these keys.
    """

    scenario: str
    controller: str
    seed: int
    status: ExitStatus
    message: str
    sim_time_s: float
    wall_time_s: float
    series: dict[str, np.ndarray]
    metrics: dict
    info: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """The summary.json content: scenario, controller, seed, status, times, metrics, run info."""
        return {"scenario": self.scenario, "controller": self.controller, "seed": int(self.seed),
                "status": self.status.name, "message": self.message,
                "sim_time_s": float(self.sim_time_s), "wall_time_s": float(self.wall_time_s),
                "metrics": self.metrics, "info": self.info}

    def one_line(self) -> str:
        m = self.metrics

        def f(key):
            v = m.get(key)
            return "n/a" if v is None else f"{v:.2f}"
        return (f"{self.scenario} / {self.controller} / seed {self.seed}: {self.status.name}"
                f"{' (' + self.message + ')' if self.message else ''}, {self.sim_time_s:.2f} s simulated in "
                f"{self.wall_time_s:.2f} s; error mean {f('mean_err_cm')} cm, sd {f('sd_err_cm')} cm, "
                f"max {f('max_err_cm')} cm, steady {f('steady_mean_err_cm')} cm")

    def save(self, out_dir) -> None:
        """Write ``series.npz`` and ``summary.json`` into ``out_dir`` (created if missing)."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(out / "series.npz", **self.series)
        (out / "summary.json").write_text(json.dumps(_jsonable(self.summary()), indent=1) + "\n")

    @classmethod
    def load(cls, out_dir) -> "TrialResult":
        out = Path(out_dir)
        s = json.loads((out / "summary.json").read_text())
        with np.load(out / "series.npz") as z:
            series = {k: z[k] for k in z.files}
        return cls(s["scenario"], s["controller"], s["seed"], ExitStatus[s["status"]], s["message"],
                   s["sim_time_s"], s["wall_time_s"], series, s["metrics"], s.get("info", {}))


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def _divisor(rate_hz: float, dt: float, what: str) -> int:
    """Physics steps per period of ``rate_hz``; the rate must divide the physics rate."""
    if not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz) and rate_hz > 0):
        raise ConfigError(f"{what}={rate_hz!r} Hz must be a positive number")
    n = round(1.0 / (rate_hz * dt))
    if n < 1 or abs(n * rate_hz * dt - 1.0) > 1e-6:
        raise ConfigError(f"{what}={rate_hz!r} Hz must divide the physics rate {1.0 / dt:g} Hz "
                          f"(valid: {1.0 / dt:g} Hz / k for an integer k >= 1)")
    return n


def make_any_controller(name: str, vehicle, options: dict | None = None) -> Controller:
    """A registered controller by name, or ``"module:factory"`` (a factory ``f(vehicle, **options)``)."""
    from pregme.controllers.registry import make_controller

    options = dict(options or {})
    if ":" in name:
        mod, func = name.split(":", 1)
        try:
            factory = getattr(importlib.import_module(mod), func)
        except (ImportError, AttributeError) as err:
            raise ConfigError(f"controller={name!r}: cannot import it ({err})") from None
        return factory(vehicle, **options)
    try:
        return make_controller(name, vehicle, **options)
    except ValueError as err:
        raise ConfigError(str(err)) from None


class ArmSchedule:
    """The arm's joint references over a trial: the scenario's profiles one after the other.

    Each profile's clock starts at its phase's ``t_s`` (plus ``time_shift_s``, a per-trial timing
    perturbation). After a switch the references cross-fade from the previous profile to the new one
    with a quintic ``b(u) = 10u³ - 15u⁴ + 6u⁵``, ``u = (t - t_s) / ARM_BLEND_S``, so that angle and
    rate references stay continuous: ``q = q_prev + b (q_new - q_prev)``,
    ``qd = qd_prev + b (qd_new - qd_prev) + b' (q_new - q_prev)``.
    """

    def __init__(self, scenario: Scenario, time_shift_s: float = 0.0, n_joints: int = 6, params: dict | None = None):
        from pregme.scenarios.arm_profiles import get_profile

        self.phases = scenario.arm
        self.starts = [ph.t_s for ph in self.phases]
        self.shift = float(time_shift_s)
        try:
            profiles = [get_profile(ph.profile) for ph in self.phases]
        except (KeyError, ValueError) as err:
            raise ConfigError(f"{scenario.source}: arm profile: {err}") from None
        self.profiles = [_for_joints(p, n_joints, scenario.source, params) for p in profiles]

    def _profile(self, i: int, t: float):
        return self.profiles[i].reference(max(t - self.starts[i] + self.shift, 0.0))

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Joint angle (rad) and rate (rad/s) references at trial time ``t`` (s)."""
        i = max(bisect.bisect_right(self.starts, t) - 1, 0)
        q, qd = self._profile(i, t)
        u = (t - self.starts[i]) / ARM_BLEND_S
        if i == 0 or u >= 1.0:
            return q, qd
        q0, qd0 = self._profile(i - 1, t)
        b = u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
        db = 30.0 * u * u * (1.0 - u) ** 2 / ARM_BLEND_S
        return q0 + b * (q - q0), qd0 + b * (qd - qd0) + db * (q - q0)


class _Still:
    """A profile that holds every one of k joints at zero (what ``hold`` means on any arm)."""

    def __init__(self, name: str, n_joints: int):
        self.name, self.q_offset, self.terms, self.ramp_s = name, (0.0,) * n_joints, (), 1.0
        self._zero = np.zeros(n_joints)

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        if not math.isfinite(t):
            raise ConfigError(f"t={t!r} s must be finite")
        return self._zero.copy(), self._zero.copy()


def _for_joints(profile, n_joints: int, source: str, params: dict | None = None):
    """``profile`` for an arm of ``n_joints``: with the vehicle table ``params``, the paper's where
    it fits the arm, else derived from its joint ranges (:func:`pregme.sim.arm_motion.profile_for_arm`);
    without it, itself when it is written for that many; a profile that moves nothing (``hold``) on
    any arm; no arm: nothing to move; else a one-line error."""
    if n_joints == 0:
        return _Still(profile.name, 0)
    if params is not None:
        from pregme.sim.arm_motion import profile_for_arm

        return profile_for_arm(profile.name, params)
    if len(profile.q_offset) == n_joints:
        return profile
    if not profile.terms and not any(profile.q_offset):
        return _Still(profile.name, n_joints)
    raise ConfigError(f"{source}: arm profile {profile.name!r} is written for {len(profile.q_offset)} joints; "
                      f"this vehicle's arm has {n_joints}; valid: a profile for {n_joints} joints, or 'hold'")


def _first_step_at(t_s: float, k: int, dt: float) -> int:
    """The first step boundary after ``k`` whose time ``j dt`` has reached ``t_s`` (within 1e-9 s),
    the same test as the loop's ``t_s <= j dt + 1e-9``."""
    j = max(k + 1, math.ceil((t_s - 1e-9) / dt) - 1)
    while t_s > j * dt + 1e-9:
        j += 1
    return j


def _tilt_cos(q: np.ndarray) -> float:
    """cos of the angle between body down and world down: ``R[2, 2]``."""
    return 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2])


def floor_and_vehicle_geoms(plant) -> tuple[set, np.ndarray]:
    """The floor's geom ids, and per geom whether it belongs to the vehicle (for :func:`stop_check`)."""
    m = plant.model
    floor = {i for i in range(m.ngeom) if m.geom(i).name == "floor"}
    base_root = int(m.body_rootid[m.body("base").id])
    return floor, np.array([int(m.body_rootid[m.geom_bodyid[i]]) == base_root for i in range(m.ngeom)])


def stop_check(plant, truth, p_ref_W, t: float, lim, floor: set, vehicle_geoms: np.ndarray,
               cos_tilt_min: float) -> tuple[ExitStatus, str]:
    """Why a trial stops at this record (see the module docstring), or ``(OK, "")``: MuJoCo's
    bad-state warnings, a non-finite state, floor contact, too low, tilt, rate, flyaway from the
    reference position ``p_ref_W``. ``floor``: the floor's geom ids; ``vehicle_geoms``: per geom,
    whether it belongs to the vehicle; ``lim``: the scenario's limits."""
    warn = plant.data.warning
    if (warn[_BADQPOS].number or warn[_BADQVEL].number or warn[_BADQACC].number):
        return ExitStatus.NAN, f"MuJoCo found a non-finite or huge state by t={t:.3f} s"
    if not math.isfinite(truth.p_W.sum() + truth.v_W.sum() + truth.q_WB.sum() + truth.omega_B.sum()):
        return ExitStatus.NAN, f"non-finite state at t={t:.3f} s"
    for g1, g2 in plant.data.contact.geom:
        if (g1 in floor and vehicle_geoms[g2]) or (g2 in floor and vehicle_geoms[g1]):
            other = plant.model.geom(int(g2 if g1 in floor else g1)).name
            return ExitStatus.CRASHED, f"vehicle part {other!r} touched the floor at t={t:.3f} s"
    height = GROUND_Z_NED - truth.p_W[2]
    if height < lim.crash_height_m:
        return ExitStatus.CRASHED, f"base {height:.3f} m above the ground at t={t:.3f} s"
    if _tilt_cos(truth.q_WB) < cos_tilt_min:
        return ExitStatus.DIVERGED, f"tilt beyond {lim.max_tilt_deg:g} deg at t={t:.3f} s"
    w = truth.omega_B
    rate = math.sqrt(float(w @ w))
    if rate > lim.max_rate_rad_s:
        return ExitStatus.DIVERGED, f"body rate {rate:.1f} rad/s at t={t:.3f} s"
    e = truth.p_W - p_ref_W
    dist = math.sqrt(float(e @ e))
    if dist > lim.flyaway_err_m:
        return ExitStatus.FLYAWAY, f"{dist:.2f} m from the reference at t={t:.3f} s"
    return ExitStatus.OK, ""


def apply_due_events(plant, events: list, t: float) -> str | None:
    """Carry out, and pop, the scripted events (attach/release) due at ``t`` (s); the failure message
    of the first that cannot be carried out, else None. Every loop that flies a scenario calls it."""
    while events and events[0].t_s <= t + 1e-9:
        ev = events.pop(0)
        try:
            plant.attach(ev.object) if ev.action == "attach" else plant.release()
        except ConfigError as err:
            return f"{ev.action} at t={ev.t_s:g} s failed: {err}"
    return None


def trial_start(sc: Scenario, cfg: SensorConfig, duration: float, rng_init: np.random.Generator,
                rng_time: np.random.Generator, *, perturb: bool):
    """The start of a trial, drawn from its first two streams: start position and heading, the arm
    profile's time offset, the mocap phase (each only when ``perturb``), and the reference, checked
    to cover ``duration``. Every loop that flies a scenario (``run_trial``, ``px4-sim``) starts here."""
    pert = sc.perturbation
    p0 = np.array(sc.start_p_W, dtype=float)
    yaw0, arm_dt0, mocap_phase = sc.yaw_rad, 0.0, 0.0
    if perturb:
        p0 = p0 + pert.p0_sd_m * rng_init.standard_normal(3)
        yaw0 = yaw0 + pert.yaw0_sd_rad * rng_init.standard_normal()
        arm_dt0 = pert.arm_time_sd_s * rng_time.standard_normal()
        if pert.mocap_phase:
            mocap_phase = rng_time.uniform(0.0, 1.0 / cfg.mocap_rate_hz)
    traj = sc.trajectory()
    if duration > traj.duration_s + 1e-9 and not traj.ends_at_rest():
        raise ConfigError(f"duration_s={duration!r} is longer than the reference of {sc.name!r} "
                          f"({traj.duration_s:g} s), which ends moving; valid: (0, {traj.duration_s:g}] s")
    return p0, yaw0, arm_dt0, mocap_phase, traj


def place_at_start(plant, sc: Scenario, p0, yaw0: float, arm_dt0: float) -> ArmSchedule:
    """Put ``plant`` at rest at the trial's start (``p0``, ``yaw0``), the arm at its profile's first
    reference (offset by ``arm_dt0``, s) and the payload where the scenario places it; return the
    arm schedule. Every loop that flies a scenario calls it after :func:`trial_start`."""
    arm_schedule = ArmSchedule(sc, arm_dt0, plant.n_joints, plant.params)
    q_arm0, _ = arm_schedule.reference(0.0)
    if sc.payload_start_p_W is not None:
        plant.reset(p_W=p0, yaw=yaw0, joint_pos=q_arm0, payload_attached=False)
        plant.place_object(sc.payload, sc.payload_start_p_W)
    else:
        plant.reset(p_W=p0, yaw=yaw0, joint_pos=q_arm0)
    plant.set_arm_reference(*arm_schedule.reference(0.0))
    return arm_schedule


def run_trial(scenario: str | Scenario, controller: str | Controller, *, seed: int,
              duration_s: float | None = None, vehicle: str = "paper",
              controller_options: dict | None = None, record_hz: float = 100.0,
              sensors: SensorConfig | None = None, perturb: bool = True, runner: str = "auto",
              plant_profile=None) -> TrialResult:
    """Fly one trial and return its result (never raises for a failed flight; see ExitStatus).

    Parameters
    ----------
    scenario : str or Scenario
        A shipped scenario's name, a TOML path, or a loaded :class:`~pregme.scenarios.Scenario`.
    controller : str or Controller
        A registered name (or ``"module:factory"``), or a controller object already built for the
        plant's vehicle.
    seed : int
        This trial's seed (>= 0): sensor noise, initial-state and timing perturbations.
    duration_s : float, optional
        Flight length, s (default the scenario's), in (0, 3600].
    vehicle : str
        Vehicle parameter table of the plant.
    controller_options : dict, optional
        Passed to the controller factory.
    record_hz : float
        Recording rate, Hz (must divide the physics rate).
    sensors : SensorConfig, optional
        Replaces the scenario's sensor settings (e.g. :meth:`SensorConfig.noiseless`).
    perturb : bool
        Apply the scenario's initial-state and timing perturbations (default True).
    runner : {"auto", "compiled", "python"}
        Which loop flies the trial (:data:`RUNNERS`): ``"python"`` the loop below, the reference,
        which flies any controller; ``"compiled"`` the same loop in C++ (:mod:`pregme.sim.compiled`,
        the C++ controllers only; a trial it cannot fly raises ConfigError with the reason);
        ``"auto"`` (default) the compiled one where it can, else the Python one. Both fly the same
        trial; ``info["runner"]`` says which one did (and ``info["runner_note"]`` why not compiled).
    plant_profile : str, Path or PlantEffects, optional
        The plant's effects (:mod:`pregme.scenarios.plant_effects`): ``"ideal"``, ``"lab"`` or a
        .toml file; default the scenario's ``plant`` (``"ideal"``). Its per-trial draws (rotor
        spread, battery) and the vibration come from the 7th and 8th children of the seed.
    """
    from pregme.sim.arm_motion import scenario_for_vehicle
    from pregme.sim.plant import Plant

    wall0 = time.perf_counter()
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"seed={seed!r} must be an integer >= 0")
    duration = sc.duration_s if duration_s is None else duration_s
    if not (isinstance(duration, (int, float)) and 0.0 < duration <= 3600.0):
        raise ConfigError(f"duration_s={duration_s!r} must be in (0, 3600] s")
    cfg = sensors if sensors is not None else sc.sensors
    faults = None
    if sc.faults:  # pregme.sim.faults: its own random stream, the 6th child of this trial's seed
        from pregme.sim.faults import FaultInjector

        faults = FaultInjector(sc.faults, np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(6)[5]))
        sc, cfg = faults.prepare(sc, cfg)

    effects = load_plant(sc.plant if plant_profile is None else plant_profile)
    plant = Plant(vehicle=vehicle, payload=None if sc.payload == "none" else sc.payload,
                  scene=sc.scene, physics_dt=sc.physics_dt_s, effects=effects)
    sc = scenario_for_vehicle(sc, plant.params)  # grasping scenarios: the base's heights for its grasp point
    rng_vib = None
    if not effects.is_ideal:  # its own streams: the ideal trial's draws stay as they were
        rng_eff, rng_vib = (np.random.default_rng(s) for s in np.random.SeedSequence(int(seed)).spawn(8)[6:8])
        plant.draw_trial(rng_eff)
    dt = plant.physics_dt
    vinfo = plant.vehicle_info
    ctrl = controller if not isinstance(controller, str) else make_any_controller(
        controller, vinfo, controller_options)
    ctrl_div = _divisor(ctrl.rate_hz, dt, "controller.rate_hz")
    imu_rate = ctrl.rate_hz if cfg.imu_rate_hz is None else cfg.imu_rate_hz
    imu_div = _divisor(imu_rate, dt, "sensors.imu_rate_hz")
    rec_div = _divisor(record_hz, dt, "record_hz")
    arm_div = max(1, round(ARM_REF_PERIOD_S / dt))
    ctrl_dt = ctrl_div * dt

    # Independent random streams (see the module docstring).
    ss = np.random.SeedSequence(int(seed))
    rng_init, rng_time, rng_mocap, rng_imu, rng_enc = (np.random.default_rng(s) for s in ss.spawn(5))
    p0, yaw0, arm_dt0, mocap_phase, traj = trial_start(sc, cfg, duration, rng_init, rng_time, perturb=perturb)
    manoeuvres = list(traj.manoeuvre_start_times())

    arm_schedule = place_at_start(plant, sc, p0, yaw0, arm_dt0)
    arm_reference = arm_schedule.reference

    mocap = Mocap(cfg, rng_mocap, phase_s=mocap_phase, link=effects)
    vibration = None
    if effects.on("vibration"):
        vibration = imu_vibration(effects, rng_vib, int(round(duration / dt)) // imu_div + 1, imu_div * dt,
                                  plant.rotor_hz())
    imu = Imu(cfg, rng_imu, imu_rate, vibration=vibration)
    enc = JointEncoders(cfg, rng_enc, plant.n_joints)
    est = VelocityEstimator(cfg.estimator_accel_noise_sd_mps2, cfg.estimator_pos_noise_sd_m,
                            cfg.mocap_latency_s if cfg.estimator_delay_s is None else cfg.estimator_delay_s,
                            vinfo.gravity_mps2)
    if faults is not None:
        faults.install(plant, mocap, imu)

    truth = plant.truth()
    # Start-up: the vehicle has been hovering at rest; it has one mocap frame and one IMU sample.
    p_meas0 = truth.p_W + cfg.mocap_pos_noise_sd_m * rng_mocap.standard_normal(3)
    mocap.latest = MocapFrame(0.0, 0.0, p_meas0)
    imu.sample(0.0, truth.q_WB, truth.omega_B, truth.specific_force_B)
    est.reset(0.0, p_meas0)
    jp, jv = enc.read(truth.joint_pos, truth.joint_vel)

    def sensor_data(t, mocap_new, jp, jv):
        latest = mocap.latest
        # Copies: a controller may keep or change what it is given without touching the sensors.
        return SensorData(t=t, p_W=latest.p_W.copy(), v_W=est.v_W.copy(), q_WB=imu.q_WB.copy(),
                          omega_B=imu.gyro.copy(), accel_B=imu.accel.copy(), joint_pos=jp, joint_vel=jv,
                          mocap_stamp=latest.stamp, mocap_new=mocap_new, mocap_valid=mocap.valid(t),
                          imu_valid=True if faults is None else faults.imu_valid(t))

    def reference(t, new):
        r = traj(t)
        return Reference(p_W=r.p_W, v_W=r.v_W, a_W=r.a_W, yaw=sc.yaw_rad, new_manoeuvre=new)

    sd = sensor_data(0.0, True, jp, jv)
    ref = reference(0.0, True)
    while manoeuvres and manoeuvres[0] <= 0.0:
        manoeuvres.pop(0)
    ctrl.reset(sd, ref)

    n_steps = int(round(duration / dt))
    n_rec = n_steps // rec_div + 1
    rec = {k: np.full((n_rec, *shape), np.nan) for k, shape in _series_shapes(plant.n_rotors, plant.n_joints).items()}
    objects_now = plant.object_poses_W  # {} without objects; else recorded with the rest
    object_names = tuple(objects_now())
    for name in object_names:
        rec |= {f"obj_{name}_{k}": np.full((n_rec, *shape), np.nan) for k, shape in _OBJECT_SERIES.items()}
    events = list(sc.events)
    status, message = ExitStatus.OK, ""
    lim = sc.limits
    floor, vehicle_geoms = floor_and_vehicle_geoms(plant)
    cos_tilt_min = math.cos(math.radians(lim.max_tilt_deg))
    warn = plant.data.warning
    warn_n = warn.number  # a view: MuJoCo's warning counters
    qpos_now, qvel_now = plant.data.qpos, plant.data.qvel
    if runner not in RUNNERS:
        raise ConfigError(f"runner={runner!r} is not valid; valid: {', '.join(RUNNERS)}")
    why_not = "" if runner == "python" else compiled.unsupported(plant, ctrl, traj)
    if runner == "compiled" and why_not:
        raise ConfigError(f"runner='compiled' cannot fly this trial: {why_not}")
    flown_by = "python" if runner == "python" or why_not else "compiled"
    compiled_info = {}
    if flown_by == "compiled":
        status_name, message, i_rec, k_done, compiled_info = compiled.fly(
            plant=plant, ctrl=ctrl, sc=sc, cfg=cfg, faults=faults, traj=traj, arm_schedule=arm_schedule, mocap=mocap, imu=imu,
            enc=enc, est=est, sd=sd, events=events, manoeuvres=manoeuvres, rec=rec, object_names=object_names,
            n_steps=n_steps, dt=dt, divisors=(arm_div, imu_div, ctrl_div, rec_div), first_step_at=_first_step_at,
            limits=lim)
        status = ExitStatus[status_name]
    else:
        cmd = None
        mocap_new = False
        i_rec = 0

        n_rotors = plant.n_rotors

        def command(t, sd, ref):
            c = ctrl.update(sd, ref, ctrl_dt)
            f = np.asarray(c.rotor_thrust_N, dtype=float)
            if f.shape != (n_rotors,):  # a controller built for another vehicle: no flight to speak of
                raise ConfigError(compiled.wrong_shape_message(ctrl, f.shape, n_rotors, t))
            if not math.isfinite(sum(f.tolist())):  # (Python's sum: cheaper on a few numbers)
                return c, f"controller returned rotor_thrust_N={f!r} at t={t:.3f} s"
            plant.set_rotor_commands(f)
            return c, ""

        def record(i, t, truth, cmd, r):
            rec["t"][i] = t
            rec["p"][i] = truth.p_W
            rec["v"][i] = truth.v_W
            rec["q"][i] = truth.q_WB
            rec["omega"][i] = truth.omega_B
            rec["p_d"][i] = r.p_W
            rec["v_d"][i] = r.v_W
            rec["a_d"][i] = r.a_W
            rec["err"][i] = truth.p_W - r.p_W
            rec["T"][i] = truth.thrust_N
            rec["tau"][i] = truth.torque_B
            rec["rotor_thrust"][i] = truth.rotor_thrust_N
            rec["joint_pos"][i] = truth.joint_pos
            rec["joint_ref"][i] = truth.joint_ref
            rec["ee_vel_rel"][i] = truth.ee_vel_rel_B
            rec["ee_acc_rel"][i] = truth.ee_acc_rel_B
            rec["delta_v"][i] = truth.delta_v_W
            rec["delta_w"][i] = truth.delta_w_B
            rec["v_est"][i] = est.v_W
            rec["p_meas"][i] = mocap.latest.p_W
            rec["mocap_stamp"][i] = mocap.latest.stamp
            rec["mocap_valid"][i] = float(mocap.valid(t))
            rec["fault_active"][i] = 0.0 if faults is None else faults.active(t)
            if object_names:
                held = plant.attached
                for name, (p_obj, q_obj) in objects_now().items():
                    rec[f"obj_{name}_p"][i] = p_obj
                    rec[f"obj_{name}_q"][i] = q_obj
                    rec[f"obj_{name}_held"][i] = float(name == held)
            if cmd is not None:
                rec["T_cmd"][i] = cmd.thrust_N
                rec["tau_cmd"][i] = cmd.torque_B
                rec["rotor_cmd"][i] = cmd.rotor_thrust_N
                for k in _LOG_KEYS:
                    v = cmd.log.get(k)
                    if v is not None:
                        rec[k][i] = v
                status_flags = cmd.log.get("status")
                if status_flags is not None:
                    rec["ctrl_status"][i] = float(status_flags)

        def check(t, truth, r) -> tuple[ExitStatus, str]:
            return stop_check(plant, truth, r.p_W, t, lim, floor, vehicle_geoms, cos_tilt_min)

        cmd, bad = command(0.0, sd, reference(0.0, False))  # reset() has started the manoeuvre
        if bad:
            status, message = ExitStatus.NAN, bad
        else:
            record(0, 0.0, truth, cmd, traj(0.0))
            i_rec = 1
        k_done = 0
        new_man = False
        k = 0
        # The next boundaries where a mocap frame is taken and where a scripted event is due.
        k_mocap = _first_step_at(mocap.next_capture_s, 0, dt)
        k_event = _first_step_at(events[0].t_s, -1, dt) if events else n_steps + 1
        while not bad and k < n_steps:
            # Work at the step boundary k before the physics goes on: arm references, scripted events.
            t_prev = k * dt
            if k % arm_div == 0:
                plant.set_arm_reference(*arm_reference(t_prev))
            if k >= k_event:
                failed = apply_due_events(plant, events, t_prev)
                if failed is not None:
                    status, message = ExitStatus.DIVERGED, failed
                    break
                k_event = _first_step_at(events[0].t_s, k, dt) if events else n_steps + 1
            # Nothing happens between here and the next boundary where something is due: advance the
            # physics there in one MuJoCo call (its commands held, as they would be step by step).
            k_next = min(n_steps, k_mocap, k_event, (k // arm_div + 1) * arm_div, (k // imu_div + 1) * imu_div,
                         (k // ctrl_div + 1) * ctrl_div, (k // rec_div + 1) * rec_div)
            plant.step(k_next - k)
            k = k_next
            t = k * dt
            k_done = k
            if k >= k_mocap and mocap.next_capture_s <= t + 1e-9:
                # Only the position is needed: read it without building the whole TruthState (the
                # same conversion as TruthState.p_W, the base body's origin at its centre of mass).
                mocap.capture(t, qpos_now[0:3] * _FLIP)
                k_mocap = _first_step_at(mocap.next_capture_s, k, dt)
            if k % imu_div == 0:
                imu.sample(t, *plant.imu_truth())
                est.predict(t, imu.accel, imu.q_WB)
                for frame in mocap.poll(t):
                    est.correct(t, frame.p_W)  # received now; the filter assumes the nominal delay
                    mocap_new = True
            if k % ctrl_div == 0:
                # a sum is non-finite if any term is (cheaper than isfinite calls): p, q, omega
                if not math.isfinite(sum(qpos_now[0:7].tolist()) + sum(qvel_now[3:6].tolist())):
                    status, message = ExitStatus.NAN, f"non-finite state at t={t:.3f} s"
                    break
                if warn_n[_BADQPOS] or warn_n[_BADQVEL] or warn_n[_BADQACC]:
                    status, message = ExitStatus.NAN, f"MuJoCo found a non-finite or huge state by t={t:.3f} s"
                    break
                while manoeuvres and manoeuvres[0] <= t + 1e-9:
                    manoeuvres.pop(0)
                    new_man = True
                if faults is not None:
                    faults.tick(t)
                jp, jv = enc.read(*plant.joint_state())
                cmd, bad = command(t, sensor_data(t, mocap_new, jp, jv), reference(t, new_man))
                mocap_new = new_man = False
                if bad:
                    status, message = ExitStatus.NAN, bad
                    break
            if k % rec_div == 0:
                truth = plant.truth()
                r = traj(t)
                status, message = check(t, truth, r)
                record(i_rec, t, truth, cmd, r)
                i_rec += 1
                if status is not ExitStatus.OK:
                    break

    series = {k: v[:i_rec] for k, v in rec.items()}
    t_end = k_done * dt
    w0, w1 = sc.window
    window = (w0, min(w1, t_end))
    metrics = compute_metrics(series, window=window, steady_band_m=sc.steady_band_m,
                              settled_from_s=sc.settled_from_s)
    # Where the manipulated objects ended up (did the task happen: shaker placed, cart pulled?).
    objects = ([sc.payload] if sc.payload != "none" else []) + (["cart"] if sc.scene == "cart" else [])
    final_objects = {}
    for obj in objects:
        try:
            final_objects[obj] = plant.object_grasp_point_W(obj).tolist()
        except (ConfigError, ValueError):
            pass
    info = {"vehicle": vehicle, "object_grasp_point_final_W": final_objects, "physics_dt_s": dt, "controller_rate_hz": float(ctrl.rate_hz),
            "record_hz": float(record_hz), "duration_s": float(duration), "steps": int(k_done),
            "mocap_frames": compiled_info.get("mocap_frames", mocap.frames_taken),
            "mocap_dropped": compiled_info.get("mocap_dropped", mocap.frames_dropped),
            "initial_p_W": p0.tolist(), "initial_yaw_rad": float(yaw0), "arm_time_shift_s": float(arm_dt0),
            "mocap_phase_s": float(mocap_phase), "scenario_source": sc.source,
            "faults": [] if faults is None else faults.describe(), "runner": flown_by}
    if not effects.is_ideal:
        info["plant"] = effects.name
    if why_not and runner == "auto":
        info["runner_note"] = why_not
    return TrialResult(sc.name, getattr(ctrl, "name", type(ctrl).__name__), int(seed), status, message,
                       t_end, time.perf_counter() - wall0, series, metrics, info)

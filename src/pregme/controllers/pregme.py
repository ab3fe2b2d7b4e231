"""PreGME and its ablations behind the :class:`~pregme.controllers.base.Controller` protocol.

The adapter runs the attitude loop (attitude ESO, attitude law, allocation) on every call, at
``rate_hz`` (default 250 Hz), and the position loop (position ESO, position law, desired attitude)
on each new motion-capture sample (``SensorData.mocap_new``, 100 Hz). By default every controller
here feeds both ESOs the allocated, saturated rotor thrusts passed through the vehicle's motor lag
(``motor_model=True``; ``False`` is the paper's literal reading, the commanded input), limits the
position law's thrust vector (tilt ``tilt_max_rad``, thrust shares) and chooses the preset rate c at
each manoeuvre so that the preset fits the actuators (``feasible_preset=True``; ``False``: the
paper's fixed c). The options are documented in :class:`~pregme.control.PreGMEConfig`.

Controllers
-----------
``pregme``       the paper's preset (:data:`pregme.control.PRESETS` ``["paper"]``).
``pregme-checked`` the ``tuned`` preset, re-derived to pass the extended checker (``["tuned"]``); not the paper's.
``baseline-2``   paper preset, ESO compensation off (Δ̂ ≡ 0 in the laws).
``baseline-3``   paper preset, preset trajectory off (β ≡ 0), no thrust-vector limit (see its factory).
``gme-linear``   paper preset with fixed-gain linear ESOs ``g(e) = e/w``: the gain the variable
                 one reaches for large errors, i.e. bandwidth ``α/(εw)`` (0.4 rad/s position,
                 8 rad/s attitude with the paper's α, ε), ``1 + d/(2w) = 6`` times the variable
                 gain's small-error bandwidth.

One-switch ablations (:data:`ABLATION_SWITCHES`, issue 12: what each part buys): PreGME with one
part taken away and every other value kept, ``pregme~<suffix>``: ``linear-gain`` (the observers'
gain fixed, = ``gme-linear``), ``no-preset`` (β ≡ 0, = ``baseline-3``), ``no-eso`` (Δ̂ ≡ 0, =
``baseline-2``), ``no-envelope`` (ρ does not bound the preset rate c; ``envelope_shaping`` in
:class:`~pregme.control.PreGMEConfig` says exactly what that is).

Options (keyword arguments of every factory): ``rate_hz`` (attitude loop, Hz), ``preset``
(``"paper"`` or ``"tuned"``), ``config`` (a :class:`~pregme.control.PreGMEConfig`, overrides
``preset``) and any :class:`~pregme.control.PreGMEConfig` field (e.g. ``eso_compensation=False``,
``position={"eps": 0.2}``).

Parameter spaces (for ``pregme tune --controller``; :mod:`pregme.controllers.space`)
-----------------------------------------------------------------------------------
:data:`PREGME_SPACE` (``pregme``, ``baseline-2``, ``baseline-3``): the position loop's observer
(α_v, ε_v), sliding-mode gains (K_p, Λ_p, one value on every axis), envelope and preset rate
(ρ0, ρ∞, l, c), the attitude loop's observer (α_ω, ε_ω) and gains (K_q, Λ_q: roll and pitch tied,
yaw apart, as the paper's diag(12, 12, 10)), and the gain function's d (how much the variable gain
rises over its small-error value; d → 0 is the linear gain), and the ω_d filter's time constant
(with the 50 ms motor lag it bounds the attitude loop's margins: the extended checker's gate needs it). Defaults: the paper preset. The
attitude envelope (ρ0 = 0.4, ρ∞ = 0.06, l = 1, c = 5) and w stay the paper's: w only rescales
what α/ε already span. :data:`GME_LINEAR_SPACE` (``gme-linear``): the same without d, which the
linear gain does not have.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pregme.control.config import PreGMEConfig, _scalar, get_preset
from pregme.control.core import PreGMEController
from pregme.controllers.base import Command, Reference, SensorData
from pregme.vehicle import VehicleInfo
from pregme.controllers.space import Parameter, ParameterSpace


#: One-switch ablations of PreGME: label suffix -> (the part taken away, its switch as factory options).
ABLATION_SWITCHES: dict[str, tuple[str, dict]] = {
    "linear-gain": ("variable observer gain (fixed linear gain instead)", {"observer_gain": "linear"}),
    "no-preset": ("preset error trajectory (β ≡ 0)", {"preset_trajectory": False}),
    "no-eso": ("ESO compensation (Δ̂ ≡ 0 in the laws)", {"eso_compensation": False}),
    "no-envelope": ("envelope shaping (ρ does not bound the preset rate c)", {"envelope_shaping": False}),
}
#: The registered controller that is the same switch on the paper preset, where there is one.
ABLATION_REGISTERED = {"linear-gain": "gme-linear", "no-preset": "baseline-3", "no-eso": "baseline-2"}


class PreGMEAdapter:
    """A PreGME controller (any preset or ablation) as a :class:`Controller`.

    Parameters
    ----------
    vehicle : VehicleInfo
    config : PreGMEConfig
    name : str
        Registry name, for results.
    rate_hz : float
        Attitude-loop rate, Hz (> 0); the simulator calls :meth:`update` at this rate.
    """

    def __init__(self, vehicle: VehicleInfo, config: PreGMEConfig, *, name: str, rate_hz: float = 250.0):
        self.name = name
        self.rate_hz = _scalar("rate_hz", rate_hz, low=0.0)
        self.config = config
        self._ctrl = PreGMEController(vehicle, config)
        n = vehicle.n_rotors
        self._hover = np.full(n, vehicle.mass_total_kg * vehicle.gravity_mps2 / n)

    @staticmethod
    def _state(s: SensorData, r: Reference):
        return (s.p_W, s.v_W, s.q_WB, s.omega_B, r.p_W, r.v_W, r.a_W, r.yaw)

    def reset(self, sensors: SensorData, ref: Reference) -> None:
        # In flight an initial error beyond ρ0 is flagged (status ``envelope_too_small``), not fatal.
        self._ctrl.reset(*self._state(sensors, ref), strict=False)

    def update(self, sensors: SensorData, ref: Reference, dt: float) -> Command:
        args = self._state(sensors, ref)
        if ref.new_manoeuvre:
            try:
                self._ctrl.restart_manoeuvre(*args, strict=False)
            except ValueError:
                pass  # non-finite input: the update below flags it and holds the command
        position_tick = bool(sensors.mocap_new and sensors.mocap_valid)
        # The core freezes the position loop on a stale/invalid sample, the attitude loop on bad IMU data.
        out = self._ctrl.update(*args, dt=dt, position_tick=position_tick, check=False,
                                position_valid=bool(sensors.mocap_valid),
                                position_age=sensors.mocap_age(),
                                attitude_valid=bool(sensors.imu_valid))
        log = self._ctrl.log_values()
        log["status"] = out.status
        return Command(rotor_thrust_N=out.rotor_thrust, thrust_N=out.thrust, torque_B=out.torque, log=log)


def _make(vehicle: VehicleInfo, name: str, defaults: dict, options: dict) -> PreGMEAdapter:
    options = dict(options)
    rate_hz = options.pop("rate_hz", 250.0)
    config = options.pop("config", None)
    preset = options.pop("preset", "paper")
    base = config if config is not None else get_preset(preset)
    cfg = base.replace(**{**defaults, **options}) if (defaults or options) else base.validated()
    return PreGMEAdapter(vehicle, cfg, name=name, rate_hz=rate_hz)


def make_pregme(vehicle: VehicleInfo, **options) -> PreGMEAdapter:
    """PreGME with the paper's parameters (``preset="paper"``)."""
    return _make(vehicle, "pregme", {}, options)


def make_pregme_checked(vehicle: VehicleInfo, **options) -> PreGMEAdapter:
    """PreGME with the ``tuned`` preset (certified by the extended checker on both vehicles). Not the paper's."""
    options.setdefault("preset", "tuned")
    return _make(vehicle, "pregme-checked", {}, options)


def make_baseline_2(vehicle: VehicleInfo, **options) -> PreGMEAdapter:
    """Baseline II: no ESO compensation (Δ̂ ≡ 0 in both laws)."""
    return _make(vehicle, "baseline-2", {"eso_compensation": False}, options)


def make_baseline_3(vehicle: VehicleInfo, **options) -> PreGMEAdapter:
    """Baseline III: no preset error trajectory (β ≡ 0); everything else as ``pregme``.

    Measured with the saturation-aware defaults: β ≡ 0 asks for the whole step at once
    (K Λ ξ̃ = 7.2 m/s² per axis for the 0.8 m step), which meets the 45° tilt cap; in the shortened
    setpoint test (``tests/test_baselines_closed_loop.py``, seed 1) it diverges at t = 1.88 s (with a
    75° cap, or none, it flies), and it fails every setpoint trial of Table I either way. It keeps the
    cap so that it differs from ``pregme`` by its one switch, as the paper's ablation does."""
    return _make(vehicle, "baseline-3", {"preset_trajectory": False}, options)


def make_gme_linear(vehicle: VehicleInfo, **options) -> PreGMEAdapter:
    """Fixed-gain linear ESOs ``g(e) = e/w`` (the variable gain's large-error slope)."""
    return _make(vehicle, "gme-linear", {"observer_gain": "linear"}, options)


def _pregme_parameters() -> tuple[Parameter, ...]:
    paper = get_preset("paper")
    pos, att = paper.position, paper.attitude
    xyz, xy, z = (0, 1, 2), (0, 1), (2,)
    return (
        Parameter("position.alpha", "1/s", 0.02, 20.0, "log", pos.alpha[0], (("position.alpha", xyz),),
                  "position ESO gain α_v"),
        Parameter("position.eps", "1", 0.01, 0.95, "log", pos.eps[0], (("position.eps", xyz),),
                  "position ESO ε_v (smaller: faster)"),
        Parameter("position.K", "1/s", 0.5, 20.0, "log", pos.K[0], (("position.K", xyz),), "position gain K_p"),
        Parameter("position.Lambda", "1/s", 0.5, 20.0, "log", pos.Lambda[0], (("position.Lambda", xyz),),
                  "position sliding-surface gain Λ_p"),
        Parameter("position.rho0", "m", 1.0, 6.0, "log", pos.rho0[0], (("position.rho0", xyz),),
                  "position envelope at a manoeuvre's start ρ0 (>= the setpoint step's 0.8 m per axis)"),
        Parameter("position.rho_inf", "m", 0.01, 0.3, "log", pos.rho_inf[0], (("position.rho_inf", xyz),),
                  "final position envelope ρ∞"),
        Parameter("position.l", "1/s", 0.2, 5.0, "log", pos.l[0], (("position.l", xyz),), "envelope decay rate l"),
        Parameter("position.c", "1/s", 0.5, 30.0, "log", pos.c[0], (("position.c", xyz),),
                  "preset-trajectory rate c"),
        Parameter("attitude.alpha", "1/s", 0.05, 20.0, "log", att.alpha[0], (("attitude.alpha", xyz),),
                  "attitude ESO gain α_ω"),
        Parameter("attitude.eps", "1", 0.0005, 0.95, "log", att.eps[0], (("attitude.eps", xyz),),
                  "attitude ESO ε_ω (smaller: faster)"),
        Parameter("attitude.K_xy", "1/s", 2.0, 60.0, "log", att.K[0], (("attitude.K", xy),),
                  "attitude gain K_q, roll and pitch"),
        Parameter("attitude.K_z", "1/s", 1.0, 60.0, "log", att.K[2], (("attitude.K", z),), "attitude gain K_q, yaw"),
        Parameter("attitude.Lambda_xy", "1/s", 2.0, 60.0, "log", att.Lambda[0], (("attitude.Lambda", xy),),
                  "attitude sliding-surface gain Λ_q, roll and pitch"),
        Parameter("attitude.Lambda_z", "1/s", 1.0, 60.0, "log", att.Lambda[2], (("attitude.Lambda", z),),
                  "attitude sliding-surface gain Λ_q, yaw"),
        Parameter("d", "1", 0.1, 50.0, "log", paper.d, (("d", None),),
                  "gain-function d: large- to small-error gain ratio 1 + d/(2w)"),
        Parameter("omega_d_filter_s", "s", 0.005, 0.5, "log", paper.omega_d_filter_s, (("omega_d_filter_s", None),),
                  "time constant of the filter on R_d's derivative (ω_d); it sets the attitude loop's gain-down margin"),
    )


PREGME_SPACE = ParameterSpace(
    "pregme", _pregme_parameters(), fixed={"preset": "paper"},
    note="attitude envelope and w fixed at the paper's; every other value from the paper preset")
GME_LINEAR_SPACE = ParameterSpace(
    "gme-linear", tuple(p for p in PREGME_SPACE.params if p.name != "d"), fixed={"preset": "paper"},
    note="as pregme's without d (the linear gain has none)")
BASELINE_2_SPACE = dataclasses.replace(PREGME_SPACE, controller="baseline-2",
                                       note="as pregme's (the observer runs, its estimate is not used)")
BASELINE_3_SPACE = dataclasses.replace(PREGME_SPACE, controller="baseline-3",
                                       note="as pregme's (c is unused without the preset trajectory)")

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
``pregme-tuned`` faster observers that pass the parameter checker (``["tuned"]``); not the paper's.
``baseline-2``   paper preset, ESO compensation off (Δ̂ ≡ 0 in the laws).
``baseline-3``   paper preset, preset trajectory off (β ≡ 0), no thrust-vector limit (see its factory).
``gme-linear``   paper preset with fixed-gain linear ESOs ``g(e) = e/w``: the gain the variable
                 one reaches for large errors, i.e. bandwidth ``α/(εw)`` (0.4 rad/s position,
                 8 rad/s attitude with the paper's α, ε), ``1 + d/(2w) = 6`` times the variable
                 gain's small-error bandwidth.

Options (keyword arguments of every factory): ``rate_hz`` (attitude loop, Hz), ``preset``
(``"paper"`` or ``"tuned"``), ``config`` (a :class:`~pregme.control.PreGMEConfig`, overrides
``preset``) and any :class:`~pregme.control.PreGMEConfig` field (e.g. ``eso_compensation=False``,
``position={"eps": 0.2}``).
"""

from __future__ import annotations

import numpy as np

from pregme.control.config import PreGMEConfig, _scalar, get_preset
from pregme.control.core import PreGMEController
from pregme.controllers.base import Command, Reference, SensorData, VehicleInfo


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
        self._hover = np.full(4, vehicle.mass_total_kg * vehicle.gravity_mps2 / 4.0)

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


def make_pregme_tuned(vehicle: VehicleInfo, **options) -> PreGMEAdapter:
    """PreGME with the ``tuned`` preset (faster observers; passes the checker). Not the paper's."""
    options.setdefault("preset", "tuned")
    return _make(vehicle, "pregme-tuned", {}, options)


def make_baseline_2(vehicle: VehicleInfo, **options) -> PreGMEAdapter:
    """Baseline II: no ESO compensation (Δ̂ ≡ 0 in both laws)."""
    return _make(vehicle, "baseline-2", {"eso_compensation": False}, options)


def make_baseline_3(vehicle: VehicleInfo, **options) -> PreGMEAdapter:
    """Baseline III: no preset error trajectory (β ≡ 0).

    It flies without the position law's thrust-vector limit (``saturation_limits=False``): with
    β ≡ 0 its whole step demand (K Λ ξ̃ = 7.2 m/s² per axis for the 0.8 m step) meets the 45° cap,
    and in the shortened setpoint test (``tests/test_baselines_closed_loop.py``, seed 1) it then
    diverged at t = 1.88 s (with a 75° cap, or none, it flies). Its observers' input is the
    lagged one like every PreGME-family controller's."""
    return _make(vehicle, "baseline-3", {"preset_trajectory": False, "saturation_limits": False}, options)


def make_gme_linear(vehicle: VehicleInfo, **options) -> PreGMEAdapter:
    """Fixed-gain linear ESOs ``g(e) = e/w`` (the variable gain's large-error slope)."""
    return _make(vehicle, "gme-linear", {"observer_gain": "linear"}, options)

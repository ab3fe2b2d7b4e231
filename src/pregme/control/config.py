"""Configuration of the PreGME controller: units, valid ranges, validation and presets.

Every gain is per axis (x, y, z of the world for the position loop; x, y, z of the body for the
attitude loop). Position errors are in m, attitude errors are the vector part of the error
quaternion (dimensionless, ``sin(angle/2)`` times the axis).

Presets
-------
``paper``
    Exactly the paper's parameters (DESIGN.md, "Paper parameters"). Read in SI units, its
    observers are slow: small-error bandwidth ``α/(ε(w + d/2))`` of 0.067 rad/s (position) and
    1.33 rad/s (attitude).
``tuned``
    Not the paper's; certified by the extended checker on the paper vehicle and on q940
    (``pregme check-params --preset tuned --vehicle paper|q940 --scenario all``, exit 0: Theorems
    1-2, the margins of every loop and axis at both loop layouts, the feasibility of the setpoint
    step and of the six scenarios with their coupling). The paper's envelopes, preset rate c and
    gain-function shape (w, d) are kept; gains, observers and the ω_d filter are re-derived:

    ======================  ==========================  ===========================
    parameter               tuned                       paper
    ======================  ==========================  ===========================
    position K, Λ           2.9, 2.5                    3, 3
    position α, ε           1, 0.11                     0.1, 0.5
    attitude K              (27, 27, 20)                (12, 12, 10)
    attitude Λ              2.6                         (14, 14, 10)
    attitude α, ε           1, 0.001                    1, 0.25
    omega_d_filter_s        0.07 s                      0.02 s (the default)
    preset_accel_share      0.4                         0.5 (the default)
    ======================  ==========================  ===========================

    Small-error observer bandwidths ``α/(ε(w + d/2))``: 3.0 rad/s (position), 333 rad/s
    (attitude; 2000 rad/s for large errors: at 250 Hz the implicit update makes it a one-tick
    estimate of what the rotors' torque did not explain, much as INDI's). How it was found
    (``python benchmarks/tuned_preset_search.py``, the linear model):

    * **the structure**: with z tracking β, the sliding law places each loop's poles at −Λ and −K,
      so a loop is as fast as its smaller gain. The **50 ms motor lag** (paper vehicle) caps the
      attitude rate gain Λ_q + K_q (the paper's 26 had 3.2° of phase margin); the position loop must
      stay well below the attitude loop, and its gain-up margin caps Λ_p + K_p;
    * **Theorems 1-2** bound the gains from below: (a) ``Λ_i λmin(K) > δ_f/ρ∞`` (> 4 position,
      > 33 attitude at the checker's default bounds), (c) with the restarted ρ0_q = 0.4 about
      ``Λ_q K_q > 58``; λmin(K) couples the axes, so yaw's K_q stays at 20;
    * **the coupling decides** between the points that pass: the objective is the worst envelope use
      the six scenarios' coupling (the paper preset's nominal flights, both vehicles) causes in the
      linear loop. The previous derivation (the peak after a step of disturbance: K_p 2.7, Λ_p 1.5,
      K_q 14.5, Λ_q 4, ε_v 0.1, ε_ω 0.0025, filter 0.2 s) rejected slow pushes and missed the
      shaker's 0.8 Hz: its position loop amplified it twice over and it left ρ_p in mixology
      (0.71 % of the samples on the paper vehicle, 9.6 % on q940) and on q940's cart (14.5 %);
      the checker now refuses it there (``tests/issue11_configs.py`` keeps it). Its use 1.50
      falls to 0.94 here: a stiffer position loop (Λ_p K_p 7.25 against 4.05) on an attitude loop
      whose fast observer cancels the arm's torque before the slow pole Λ_q = 2.6 matters;
    * **yaw's K_q** is 20, not 27: with 27 the setpoint step's restart asks one rotor for −0.8 N on
      the paper vehicle;
    * **the preset's share of the thrust headroom** is 0.4, not 0.5: the observer now cancels the
      arm's roll torque (up to 6.8 N·m in the setpoint scenario on the paper vehicle), and at 0.5
      the step's thrust drop and that torque asked one rotor for −0.75 N (the core picks c = 2.2/s;
      at 0.4 it picks 1.6/s and the lowest rotor keeps 3.3 N).

    Margins on the paper vehicle, 100 Hz position loop: position x/y +6.7 dB / 51° / > 50 ms, z
    +30.8 dB / 59°; attitude roll/pitch +26.9 / −6.5 dB / 32.3° / 19 ms, yaw +27.4 / −17.5 dB /
    38.6° / 27 ms. Flown (MuJoCo, six scenarios × seeds 0-19 × both vehicles, 240 trials): none
    failed, no sample outside either envelope; the largest envelope use 0.86 (cart).
    Model error it tolerates, told the nominal paper vehicle (``python
    benchmarks/checker_model_error.py [--simulator]``): the checker predicts stability for a plant
    motor lag up to 1.9x (95 ms) and a base inertia of 0.045-2.11x; the rigid body flies the step
    with lags of 0-80 ms (not 100), inertia 0.25-2x (not 4x) and a CoM 10 cm off; the MuJoCo
    setpoint scenario (seeds 0-1) flies at motor lags of 0.3-2.5x (1.29 cm steady; 3x: 8.2 cm,
    70 % outside ρ_p), base inertia 0.3-4x and a CoM 10 cm off, all without leaving an envelope.

    Before issue 11: the paper's gains with faster observers (α_v = 1, ε_v = 0.05, α_ω = 1,
    ε_ω = 0.03, chosen by a MuJoCo grid, ``benchmarks/core_tuned_grid.py``); with the motor model it
    had 3.2° of roll/pitch phase margin (``tests/issue11_configs.py`` keeps it for the tests).

Both presets fly with the saturation-aware defaults (issue 11): the ESOs' input through the motor
lag (``motor_model``), the position law's tilt and thrust limits (``saturation_limits``,
``tilt_max_rad``, ``thrust_*_share``), the preset rate c chosen per manoeuvre (``feasible_preset``,
``preset_*``) and the attitude envelope restarted with each manoeuvre
(``restart_attitude_envelope``). These are not the paper's parameters but how its law meets the
actuator limits; each can be switched back to the literal reading.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pregme.errors import ConfigError

Vec3 = tuple[float, float, float]


def _is_number(x) -> bool:
    return isinstance(x, (numbers.Real, np.number)) and not isinstance(x, (bool, np.bool_))


def _vec3(name: str, value, *, low: float | None = None, high: float | None = None,
          low_inclusive: bool = False, high_inclusive: bool = False) -> Vec3:
    """A 3-vector from a scalar or three numbers, range-checked; raises ConfigError naming ``name``."""
    # TOML booleans and strings are not numbers, even where float() would accept them.
    if not all(_is_number(v) for v in np.asarray(value, dtype=object).ravel()):
        raise ConfigError(f"{name}={value!r}: expected a number or 3 numbers")
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    if arr.shape != (3,):
        raise ConfigError(f"{name}={value!r}: expected a number or 3 numbers")
    for v in arr:
        ok = math.isfinite(v)
        if ok and low is not None:
            ok = v >= low if low_inclusive else v > low
        if ok and high is not None:
            ok = v <= high if high_inclusive else v < high
        if not ok:
            lo = "-inf" if low is None else f"{low:g}"
            hi = "inf" if high is None else f"{high:g}"
            rng = ("[" if low_inclusive else "(") + f"{lo}, {hi}" + ("]" if high_inclusive else ")")
            raise ConfigError(f"{name}={value!r}: every entry must be finite and in {rng}")
    return tuple(float(v) for v in arr)  # type: ignore[return-value]


def _scalar(name: str, value, *, low: float | None = None, high: float | None = None,
            low_inclusive: bool = False, high_inclusive: bool = False) -> float:
    if not _is_number(value):
        raise ConfigError(f"{name}={value!r}: expected a number")
    v = float(value)
    _vec3(name, v, low=low, high=high, low_inclusive=low_inclusive, high_inclusive=high_inclusive)
    return v


@dataclass(frozen=True)
class LoopConfig:
    """Gains and envelope of one loop (position or attitude). All per axis.

    Attributes
    ----------
    rho0 : (3,) float
        Initial envelope half-width ρ0 > ρ∞ (m for position, 1 for attitude).
    rho_inf : (3,) float
        Final envelope half-width ρ∞ > 0.
    l : (3,) float
        Envelope decay rate l > 0, 1/s.
    c : (3,) float
        Preset-trajectory rate c > 0, 1/s.
    alpha : (3,) float
        ESO gain α > 0, 1/s.
    eps : (3,) float
        ESO tuning ε ∈ (0, 1).
    K, Lambda : (3,) float
        Diagonals of the sliding-mode gains K > 0 and Λ > 0, 1/s.
    """

    rho0: Vec3
    rho_inf: Vec3
    l: Vec3
    c: Vec3
    alpha: Vec3
    eps: Vec3
    K: Vec3
    Lambda: Vec3

    def validated(self, loop: str) -> "LoopConfig":
        """A copy with every field as a 3-tuple; raises ConfigError naming ``loop.field``."""
        v = {
            "rho_inf": _vec3(f"{loop}.rho_inf", self.rho_inf, low=0.0),
            "l": _vec3(f"{loop}.l", self.l, low=0.0),
            "c": _vec3(f"{loop}.c", self.c, low=0.0),
            "alpha": _vec3(f"{loop}.alpha", self.alpha, low=0.0),
            "eps": _vec3(f"{loop}.eps", self.eps, low=0.0, high=1.0),
            "K": _vec3(f"{loop}.K", self.K, low=0.0),
            "Lambda": _vec3(f"{loop}.Lambda", self.Lambda, low=0.0),
        }
        rho0 = _vec3(f"{loop}.rho0", self.rho0, low=0.0)
        for r0, ri in zip(rho0, v["rho_inf"]):
            if not r0 > ri:
                raise ConfigError(f"{loop}.rho0={self.rho0!r}: must exceed {loop}.rho_inf={v['rho_inf']!r} "
                                  "on every axis")
        return LoopConfig(rho0=rho0, **v)


@dataclass(frozen=True)
class PreGMEConfig:
    """The full controller configuration (vehicle numbers come from ``VehicleInfo``).

    Attributes
    ----------
    name : str
        Preset name, for logs.
    position, attitude : LoopConfig
    w, d : float
        Gain-function shape, ``w > 0``, ``d >= 0`` (dimensionless).
    observer_gain : {"variable", "linear"}
        ``variable``: the paper's g(e); ``linear``: ``g(e) = e/w``, the variable gain's
        large-error slope (the ``gme-linear`` peer).
    eso_compensation : bool
        False: Δ̂ ≡ 0 in the laws (Baseline II).
    preset_trajectory : bool
        False: β ≡ 0 (Baseline III).
    envelope_shaping : bool
        True (default, the paper): the envelope ρ(t) bounds the preset rate c. False (the ablation
        row ``pregme~no-envelope``): it does not. PreGME's laws never read ρ: they act on
        z = ξ̃ − β with the same gains either way (the paper has no barrier function or
        ρ-normalised error transformation, only the preset trajectory β); ρ enters the control
        only where ``feasible_preset`` chooses c, as the Lemma's lower bound
        ``c >= |b|/(ρ0 − |ξ̃(0)| − μρ∞)`` and the bound on the attitude step a restart causes
        (``κ_q ρ0_q``). Off, c comes from the tilt, thrust and motor-lag bounds alone
        (``cpp/include/pregme/limits.hpp``). With ``feasible_preset=False`` or
        ``preset_trajectory=False`` the switch changes nothing (ρ then only scores violations).
    restart_attitude_on_manoeuvre : bool
        Restart the attitude envelope and β_q at a new manoeuvre (default: only at reset).
    q0_min : float
        Guard on q̃0 in Q⁻¹, (0, 1).
    omega_d_filter_s : float
        Time constant of the low-pass on the differentiated R_d history, s, >= 0.
    omega_d_max, omega_d_dot_max : float
        Clamps on ω_d (rad/s) and ω_d' (rad/s²), > 0.
    omega_d_feedforward : bool
        False: ω_d = ω_d' = 0.
    motor_model : bool
        True (default, DESIGN.md "The observers' input is what the rotors produce"): the ESOs'
        input is the allocated, saturated rotor thrusts passed through the vehicle's first-order
        motor lag (``VehicleInfo.motor_time_constant_s``), the thrust the rotors produce. False: the
        paper's literal reading, the commanded (allocated) thrust and torque without lag; then the
        observers attribute the lag's effect to the coupling, and on a plant with a 50 ms lag the
        ``tuned`` attitude loop oscillates (``cpp/tests/controller_test.cpp``,
        ``WithTheMotorModelTheAttitudeObserverSeesTheCouplingNotTheLag``). An ablation row
        (``pregme~commanded-input``, :mod:`pregme.experiments.reproduce`). Measured cost in the
        MuJoCo scenarios (paper vehicle, seeds 0-9): the commanded-input observer partly absorbs the
        50 ms lag and rejects the shaking better: with True, mixology's attitude error touches
        ρ∞_q = 0.06 in 0.05 % (tuned) / 2.0 % (paper) of the samples, 0.0 % with False (seed 3 / 0
        rechecked), and the setpoint's mean error over 10-20 s is 0.70 cm (tuned) against 0.66.
    saturation_limits : bool
        True (default): the position law's thrust vector goes through the tilt and thrust limits
        below before R_d is built (``cpp/include/pregme/limits.hpp``); False: no limit (the landed
        behaviour before issue 11; the allocation still clips the rotors).
    tilt_max_rad : float
        Tilt limit of the thrust vector, rad, in (0, π/2] (default π/4 = 45°, as a multicopter's
        MPC_TILTMAX_AIR). The horizontal part is cut first; the vertical part is kept.
    thrust_max_share, thrust_min_share : float
        The position law's collective thrust stays in ``[thrust_min_share, thrust_max_share] · 4
        f_max`` (dimensionless shares of the vehicle's total rotor thrust; ``0 <= min < max <= 1``;
        defaults 0.05 and 0.9): below 1 every rotor keeps room for roll/pitch torque.
    feasible_preset : bool
        True (default, beyond the paper): at each manoeuvre (re)start the preset rate c is chosen
        (per axis, the configured c is its upper bound) so that the preset's peak acceleration
        fits the tilt and thrust limits, the motor lag, and the restarted attitude envelope, while
        the Lemma's lower bound on c holds (the rule and its derivation: ``limits.hpp``). False: the
        paper's fixed c (ablation row ``pregme~fixed-c``).
    preset_accel_share : float
        κ, the share of the thrust/tilt headroom the preset's feed-forward may use, (0, 1]
        (default 0.5: the other half is left to the feedback and the observer).
    preset_attitude_share : float
        κ_q: the attitude error step that a restart causes stays below κ_q ρ0_q, (0, 1) (default 0.5).
    preset_lag_rate : float
        Upper bound on c·τ_m (dimensionless, > 0, default 0.25): with a 50 ms motor lag c <= 5/s.
    preset_envelope_margin : float
        μ: the Lemma's ε = μ ρ∞_p in the lower bound on c, (0, 1) (default 0.5).
    restart_attitude_envelope : bool
        True (default): at each manoeuvre the attitude envelope ρ_q restarts at ρ0_q while β_q goes
        on smoothly, so the attitude step of a position step is judged against ρ0_q (sized by
        ``preset_attitude_share``). ``restart_attitude_on_manoeuvre`` (full restart of β_q too)
        takes precedence.
    max_position_age_s : float
        A position measurement older than this (s since it was taken, > 0) is stale: the position
        loop freezes and holds (``controller.hpp``, status ``position_stale``).
    """

    name: str
    position: LoopConfig
    attitude: LoopConfig
    w: float = 0.5
    d: float = 5.0
    observer_gain: str = "variable"
    eso_compensation: bool = True
    preset_trajectory: bool = True
    envelope_shaping: bool = True
    restart_attitude_on_manoeuvre: bool = False
    q0_min: float = 0.1
    omega_d_filter_s: float = 0.02
    omega_d_max: float = 10.0
    omega_d_dot_max: float = 100.0
    omega_d_feedforward: bool = True
    motor_model: bool = True
    max_position_age_s: float = 0.1
    saturation_limits: bool = True
    tilt_max_rad: float = math.pi / 4
    thrust_max_share: float = 0.9
    thrust_min_share: float = 0.05
    feasible_preset: bool = True
    preset_accel_share: float = 0.5
    preset_attitude_share: float = 0.5
    preset_lag_rate: float = 0.25
    preset_envelope_margin: float = 0.5
    restart_attitude_envelope: bool = True
    extra: dict = field(default_factory=dict, compare=False, repr=False)

    def validated(self) -> "PreGMEConfig":
        """A copy with normalised fields; raises ConfigError on the first invalid one."""
        if self.observer_gain not in ("variable", "linear"):
            raise ConfigError(f"observer_gain={self.observer_gain!r}: valid: 'variable', 'linear'")
        for flag in ("eso_compensation", "preset_trajectory", "envelope_shaping",
                     "restart_attitude_on_manoeuvre", "omega_d_feedforward", "motor_model",
                     "saturation_limits", "feasible_preset", "restart_attitude_envelope"):
            value = getattr(self, flag)
            if not isinstance(value, (bool, np.bool_)):
                raise ConfigError(f"{flag}={value!r}: valid: true or false")
        return dataclasses.replace(
            self,
            position=self.position.validated("position"),
            attitude=self.attitude.validated("attitude"),
            w=_scalar("w", self.w, low=0.0),
            d=_scalar("d", self.d, low=0.0, low_inclusive=True),
            q0_min=_scalar("q0_min", self.q0_min, low=0.0, high=1.0),
            omega_d_filter_s=_scalar("omega_d_filter_s", self.omega_d_filter_s, low=0.0, low_inclusive=True),
            omega_d_max=_scalar("omega_d_max", self.omega_d_max, low=0.0),
            omega_d_dot_max=_scalar("omega_d_dot_max", self.omega_d_dot_max, low=0.0),
            max_position_age_s=_scalar("max_position_age_s", self.max_position_age_s, low=0.0, high=10.0),
            tilt_max_rad=_scalar("tilt_max_rad", self.tilt_max_rad, low=0.0, high=math.pi / 2, high_inclusive=True),
            thrust_max_share=_scalar("thrust_max_share", self.thrust_max_share, low=0.0, high=1.0,
                                     high_inclusive=True),
            thrust_min_share=_scalar("thrust_min_share", self.thrust_min_share, low=0.0, low_inclusive=True,
                                     high=_scalar("thrust_max_share", self.thrust_max_share, low=0.0, high=1.0,
                                                  high_inclusive=True)),
            preset_accel_share=_scalar("preset_accel_share", self.preset_accel_share, low=0.0, high=1.0,
                                       high_inclusive=True),
            preset_attitude_share=_scalar("preset_attitude_share", self.preset_attitude_share, low=0.0, high=1.0),
            preset_lag_rate=_scalar("preset_lag_rate", self.preset_lag_rate, low=0.0, high=1e3),
            preset_envelope_margin=_scalar("preset_envelope_margin", self.preset_envelope_margin, low=0.0, high=1.0),
        )

    def replace(self, **changes) -> "PreGMEConfig":
        """A validated copy with ``changes``; ``position``/``attitude`` may be dicts of loop fields."""
        for loop in ("position", "attitude"):
            if isinstance(changes.get(loop), dict):
                changes[loop] = dataclasses.replace(getattr(self, loop), **changes[loop])
        try:
            return dataclasses.replace(self, **changes).validated()
        except TypeError as err:
            raise ConfigError(f"unknown configuration field: {err}") from None


def _paper() -> PreGMEConfig:
    return PreGMEConfig(
        name="paper",
        position=LoopConfig(rho0=(3.0,) * 3, rho_inf=(0.05,) * 3, l=(1.0,) * 3, c=(5.0,) * 3,
                            alpha=(0.1,) * 3, eps=(0.5,) * 3, K=(3.0,) * 3, Lambda=(3.0,) * 3),
        attitude=LoopConfig(rho0=(0.4,) * 3, rho_inf=(0.06,) * 3, l=(1.0,) * 3, c=(5.0,) * 3,
                            alpha=(1.0,) * 3, eps=(0.25,) * 3, K=(12.0, 12.0, 10.0),
                            Lambda=(14.0, 14.0, 10.0)),
        w=0.5, d=5.0,
    ).validated()


def _tuned() -> PreGMEConfig:
    paper = _paper()
    return paper.replace(
        name="tuned",
        position={"alpha": (1.0,) * 3, "eps": (0.11,) * 3, "K": (2.9,) * 3, "Lambda": (2.5,) * 3},
        attitude={"alpha": (1.0,) * 3, "eps": (0.001,) * 3, "K": (27.0, 27.0, 20.0), "Lambda": (2.6,) * 3},
        omega_d_filter_s=0.07, preset_accel_share=0.4,
    )


PRESETS: dict[str, PreGMEConfig] = {"paper": _paper(), "tuned": _tuned()}


def get_preset(name: str) -> PreGMEConfig:
    """The named preset; raises ConfigError listing the valid names."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ConfigError(f"preset={name!r}: valid: {', '.join(sorted(PRESETS))}") from None


def load_config(path: str | Path, base: str = "paper") -> PreGMEConfig:
    """A configuration from a TOML file: top-level keys override ``base``'s scalars, tables
    ``[position]`` and ``[attitude]`` override loop fields. ``preset = "tuned"`` picks the base.

    Raises
    ------
    ConfigError
        Unreadable file, unknown key, or an out-of-range value (the message names it).
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as err:
        raise ConfigError(f"config={str(path)!r}: {err}") from None
    cfg = get_preset(str(data.pop("preset", base)))
    loop_fields = {f.name for f in dataclasses.fields(LoopConfig)}
    top_fields = {f.name for f in dataclasses.fields(PreGMEConfig)} - {"extra"}
    changes: dict = {"name": data.pop("name", f"{cfg.name}+{path.stem}")}
    for key, value in data.items():
        if key in ("position", "attitude"):
            if not isinstance(value, dict) or not set(value) <= loop_fields:
                bad = set(value) - loop_fields if isinstance(value, dict) else value
                raise ConfigError(f"config {key}: unknown field(s) {sorted(bad)!r}; valid: {sorted(loop_fields)}")
            changes[key] = value
        elif key in top_fields:
            changes[key] = value
        else:
            raise ConfigError(f"config key {key!r} is not known; valid: {sorted(top_fields | {'preset'})}")
    return cfg.replace(**changes)

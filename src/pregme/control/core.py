"""Thin numpy wrappers over the C++ core ``pregme._core``: validation in, arrays out.

Conventions: world NED, body FRD, quaternions Hamilton scalar-first ``(w, x, y, z)``, SI units.
The equations are stated once, in the C++ headers (``cpp/include/pregme/*.hpp``) and DESIGN.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pregme import _core
from pregme.control.config import PreGMEConfig, _scalar, _vec3, get_preset
from pregme.vehicle import VehicleInfo
from pregme.errors import ConfigError

STATUS_FLAGS: dict[str, int] = {
    "invalid_input": _core.STATUS_INVALID_INPUT,
    "invalid_params": _core.STATUS_INVALID_PARAMS,
    "not_reset": _core.STATUS_NOT_RESET,
    "thrust_saturated": _core.STATUS_THRUST_SATURATED,
    "torque_saturated": _core.STATUS_TORQUE_SATURATED,
    "q0_guard": _core.STATUS_Q0_GUARD,
    "zero_thrust_vector": _core.STATUS_ZERO_THRUST_VECTOR,
    "heading_singular": _core.STATUS_HEADING_SINGULAR,
    "envelope_too_small": _core.STATUS_ENVELOPE_TOO_SMALL,
    "omega_d_clamped": _core.STATUS_OMEGA_D_CLAMPED,
    "position_stale": _core.STATUS_POSITION_STALE,
    "attitude_stale": _core.STATUS_ATTITUDE_STALE,
    "tilt_limited": _core.STATUS_TILT_LIMITED,
    "thrust_limited": _core.STATUS_THRUST_LIMITED,
    "preset_infeasible": _core.STATUS_PRESET_INFEASIBLE,
}


def status_names(flags: int) -> list[str]:
    """Names of the bits set in a status word."""
    return [name for name, bit in STATUS_FLAGS.items() if flags & bit]


def _finite(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        arr = np.broadcast_to(arr, shape) if arr.ndim == 0 else arr
    if arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}={arr.tolist()!r}: every entry must be finite (no NaN or inf)")
    return np.array(arr, dtype=float)


class VariableGainESO:
    """Three scalar variable-gain ESOs for ``x' = Δ + u`` (x measured), one per axis.

    Parameters
    ----------
    alpha : float or (3,)
        α > 0, 1/s.
    eps : float or (3,)
        ε ∈ (0, 1).
    w, d : float
        Gain-function shape, w > 0, d >= 0.
    gain : {"variable", "linear"}
        ``g(e) = e/(w + (d/2) sech e)`` or ``g(e) = e/w``.

    Notes
    -----
    Backward-Euler discretisation (unconditionally stable, see ``eso.hpp``); ``h(0) = x(0)``.
    """

    def __init__(self, alpha=1.0, eps=0.5, w: float = 0.5, d: float = 5.0, gain: str = "variable"):
        p = _core.EsoParams()
        p.alpha = np.array(_vec3("alpha", alpha, low=0.0))
        p.eps = np.array(_vec3("eps", eps, low=0.0, high=1.0))
        p.w = _scalar("w", w, low=0.0)
        p.d = _scalar("d", d, low=0.0, low_inclusive=True)
        p.gain = _gain(gain)
        self._eso = _core.VariableGainEso(p)
        self._reset = False

    def reset(self, x) -> None:
        """Start from the first measurement ``x`` (3,): h = x, Δ̂ = 0."""
        self._eso.reset(_finite("x", x, (3,)))
        self._reset = True

    def update(self, x, u, dt: float) -> np.ndarray:
        """One step with the new measurement ``x`` (3,) and the input ``u`` (3,) applied over the
        last ``dt`` > 0 seconds. Returns Δ̂ (3,), units of x per second."""
        if not self._reset:
            raise RuntimeError("VariableGainESO.update() before reset()")
        dt = _scalar("dt", dt, low=0.0)
        self._eso.update(_finite("x", x, (3,)), _finite("u", u, (3,)), dt)
        return self.estimate

    @property
    def estimate(self) -> np.ndarray:
        """Δ̂ (3,)."""
        return np.array(self._eso.estimate)

    @property
    def aux_state(self) -> np.ndarray:
        """h (3,)."""
        return np.array(self._eso.aux_state)

    def small_error_bandwidth(self) -> np.ndarray:
        """α g'(0)/ε per axis (3,), rad/s."""
        return np.array(self._eso.small_error_bandwidth())


def _gain(name: str):
    if name == "variable":
        return _core.ObserverGain.VARIABLE
    if name == "linear":
        return _core.ObserverGain.LINEAR
    raise ConfigError(f"gain={name!r}: valid: 'variable', 'linear'")


def _envelope_params(rho0, rho_inf, l, c) -> "_core.EnvelopeParams":
    p = _core.EnvelopeParams()
    p.rho_inf = np.array(_vec3("rho_inf", rho_inf, low=0.0))
    p.rho0 = np.array(_vec3("rho0", rho0, low=0.0))
    if not np.all(p.rho0 > p.rho_inf):
        raise ConfigError(f"rho0={rho0!r}: must exceed rho_inf={rho_inf!r} on every axis")
    p.l = np.array(_vec3("l", l, low=0.0))
    p.c = np.array(_vec3("c", c, low=0.0))
    return p


class PerformanceEnvelope:
    """``ρ(t) = (ρ0 − ρ∞) e^{−lt} + ρ∞`` per axis; t in s since the manoeuvre's start."""

    def __init__(self, rho0, rho_inf, l, c=5.0):
        self._env = _core.PerformanceEnvelope(_envelope_params(rho0, rho_inf, l, c))

    def rho(self, t: float) -> np.ndarray:
        """ρ(t) (3,)."""
        return np.array(self._env.rho(float(t)))


class PresetTrajectory:
    """Preset error trajectory β(t) with analytic β', β'' (``envelope.hpp``)."""

    def __init__(self, rho0, rho_inf, l, c):
        self._params = _envelope_params(rho0, rho_inf, l, c)
        self._pre = _core.PresetTrajectory(self._params)

    def restart(self, xi0, xi0_dot, *, check_envelope: bool = True) -> None:
        """Start a manoeuvre from the error ξ̃(0) (3,) and its rate ξ̃'(0) (3,).

        Raises
        ------
        ValueError
            Non-finite input, or (``check_envelope``) some ``|ξ̃_i(0)| >= ρ0_i``.
        """
        xi0 = _finite("xi0", xi0, (3,))
        xi0_dot = _finite("xi0_dot", xi0_dot, (3,))
        if check_envelope and np.any(np.abs(xi0) >= np.asarray(self._params.rho0)):
            raise ValueError(f"rho0={np.asarray(self._params.rho0).tolist()!r} must exceed "
                             f"|xi0|={np.abs(xi0).tolist()!r} on every axis")
        self._pre.restart(xi0, xi0_dot)

    @property
    def b(self) -> np.ndarray:
        """``b = l ξ̃(0) + ξ̃'(0)`` (3,)."""
        return np.array(self._pre.b)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(β, β', β'') at ``t`` s since restart, each (3,)."""
        b, bd, bdd = self._pre.sample(float(t))
        return np.array(b), np.array(bd), np.array(bdd)


def core_params(config: PreGMEConfig, vehicle: VehicleInfo) -> "_core.ControllerParams":
    """The C++ parameter struct for ``config`` on ``vehicle`` (validated)."""
    cfg = config.validated()
    p = _core.ControllerParams()
    p.mass = _scalar("vehicle.mass_total_kg", vehicle.mass_total_kg, low=0.0)
    inertia = np.asarray(vehicle.inertia_base_B, dtype=float)
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)) or not np.allclose(inertia, inertia.T) \
            or np.any(np.linalg.eigvalsh(0.5 * (inertia + inertia.T)) <= 0):
        raise ConfigError(f"vehicle.inertia_base_B={inertia.tolist()!r}: must be a symmetric positive "
                          "definite 3x3 matrix")
    p.inertia = inertia
    p.gravity = _scalar("vehicle.gravity_mps2", vehicle.gravity_mps2, low=0.0)
    rg = _core.RotorGeometry()
    pos = np.asarray(vehicle.rotor_pos_B, dtype=float)
    if pos.ndim != 2 or pos.shape[0] not in (4, 6, 8) or pos.shape[1] != 3 or not np.all(np.isfinite(pos)):
        raise ConfigError(f"vehicle.rotor_pos_B: expected finite (N, 3) with N = 4, 6 or 8, got shape {pos.shape}")
    if np.asarray(vehicle.rotor_spin).shape != (pos.shape[0],):
        raise ConfigError(f"vehicle.rotor_spin: expected ({pos.shape[0]},), got shape {np.asarray(vehicle.rotor_spin).shape}")
    rg.pos_B = pos
    rg.spin = np.asarray(vehicle.rotor_spin, dtype=float)
    rg.yaw_moment_coeff = _scalar("vehicle.yaw_moment_coeff_m", vehicle.yaw_moment_coeff_m, low=0.0)
    rg.thrust_min = _scalar("vehicle.thrust_min_N", vehicle.thrust_min_N, low=0.0, low_inclusive=True)
    rg.thrust_max = _scalar("vehicle.thrust_max_N", vehicle.thrust_max_N, low=vehicle.thrust_min_N)
    p.rotors = rg
    for loop_name in ("position", "attitude"):
        lc = getattr(cfg, loop_name)
        lp = _core.LoopParams()
        lp.envelope = _envelope_params(lc.rho0, lc.rho_inf, lc.l, lc.c)
        lp.alpha = np.array(lc.alpha)
        lp.eps = np.array(lc.eps)
        lp.K = np.array(lc.K)
        lp.Lambda = np.array(lc.Lambda)
        setattr(p, loop_name, lp)
    p.w, p.d = cfg.w, cfg.d
    p.gain = _gain(cfg.observer_gain)
    p.eso_compensation = bool(cfg.eso_compensation)
    p.preset_trajectory = bool(cfg.preset_trajectory)
    p.envelope_shaping = bool(cfg.envelope_shaping)
    p.restart_attitude_on_manoeuvre = bool(cfg.restart_attitude_on_manoeuvre)
    p.q0_min = cfg.q0_min
    p.omega_d_filter_s = cfg.omega_d_filter_s
    p.omega_d_max = cfg.omega_d_max
    p.omega_d_dot_max = cfg.omega_d_dot_max
    p.omega_d_feedforward = bool(cfg.omega_d_feedforward)
    # The vehicle's lag always informs the feasible preset rate; the ESOs see it only with motor_model.
    p.motor_time_constant = _scalar("vehicle.motor_time_constant_s", vehicle.motor_time_constant_s, low=0.0,
                                    low_inclusive=True)
    p.eso_motor_model = bool(cfg.motor_model)
    p.saturation_limits = bool(cfg.saturation_limits)
    p.tilt_max = cfg.tilt_max_rad
    p.thrust_max_share = cfg.thrust_max_share
    p.thrust_min_share = cfg.thrust_min_share
    p.feasible_preset = bool(cfg.feasible_preset)
    p.preset_accel_share = cfg.preset_accel_share
    p.preset_attitude_share = cfg.preset_attitude_share
    p.preset_lag_rate = cfg.preset_lag_rate
    p.preset_envelope_margin = cfg.preset_envelope_margin
    p.restart_attitude_envelope = bool(cfg.restart_attitude_envelope)
    p.min_thrust = 1e-3 * p.mass * p.gravity
    p.max_position_age = cfg.max_position_age_s
    if not p.valid():
        raise ConfigError("controller parameters rejected by the core (check the vehicle numbers)")
    return p


@dataclass(frozen=True)
class ControlOutput:
    """One tick's command.

    Attributes
    ----------
    rotor_thrust : (N,) ndarray
        Per-rotor thrust, N, in the vehicle's rotor order, inside the vehicle's limits.
    thrust : float
        Achieved collective thrust, N.
    torque : (3,) ndarray
        Achieved body torque, FRD, N·m.
    status : int
        Status bits (see :data:`STATUS_FLAGS`, :func:`status_names`).
    """

    rotor_thrust: np.ndarray
    thrust: float
    torque: np.ndarray
    status: int


class PreGMEController:
    """The PreGME controller (both ESOs, both laws, allocation) for one vehicle.

    Parameters
    ----------
    vehicle : VehicleInfo
        Nominal vehicle numbers (mass, base inertia, rotor geometry and limits).
    config : PreGMEConfig or str
        A configuration or a preset name (``"paper"``, ``"tuned"``).
    """

    def __init__(self, vehicle: VehicleInfo, config: PreGMEConfig | str = "paper"):
        self.config = get_preset(config) if isinstance(config, str) else config.validated()
        self.vehicle = vehicle
        self._core = _core.PreGMEController(core_params(self.config, vehicle))
        if self._core.allocation_problem:  # the allocation refused the rotors
            raise ConfigError(f"vehicle rotors (N = {vehicle.n_rotors}): {self._core.allocation_problem}")

    @staticmethod
    def _args(p_W, v_W, q_WB, omega_B, p_d, v_d, a_d, yaw, check: bool):
        if not check:
            return (np.asarray(p_W, float), np.asarray(v_W, float), np.asarray(q_WB, float),
                    np.asarray(omega_B, float), np.asarray(p_d, float), np.asarray(v_d, float),
                    np.asarray(a_d, float), float(yaw))
        q = _finite("q_WB", q_WB, (4,))
        if not np.linalg.norm(q) > 1e-6:
            raise ValueError(f"q_WB={q.tolist()!r}: must be a non-zero quaternion")
        yaw = float(yaw)
        if not math.isfinite(yaw):
            raise ValueError(f"yaw={yaw!r}: must be finite")
        return (_finite("p_W", p_W, (3,)), _finite("v_W", v_W, (3,)), q, _finite("omega_B", omega_B, (3,)),
                _finite("p_d", p_d, (3,)), _finite("v_d", v_d, (3,)), _finite("a_d", a_d, (3,)), yaw)

    def reset(self, p_W, v_W, q_WB, omega_B, p_d, v_d=np.zeros(3), a_d=np.zeros(3), yaw: float = 0.0, *,
              strict: bool = True) -> int:
        """Start from the first measurement (shapes (3,), q_WB (4,); m, m/s, rad/s, rad).

        Returns the status bits. Raises ValueError on non-finite input, and, with ``strict``, when
        some initial error reaches its envelope (``|p̃_i(0)| >= ρ0_i`` or ``|q̃_v,i(0)| >= ρ0_i``):
        the envelope cannot hold then. ``strict=False`` only sets ``envelope_too_small``."""
        args = self._args(p_W, v_W, q_WB, omega_B, p_d, v_d, a_d, yaw, True)
        if not self._core.reset(*args):
            raise ValueError(f"reset rejected: {status_names(self._core.status_flags)}")
        flags = int(self._core.status_flags)
        if strict and flags & STATUS_FLAGS["envelope_too_small"]:
            self._raise_envelope(args)
        return flags

    def restart_manoeuvre(self, p_W, v_W, q_WB, omega_B, p_d, v_d=np.zeros(3), a_d=np.zeros(3),
                          yaw: float = 0.0, *, strict: bool = True) -> None:
        """A new manoeuvre starts now: restart the position envelope and β_p from the current
        error (and the attitude ones if ``restart_attitude_on_manoeuvre``). ``strict`` as in reset()."""
        args = self._args(p_W, v_W, q_WB, omega_B, p_d, v_d, a_d, yaw, True)
        before = int(self._core.status_flags) & STATUS_FLAGS["envelope_too_small"]
        self._core.restart_manoeuvre(*args)
        if strict and not before and self._core.status_flags & STATUS_FLAGS["envelope_too_small"]:
            self._raise_envelope(args)

    def _raise_envelope(self, args) -> None:
        err = np.abs(args[0] - args[4])
        rho0 = np.array(self.config.position.rho0)
        if np.any(err >= rho0):
            raise ValueError(f"position.rho0={rho0.tolist()!r} must exceed the initial error "
                             f"|p - p_d|={err.tolist()!r} on every axis")
        qv = np.abs(self.diagnostics()["q_err"][1:])
        raise ValueError(f"attitude.rho0={list(self.config.attitude.rho0)!r} must exceed the initial "
                         f"attitude error |q_err_v|={qv.tolist()!r} on every axis")

    def update(self, p_W, v_W, q_WB, omega_B, p_d, v_d=np.zeros(3), a_d=np.zeros(3), yaw: float = 0.0,
               *, dt: float, position_tick: bool = True, check: bool = True, position_valid: bool = True,
               position_age: float = 0.0, attitude_valid: bool = True) -> ControlOutput:
        """One attitude tick ``dt`` s after the previous one; ``position_tick`` also runs the
        position loop. With ``check`` (default) non-finite input raises ValueError; without it the
        core skips the update, flags ``invalid_input`` and returns the previous command.

        ``position_valid``, ``position_age`` (s since the position sample was taken) and
        ``attitude_valid`` say which measurements are usable: a stale position (invalid, or older
        than ``config.max_position_age_s``) freezes the position loop and holds its output
        (status ``position_stale``); an invalid attitude holds the command (``attitude_stale``).
        Measurements marked stale are not checked (a dropped sensor may deliver NaN)."""
        stale_p, stale_q = not position_valid, not attitude_valid
        if check and (stale_p or stale_q):
            zero3, unit_q = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
            # The core ignores stale parts; give the checker finite stand-ins for them.
            p_W, v_W = (zero3, zero3) if stale_p else (p_W, v_W)
            q_WB, omega_B = (unit_q, zero3) if stale_q else (q_WB, omega_B)
        args = self._args(p_W, v_W, q_WB, omega_B, p_d, v_d, a_d, yaw, check)
        if check:
            dt = _scalar("dt", dt, low=0.0)
        f, T, tau, flags = self._core.update(*args, float(dt), bool(position_tick), bool(position_valid),
                                             float(position_age), bool(attitude_valid))
        return ControlOutput(np.array(f), float(T), np.array(tau), int(flags))

    def diagnostics(self) -> dict:
        """Internals of the last update (rho_p, beta_p, z_p, s_p, rho_q, beta_q, z_q, s_q,
        delta_hat_v, delta_hat_w, T_vec, R_d, q_err, omega_d, omega_d_dot, thrust_cmd, torque_cmd, ...)."""
        return {k: (np.array(v) if not isinstance(v, float) else v) for k, v in self._core.diagnostics().items()}

    LOG_KEYS = ("rho_p", "beta_p", "delta_hat_v", "delta_hat_w", "rho_q", "beta_q", "q_err_v")

    def log_values(self) -> dict:
        """The flight log's internals of the last update (:attr:`LOG_KEYS`, each (3,)); cheaper
        than :meth:`diagnostics`."""
        return dict(zip(self.LOG_KEYS, self._core.log_values()))

    @property
    def status(self) -> int:
        """Status bits of the last update."""
        return int(self._core.status_flags)

    @property
    def q0_guard_count(self) -> int:
        return int(self._core.q0_guard_count)


def desired_attitude(T_vec, yaw: float, *, min_thrust: float = 1e-6) -> np.ndarray:
    """R_d (3, 3) from the force vector ``T_vec`` (3,), N, world NED, and the yaw ψ_d (rad).

    Columns ``[b1 b2 b3]``, ``b3 = T_vec/‖T_vec‖`` (hover at ψ_d = 0 gives the identity).

    Raises
    ------
    ValueError
        Non-finite input, ``‖T_vec‖ < min_thrust`` (a zero thrust vector has no direction), or a
        thrust axis along the heading ``[cos ψ_d, sin ψ_d, 0]`` (no unique R_d).
    """
    T_vec = _finite("T_vec", T_vec, (3,))
    yaw = float(yaw)
    if not math.isfinite(yaw):
        raise ValueError(f"yaw={yaw!r}: must be finite")
    norm = float(np.linalg.norm(T_vec))
    if norm < min_thrust:
        raise ValueError(f"T_vec={T_vec.tolist()!r}: a zero thrust vector (norm {norm:.3g} N < {min_thrust:g} N) "
                         "has no direction")
    R_d, _, _, singular = _core.desired_attitude(T_vec, yaw, np.eye(3), min_thrust)
    if singular:
        raise ValueError(f"T_vec={T_vec.tolist()!r} is along the heading of yaw={yaw!r}: R_d is not unique")
    return np.array(R_d)

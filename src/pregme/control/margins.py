"""Linearised, discrete-time stability margins of the PreGME core on a rigid vehicle.

What Theorems 1-2 leave out (continuous time, no lag, no delay) is what this module models, per
loop and axis, exactly as the core (``cpp/include/pregme/controller.hpp``) computes it:

* the **sample rates**: the attitude loop every ``1/attitude_hz``; the position loop on the ticks
  where a new position sample arrives (``position_hz``; 250/100 Hz gives intervals of 8 and 12 ms,
  a periodic schedule), R_d, T, ω_d and ω_d' held in between;
* the **ESOs**, linearised about e = 0: backward Euler with gain ``L = α g'(0)/ε``
  (``g'(0) = 1/(w + d/2)``, or ``1/w`` for the linear gain),
  ``e_k = (x_k − h_{k−1} − dt u)/(1 + dt L)``, ``Δ̂_k = L e_k``, ``h_k = x_k − e_k``; the
  position ESO at the position ticks with the mean of its input over the interval;
* **which input the ESOs see**: the previous command as allocated (``motor_model=False``) or
  passed through the controller's first-order motor model (``motor_model=True``, exact mean over
  the interval, time constant ``controller_motor_tau_s``, the vehicle's unless told otherwise);
* **ω_d, ω_d'** by filtered numerical differentiation of R_d at the position ticks
  (``omega_d_filter_s``; raw difference over the actual interval, first-order low-pass, the same
  for ω_d' from the filtered ω_d), into the attitude law as ω̃ = ω − ω_d and f ≈ −½ω_d';
* the **plant**: a rigid body at hover, the commanded angular acceleration (torque/I) and
  thrust/m reaching it through a first-order lag (``motor_tau_s``, exact zero-order-hold
  discretisation), tilt θ giving horizontal acceleration g θ;
* an optional **sensor delay** (``delay_s``, on every measurement: position, velocity, attitude,
  rate), at the model's base step ``h = 1/(attitude_hz · substeps)``.

Small-angle linearisation about hover (yaw 0): q̃_v ≈ (θ − θ_d)/2 per axis, ω̃ ≈ ω − ω_d, and the
attitude law τ = 2IQ⁻¹(...) becomes, per axis, the angular acceleration command
``a_c = ω_d' − Δ̂_ω − (Λ_q + K_q)(ω − ω_d) − Λ_q K_q (θ − θ_d)``; the position law's
``T_vec = m(g n + w)`` gives ``w = Δ̂_v + (Λ_p + K_p) v + Λ_p K_p p`` (deviations from the
reference; β, p_d'' are exogenous and do not change stability), a desired tilt ``θ_d = w/g`` on
the two horizontal axes (pitch for x, roll for y; signs are absorbed: the plant answers with
v' = −g θ) and the thrust perturbation ``δT/m = w_z`` on z. Inertia cancels (the law multiplies
by the same I the plant divides by); off-diagonal inertia, gyroscopic terms and saturation are
second order or nonlinear and are left out (saturation is the feasibility check's job,
:mod:`pregme.control.feasibility`). Four independent models result: horizontal x (position x +
pitch), horizontal y (position y + roll), vertical z, and yaw.

Margins are taken at two loop-break points, each with the other loops closed:
``attitude`` at the actuator (the angular acceleration command into the lag), ``position`` at the
position law's output ``w`` (into R_d and, on z, the thrust). The ESOs always see the
controller's own, unbroken command (that is what the core feeds them). With the closed loop a
linear *periodic* system, stability is the spectral radius of the monodromy matrix (the product
of the base-step maps over one schedule period) being below 1, and

* gain margin: the factor ``k`` at the break (upper: ``k > 1``; lower: ``k < 1``) where the loop
  first goes unstable, in dB;
* phase margin: the smallest ``|φ|`` of a complex gain ``e^{jφ}`` at the break that destabilises
  (for a time-invariant loop exactly the classical phase margin);
* delay margin: the largest extra delay on that loop's measurements (position: p, v; attitude:
  θ, ω) that keeps it stable, at resolution h, searched up to 50 ms (beyond: ``inf``).

The delay line and the schedule make the state large (one row per measured signal per base step
of delay), so the period map is built by carrying the identity through the base steps with the
same row operations that simulate the loop, never by dense products.

Thresholds (:data:`DEFAULT_THRESHOLDS`): gain margin >= 6 dB both ways, phase margin >= 30°,
delay margin >= 10 ms. They are the common minimums of flight-control practice (6 dB, 30-45°) and
a delay margin that covers a typical flight stack's sensor latency; they are not tuned to any
preset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from fractions import Fraction

import numpy as np

from pregme.errors import ConfigError

#: Pass thresholds: (gain margin dB, phase margin deg, delay margin s).
DEFAULT_THRESHOLDS = (6.0, 30.0, 0.010)

#: Loops and axes reported, in order: (loop, axis name, model, break point).
LOOPS = (
    ("position", "x", "horizontal_x", "position"),
    ("position", "y", "horizontal_y", "position"),
    ("position", "z", "vertical", "position"),
    ("attitude", "x", "horizontal_y", "attitude"),  # roll moves the vehicle along y
    ("attitude", "y", "horizontal_x", "attitude"),  # pitch moves it along x
    ("attitude", "z", "yaw", "attitude"),
)

_MAX_GAIN = 100.0          # search range of the gain margin (40 dB)
_MAX_DELAY_S = 0.05        # search range of the delay margin (reported as inf, printed '>50', beyond)
_STABLE = 1.0 - 1e-9       # spectral radius below this is stable


# ------------------------------------------------------------------------------------------------
# Numerics


def expm(M: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a degree-18 Taylor series (small dense M)."""
    M = np.asarray(M, dtype=float)
    norm = np.linalg.norm(M, 1)
    s = max(0, int(math.ceil(math.log2(norm))) + 1) if norm > 0 else 0
    A = M / (2.0 ** s)
    E = np.eye(M.shape[0])
    term = np.eye(M.shape[0])
    for k in range(1, 19):
        term = term @ A / k
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


def zoh(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation of x' = A x + B u with u held over h: (Φ, Γ)."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * h)
    return E[:n, :n], E[:n, n:]


def spectral_radius(M: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(M)))) if M.size else 0.0


@dataclass(frozen=True)
class Margins:
    """Margins at one loop-break point. ``stable`` is the nominal loop's verdict."""

    stable: bool
    spectral_radius: float        # of the nominal loop's monodromy matrix (per schedule period)
    gain_up_db: float             # inf: none found up to 40 dB
    gain_down_db: float           # <= 0; -inf: stable for every k down to 0.01 (-40 dB)
    phase_deg: float              # 180: no phase rotation destabilises
    delay_s: float                # inf: none found up to _MAX_DELAY_S

    @property
    def gain_db(self) -> float:
        """The smaller of the two gain margins, dB (>= 0 when stable)."""
        return min(self.gain_up_db, -self.gain_down_db)


def loop_margins(monodromy, *, base_step_s: float, max_delay_s: float = _MAX_DELAY_S) -> Margins:
    """Margins of a loop given ``monodromy(gain, extra_delay_steps) -> matrix``.

    ``gain`` is a (possibly complex) factor at the loop break, ``extra_delay_steps`` an extra pure
    delay there in base steps of ``base_step_s``. Scans, then bisects each crossing (a scan step
    of 1 dB, 3°, doubling delays: a narrower unstable window than that can be missed).
    """
    def stable(gain=1.0, delay=0) -> bool:
        return spectral_radius(monodromy(gain, delay)) < _STABLE

    rho = spectral_radius(monodromy(1.0, 0))
    if not rho < _STABLE:
        return Margins(False, rho, 0.0, 0.0, 0.0, 0.0)

    def first_unstable(values, make):
        prev = values[0]
        for v in values[1:]:
            if not stable(*make(v)):
                lo, hi = prev, v
                for _ in range(12):
                    mid = 0.5 * (lo + hi)
                    if stable(*make(mid)):
                        lo = mid
                    else:
                        hi = mid
                return 0.5 * (lo + hi)
            prev = v
        return None

    db = np.arange(0.0, 20 * math.log10(_MAX_GAIN) + 1e-9, 1.0)
    up = first_unstable(db, lambda x: (10 ** (x / 20), 0))
    down = first_unstable(-db, lambda x: (10 ** (x / 20), 0))
    ph = first_unstable(np.arange(0.0, 180.0 + 1e-9, 3.0), lambda x: (complex(np.exp(1j * math.radians(x))), 0))
    # delay: double until unstable, then bisect (a stable window beyond the first loss is not sought)
    delay, n_max = math.inf, int(max_delay_s / base_step_s)
    lo, hi = 0, 1
    while hi <= n_max and stable(1.0, hi):
        lo, hi = hi, 2 * hi
    if hi <= n_max or not stable(1.0, n_max):
        hi = min(hi, n_max)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if stable(1.0, mid):
                lo = mid
            else:
                hi = mid
        delay = lo * base_step_s
    return Margins(True, rho, math.inf if up is None else up, -math.inf if down is None else down,
                   180.0 if ph is None else ph, delay)


# ------------------------------------------------------------------------------------------------
# The linearised closed loop of one axis (pair)

_PLANT = {"horizontal": ("p", "v", "th", "om", "a"), "vertical": ("p", "v", "a"), "yaw": ("th", "om", "a")}
_CTRL = {"horizontal": ("hv", "uint", "thprev", "w", "thd", "omf", "omdd", "hw", "cmd", "mm"),
         "vertical": ("hv", "uint", "w", "cmd", "mm"),
         "yaw": ("hw", "cmd", "mm")}
_GROUPS = {"horizontal": {"position": ("p", "v"), "attitude": ("th", "om")},
           "vertical": {"position": ("p", "v")},
           "yaw": {"attitude": ("th", "om")}}


@dataclass(frozen=True)
class AxisModel:
    """One linearised model (see the module docstring). Units: SI, rad.

    kind : "horizontal" (position + tilt), "vertical" (position z, thrust) or "yaw"
    Kp, Lp, Lv : position K, Λ and ESO small-error bandwidth L (1/s); Kq, Lq, Lw the attitude ones
    eso_compensation : Δ̂ used in the laws
    omega_d_feedforward, omega_d_filter_s : the ω_d path
    motor_tau_s : the plant's motor lag, s; controller_motor_tau_s : the controller's motor model,
        s (None or 0: the ESOs see the allocated command)
    attitude_hz, position_hz : loop rates; delay_s : sensor delay on every measurement, s
    substeps : base steps per attitude tick (base step h = 1/(attitude_hz · substeps))
    """

    kind: str
    Kp: float = 3.0
    Lp: float = 3.0
    Lv: float = 0.0
    Kq: float = 12.0
    Lq: float = 14.0
    Lw: float = 0.0
    eso_compensation: bool = True
    omega_d_feedforward: bool = True
    omega_d_filter_s: float = 0.02
    motor_tau_s: float = 0.05
    controller_motor_tau_s: float | None = None
    attitude_hz: float = 250.0
    position_hz: float = 100.0
    delay_s: float = 0.0
    gravity: float = 9.81
    substeps: int = 4
    omega_d_max: float = 10.0       # clamps, used by track() only (nonlinear)
    omega_d_dot_max: float = 100.0

    @property
    def base_step_s(self) -> float:
        return 1.0 / (self.attitude_hz * self.substeps)

    def schedule(self) -> list[bool]:
        """Position-tick flags of the attitude ticks of one period (the first is a position tick).

        Samples arrive at ``position_hz``; an attitude tick runs the position loop when a sample
        arrived since the previous tick (the simulator's motion capture): tick j of a period is a
        position tick when ⌊j r⌋ changes, r = position_hz/attitude_hz.
        """
        ratio = Fraction(self.position_hz / self.attitude_hz).limit_denominator(1000)
        if not 0 < ratio <= 1:
            raise ConfigError(f"position_hz={self.position_hz!r}: must be in (0, attitude_hz={self.attitude_hz!r}]")
        return [j == 0 or math.floor(j * ratio) != math.floor((j - 1) * ratio) for j in range(ratio.denominator)]

    # -- layout -----------------------------------------------------------------------------------
    def _layout(self, extra: dict[str, int]) -> dict:
        nd = int(round(self.delay_s / self.base_step_s))
        lay, i = {}, 0
        for nm in _PLANT[self.kind]:
            lay[nm] = i; i += 1
        lay["buf"] = {}
        for grp, keys in _GROUPS[self.kind].items():
            length = nd + extra.get(grp, 0)
            lay["buf"][grp] = (i, length, keys)
            i += len(keys) * length
        for nm in _CTRL[self.kind]:
            lay[nm] = i; i += 1
        lay["n"] = i
        return lay

    def _plant_maps(self):
        """(Φ, Γ, no_lag): plant states x+ = Φ x + Γ [u, d_accel, d_angular] over one base step
        with u and the disturbances held (exact)."""
        g, tau = self.gravity, self.motor_tau_s
        keys = _PLANT[self.kind]
        n = len(keys)
        A = np.zeros((n, n))
        B = np.zeros((n, 3))
        ix = {k: i for i, k in enumerate(keys)}
        if self.kind == "horizontal":
            A[ix["p"], ix["v"]] = 1.0; A[ix["v"], ix["th"]] = -g
            A[ix["th"], ix["om"]] = 1.0; A[ix["om"], ix["a"]] = 1.0
        elif self.kind == "vertical":
            A[ix["p"], ix["v"]] = 1.0; A[ix["v"], ix["a"]] = -1.0
        else:
            A[ix["th"], ix["om"]] = 1.0; A[ix["om"], ix["a"]] = 1.0
        if "v" in ix:
            B[ix["v"], 1] = 1.0
        if "om" in ix:
            B[ix["om"], 2] = 1.0
        if tau > 0:
            A[-1, -1] = -1.0 / tau
            B[-1, 0] = 1.0 / tau
            Phi, Gam = zoh(A, B, self.base_step_s)
            return Phi, Gam, False
        # no lag: the actuator state is the command itself from the start of the step
        B[:-1, 0] = A[:-1, -1]
        Phi, Gam = zoh(A[:-1, :-1], B[:-1], self.base_step_s)
        return Phi, Gam, True

    # -- the maps ---------------------------------------------------------------------------------
    def period_maps(self, *, break_at: str = "attitude", gain: complex = 1.0,
                    extra_delay: dict[str, int] | None = None, disturbance: str | None = None):
        """The base-step maps of one schedule period, in order: list of (Φ_k, Γ_k) with
        ``x+ = Φ_k x + Γ_k d`` (d: a constant disturbance acceleration on the plant, ``"accel"``
        on v' in m/s² or ``"angular"`` on ω' in rad/s², or none). ``gain`` sits at ``break_at``
        ("attitude": the actuator command; "position": the position law's output w);
        ``extra_delay`` adds base steps of delay to a measurement group ("position", "attitude").
        """
        lay = self._layout(extra_delay or {})
        n = lay["n"]
        dtype = complex if isinstance(gain, complex) or np.iscomplexobj(gain) else float
        Phi_p, Gam_p, no_lag = self._plant_maps()
        h = self.base_step_s
        maps = []
        sched = self.schedule()
        ticks = [j for j, t in enumerate(sched) if t]
        # the position interval ending at tick j: back to the previous position tick (cyclically)
        dt_pos = {j: ((j - ticks[i - 1]) % len(sched) or len(sched)) / self.attitude_hz
                  for i, j in enumerate(ticks)}
        for j, tick in enumerate(sched):
            for sub in range(self.substeps):
                X = np.zeros((n, n + 1), dtype=dtype)
                X[:, :n] = np.eye(n)
                if sub == 0:
                    self._controller_tick(X, lay, tick, dt_pos.get(j, 0.0), break_at, gain)
                self._plant_step(X, lay, Phi_p, Gam_p, no_lag, break_at, gain, disturbance, h)
                maps.append((X[:, :n], X[:, n:]))
        return maps

    def monodromy(self, *, break_at: str = "attitude", gain: complex = 1.0,
                  extra_delay: dict[str, int] | None = None) -> np.ndarray:
        """The map of one schedule period, built by carrying the identity through the base steps
        (row operations only: no dense products, which stay cheap with long delay lines)."""
        lay = self._layout(extra_delay or {})
        n = lay["n"]
        X = np.eye(n, dtype=complex if isinstance(gain, complex) else float)
        Phi_p, Gam_p, no_lag = self._plant_maps()
        sched = self.schedule()
        ticks = [j for j, t in enumerate(sched) if t]
        dt_pos = {j: ((j - ticks[i - 1]) % len(sched) or len(sched)) / self.attitude_hz
                  for i, j in enumerate(ticks)}
        for j, tick in enumerate(sched):
            for sub in range(self.substeps):
                if sub == 0:
                    self._controller_tick(X, lay, tick, dt_pos.get(j, 0.0), break_at, gain)
                self._plant_step(X, lay, Phi_p, Gam_p, no_lag, break_at, gain, None, self.base_step_s)
        return X

    def margins(self, break_at: str, *, max_delay_s: float = _MAX_DELAY_S) -> Margins:
        """Gain, phase and delay margins at ``break_at`` ("attitude" or "position"); the delay
        margin is extra delay on that loop's measurements (position: p, v; attitude: θ, ω)."""
        if break_at not in _GROUPS[self.kind]:
            raise ValueError(f"a {self.kind} model has no {break_at} loop")
        # Every base-step map is affine in the gain at the break, Φ(k) = Φ0 + k (Φ1 − Φ0): for a
        # small state the gain and phase scans multiply those; a delay line (n > 32) is
        # carried through the steps instead (dense products of large maps are the slow part).
        phi0 = [m[0] for m in self.period_maps(break_at=break_at, gain=0.0)]
        small = phi0[0].shape[0] <= 32
        dphi = ([m[0] - p0 for m, p0 in zip(self.period_maps(break_at=break_at, gain=1.0), phi0)]
                if small else [])

        def monodromy(gain, delay):
            if delay or not small:
                return self.monodromy(break_at=break_at, gain=gain, extra_delay={break_at: delay})
            M = np.eye(phi0[0].shape[0], dtype=complex if isinstance(gain, complex) else float)
            for p0, d in zip(phi0, dphi):
                M = (p0 + gain * d) @ M
            return M

        return loop_margins(monodromy, base_step_s=self.base_step_s, max_delay_s=max_delay_s)

    def simulate(self, duration_s: float, disturbance: str, amplitude: float) -> tuple[np.ndarray, np.ndarray]:
        """Response to a constant disturbance ``amplitude`` from rest: (t, states) at the base
        steps; columns of ``states`` follow :meth:`state_index`."""
        maps = self.period_maps(disturbance=disturbance)
        n = maps[0][0].shape[0]
        x = np.zeros(n)
        steps = int(round(duration_s / self.base_step_s))
        out = np.empty((steps + 1, n))
        out[0] = x
        for k in range(steps):
            Phi, Gam = maps[k % len(maps)]
            x = Phi @ x + Gam[:, 0] * amplitude
            out[k + 1] = x
        return np.arange(steps + 1) * self.base_step_s, out

    def state_index(self, name: str) -> int:
        """Row of a plant or controller state ("p", "v", "th", "om", "a", "cmd", "thd", ...)."""
        return self._layout({})[name]

    def track(self, feedforward: np.ndarray, feedforward_mid: np.ndarray, velocity_offset: np.ndarray,
              jumps=(), restarts=()) -> dict[str, np.ndarray]:
        """Response to a manoeuvre on this axis, one attitude tick per array entry:
        ``feedforward[k]`` is the position law's ``−p_d'' − β''`` (m/s²) at tick k,
        ``feedforward_mid[k]`` the same in the middle of the interval after it, and
        ``velocity_offset[k]`` is ``p_d' + β'`` (m/s) at tick k (time from the manoeuvre's start).

        The states are the deviations from the preset trajectory (z = ξ̃ − β): the law adds the
        feed-forward to w at each position tick (held in between), z feels it as an acceleration
        (z'' = −(applied w) + feed-forward), and the position ESO sees the true velocity
        z' + p_d' + β' (so it does not take the manoeuvre for a disturbance). ω_d and ω_d' are
        clamped as in the core (``omega_d_max``, ``omega_d_dot_max``). One base step per attitude
        tick here (the delay rounds to whole ticks). ``jumps``: (tick, dz, dz') added to z at that
        tick (an error step that β does not absorb, Baseline III). Returns, per attitude tick:
        ``z`` (m), ``att_err`` (θ − θ_d, rad; q̃_v ≈ att_err/2), ``cmd`` (angular acceleration
        command, rad/s², or δT/m on z), ``tilt_d`` (θ_d, rad).
        """
        if self.kind == "yaw":
            raise ValueError("the yaw model has no position feed-forward")
        model = replace(self, substeps=1)
        lay = model._layout({})
        X = np.zeros((lay["n"], 1))
        Phi, Gam, no_lag = model._plant_maps()
        sched = model.schedule()
        ticks = [j for j, t in enumerate(sched) if t]
        dt_pos = {j: ((j - ticks[i - 1]) % len(sched) or len(sched)) / self.attitude_hz
                  for i, j in enumerate(ticks)}
        idx = [lay[q] for q in _PLANT[self.kind]]
        moved = idx[:-1] if no_lag else idx
        steps = len(feedforward)
        out = {k: np.zeros(steps) for k in ("z", "att_err", "cmd", "tilt_d")}
        jump_at = {int(k): (dz, dzd) for k, dz, dzd in jumps}
        pending = sorted(int(k) for k in restarts)
        w_held = 0.0
        for k in range(steps):
            j = k % len(sched)
            if k in jump_at:
                X[lay["p"], 0] += jump_at[k][0]
                X[lay["v"], 0] += jump_at[k][1]
            if sched[j]:
                w_held = float(feedforward[k])
            record_only = bool(sched[j] and pending and pending[0] <= k)
            if record_only:
                pending = [r for r in pending if r > k]
            model._controller_tick(X, lay, sched[j], dt_pos.get(j, 0.0), "none", 1.0, w_ff=w_held,
                                   v_offset=float(velocity_offset[k]), clamp=True, record_only=record_only)
            out["z"][k] = X[lay["p"], 0]
            out["cmd"][k] = X[lay["cmd"], 0]
            if self.kind == "horizontal":
                out["att_err"][k] = X[lay["th"], 0] - X[lay["thd"], 0]
                out["tilt_d"][k] = X[lay["thd"], 0]
            model._plant_step(X, lay, Phi, Gam, no_lag, "none", 1.0, None, model.base_step_s)
            X[moved, 0] += Gam[:, 1] * float(feedforward_mid[k])
        return out

    def respond(self, accel: np.ndarray, angular: np.ndarray) -> dict[str, np.ndarray]:
        """Response to a time-varying disturbance from rest, one attitude tick per array entry:
        ``accel[k]`` on v' (m/s²; the horizontal and vertical models) and ``angular[k]`` on ω'
        (rad/s²; the horizontal and yaw models), held over tick k. Nothing else drives the loop
        (no reference, β ≡ 0, no clamps), so the response adds to :meth:`track`'s by linearity.
        Returns, after tick k: ``p`` (m, the position deviation), ``att_err`` (θ − θ_d, rad),
        ``cmd`` (the actuator command, rad/s² or δT/m) and ``tilt_d`` (θ_d, rad); what a model
        lacks is 0. Built from :meth:`period_maps` (one base step per tick), which are linear in d.
        """
        accel = np.asarray(accel, dtype=float).reshape(-1)
        angular = np.asarray(angular, dtype=float).reshape(-1)
        if angular.shape != accel.shape:
            raise ValueError(f"respond: accel {accel.shape} and angular {angular.shape} differ in shape")
        model = replace(self, substeps=1)
        maps_a = model.period_maps(disturbance="accel")
        maps_w = model.period_maps(disturbance="angular")
        lay = model._layout({})
        rows = {k: lay.get(k) for k in ("p", "th", "thd", "cmd")}
        x = np.zeros(maps_a[0][0].shape[0])
        steps = len(accel)
        hist = np.zeros((steps, 4))
        period = len(maps_a)
        Phi = [m[0] for m in maps_a]
        Ga = [m[1][:, 0] for m in maps_a]
        Gw = [m[1][:, 0] for m in maps_w]
        pick = [rows[k] if rows[k] is not None else -1 for k in ("p", "th", "thd", "cmd")]
        for k in range(steps):
            j = k % period
            x = Phi[j] @ x + Ga[j] * accel[k] + Gw[j] * angular[k]
            hist[k] = [x[i] if i >= 0 else 0.0 for i in pick]
        p, th, thd, cmd = hist.T
        return {"p": p, "att_err": th - thd, "cmd": cmd, "tilt_d": thd}

    # -- pieces -----------------------------------------------------------------------------------
    def _meas(self, X, lay, grp):
        start, length, keys = lay["buf"][grp]
        if length == 0:
            return [X[lay[k]].copy() for k in keys]
        b = start + len(keys) * (length - 1)
        return [X[b + i].copy() for i in range(len(keys))]

    @staticmethod
    def _eso(X, lay, hname, x, u, dt, bandwidth):
        """Linearised backward-Euler ESO step: h updated in place, Δ̂ returned."""
        h = X[lay[hname]]
        e = (x - h - dt * u) / (1.0 + dt * bandwidth)
        X[lay[hname]] = x - e
        return bandwidth * e

    def _applied_mean(self, X, lay, dt):
        """What the ESOs take as applied over the last attitude interval: the previous command, or
        the controller's motor model of it (exact mean of the first-order response)."""
        cmd = X[lay["cmd"]].copy()
        tau = self.controller_motor_tau_s
        if not tau:
            X[lay["mm"]] = 0.0  # unused: keep it out of the spectrum
            return cmd
        a = math.exp(-dt / tau)
        gap = X[lay["mm"]] - cmd
        mean = cmd + (tau / dt) * (1.0 - a) * gap
        X[lay["mm"]] = cmd + a * gap
        return mean

    def _controller_tick(self, X, lay, pos_tick, dt_p, break_at, gain, w_ff=0.0, v_offset=0.0, clamp=False,
                         record_only=False):
        dt = 1.0 / self.attitude_hz
        g = self.gravity
        comp = 1.0 if self.eso_compensation else 0.0
        u_mean = self._applied_mean(X, lay, dt)
        if self.kind == "yaw":
            th, om = self._meas(X, lay, "attitude")
            dw = comp * self._eso(X, lay, "hw", om, u_mean, dt, self.Lw)
            X[lay["cmd"]] = -dw - (self.Lq + self.Kq) * om - self.Lq * self.Kq * th
            return
        if self.kind == "vertical":
            p, v = self._meas(X, lay, "position")
            X[lay["uint"]] += dt * (-u_mean)           # u_z = g − T/m: −(δT/m) applied
            if pos_tick:
                dv = comp * self._eso(X, lay, "hv", v + v_offset, X[lay["uint"]] / dt_p, dt_p, self.Lv)
                w = dv + (self.Lp + self.Kp) * v + self.Lp * self.Kp * p + w_ff
                X[lay["w"]] = gain * w if break_at == "position" else w
                X[lay["uint"]] = 0.0
            X[lay["cmd"]] = X[lay["w"]].copy()          # δT/m, held between position ticks
            return
        p, v = self._meas(X, lay, "position")
        th, om = self._meas(X, lay, "attitude")
        X[lay["uint"]] += dt * (-g * X[lay["thprev"]])  # u_v = −g θ measured at the previous tick
        dw = comp * self._eso(X, lay, "hw", om, u_mean, dt, self.Lw)
        if pos_tick:
            dv = comp * self._eso(X, lay, "hv", v + v_offset, X[lay["uint"]] / dt_p, dt_p, self.Lv)
            w = dv + (self.Lp + self.Kp) * v + self.Lp * self.Kp * p + w_ff
            if break_at == "position":
                w = gain * w
            thd_new = w / g
            if self.omega_d_feedforward and record_only:
                pass  # a restart's step in θ_d is recorded, not differentiated (ω_d, ω_d' hold)
            elif self.omega_d_feedforward:
                k = dt_p / (self.omega_d_filter_s + dt_p)
                raw = (thd_new - X[lay["thd"]]) / dt_p
                omf_prev = X[lay["omf"]].copy()
                X[lay["omf"]] = omf_prev + k * (raw - omf_prev)
                if clamp:
                    X[lay["omf"]] = np.clip(X[lay["omf"]], -self.omega_d_max, self.omega_d_max)
                raw_dot = (X[lay["omf"]] - omf_prev) / dt_p
                X[lay["omdd"]] = X[lay["omdd"]] + k * (raw_dot - X[lay["omdd"]])
                if clamp:
                    X[lay["omdd"]] = np.clip(X[lay["omdd"]], -self.omega_d_dot_max, self.omega_d_dot_max)
            else:
                X[lay["omf"]] = 0.0
                X[lay["omdd"]] = 0.0
            X[lay["thd"]] = thd_new
            X[lay["w"]] = w
            X[lay["uint"]] = 0.0
        thd, omf, omdd = X[lay["thd"]], X[lay["omf"]], X[lay["omdd"]]
        X[lay["cmd"]] = omdd - dw - (self.Lq + self.Kq) * (om - omf) - self.Lq * self.Kq * (th - thd)
        X[lay["thprev"]] = th

    def _plant_step(self, X, lay, Phi, Gam, no_lag, break_at, gain, disturbance, h):
        n = lay["n"]
        u = X[lay["cmd"]].copy()
        if break_at == "attitude":
            u = gain * u
        # measurement delay lines: shift, then push the current plant outputs
        for start, length, keys in lay["buf"].values():
            if length:
                m = len(keys)
                X[start + m:start + m * length] = X[start:start + m * (length - 1)].copy()
                for i, k in enumerate(keys):
                    X[start + i] = X[lay[k]]
        idx = [lay[k] for k in _PLANT[self.kind]]
        col = {"accel": 1, "angular": 2}.get(disturbance) if disturbance is not None else None
        if disturbance is not None and col is None:
            raise ValueError(f"disturbance={disturbance!r}: valid: 'accel', 'angular'")
        moved = idx[:-1] if no_lag else idx
        X[moved] = Phi @ X[moved] + Gam[:, :1] @ u[None, :]
        if col is not None:
            X[moved, n] += Gam[:, col]
        if no_lag:
            X[idx[-1]] = u


# ------------------------------------------------------------------------------------------------
# A configuration on a vehicle


@dataclass(frozen=True)
class Timing:
    """Where the loop runs: rates (Hz), the plant's motor lag and the sensor delay (s).

    ``motor_tau_s`` None: the vehicle's ``motor_time_constant_s``. ``controller_motor_tau_s``
    None: what the controller is told (the vehicle's lag when ``motor_model`` is on, else none).
    """

    attitude_hz: float = 250.0
    position_hz: float = 100.0
    delay_s: float = 0.0
    motor_tau_s: float | None = None
    controller_motor_tau_s: float | None = None

    def validated(self) -> "Timing":
        from pregme.control.config import _scalar
        att = _scalar("attitude_hz", self.attitude_hz, low=0.0, high=10000.0)
        pos = _scalar("position_hz", self.position_hz, low=0.0, high=att, high_inclusive=True)
        if Fraction(pos / att).limit_denominator(1000) != Fraction(pos / att).limit_denominator(10 ** 9):
            raise ConfigError(f"position_hz={self.position_hz!r}: position_hz/attitude_hz must be a ratio of "
                              "integers up to 1000")
        delay = _scalar("delay_s", self.delay_s, low=0.0, high=0.5, low_inclusive=True)
        tau = None if self.motor_tau_s is None else _scalar("motor_tau_s", self.motor_tau_s, low=0.0, high=1.0,
                                                              low_inclusive=True)
        ctau = (None if self.controller_motor_tau_s is None else
                _scalar("controller_motor_tau_s", self.controller_motor_tau_s, low=0.0, high=1.0, low_inclusive=True))
        return Timing(att, pos, delay, tau, ctau)


@dataclass(frozen=True)
class LoopMargin:
    """Margins of one loop and axis against the thresholds (gain dB, phase deg, delay s)."""

    loop: str
    axis: str
    margins: Margins
    thresholds: tuple[float, float, float] = DEFAULT_THRESHOLDS

    def failures(self) -> list[str]:
        m, (g, p, d) = self.margins, self.thresholds
        name = f"{self.loop}[{self.axis}]"
        if not m.stable:
            return [f"{name}: linearised loop unstable (spectral radius {m.spectral_radius:.5f} per period)"]
        out = []
        if m.gain_up_db < g:
            out.append(f"{name}: gain margin up {m.gain_up_db:.2f} dB < {g:g} dB")
        if -m.gain_down_db < g:
            out.append(f"{name}: gain margin down {m.gain_down_db:.2f} dB > -{g:g} dB")
        if m.phase_deg < p:
            out.append(f"{name}: phase margin {m.phase_deg:.1f} deg < {p:g} deg")
        if m.delay_s < d:
            out.append(f"{name}: delay margin {m.delay_s * 1e3:.0f} ms < {d * 1e3:g} ms")
        return out

    @property
    def ok(self) -> bool:
        return not self.failures()


@dataclass(frozen=True)
class MarginReport:
    """Margins of every loop and axis of one configuration on one vehicle and timing."""

    config_name: str
    timing: Timing
    motor_tau_s: float
    controller_motor_tau_s: float
    rows: tuple[LoopMargin, ...]

    @property
    def ok(self) -> bool:
        return all(r.ok for r in self.rows)

    @property
    def stable(self) -> bool:
        return all(r.margins.stable for r in self.rows)

    def failures(self) -> list[str]:
        return [f for r in self.rows for f in r.failures()]

    def inertia_scale_range(self) -> tuple[float, float]:
        """The factors on the true inertia (relative to what the controller is told) that the
        linearised loop tolerates: a true inertia s·I scales the actuator's effect by 1/s at the
        attitude loop break with the ESOs still told I, so s ranges over the inverse of the
        attitude gain margins, ``(10^(−GM_up/20), 10^(−GM_down/20))``, over the attitude axes."""
        att = [r.margins for r in self.rows if r.loop == "attitude"]
        if not att or not all(m.stable for m in att):
            return (math.nan, math.nan)
        return (max(10 ** (-m.gain_up_db / 20) for m in att), min(10 ** (-m.gain_down_db / 20) for m in att))

    def table(self) -> str:
        t = self.timing
        ctl = (f"motor model {self.controller_motor_tau_s * 1e3:g} ms" if self.controller_motor_tau_s
               else "allocated command")
        g, p, d = self.rows[0].thresholds if self.rows else DEFAULT_THRESHOLDS
        lines = [f"linearised discrete-time margins for config {self.config_name!r}: attitude {t.attitude_hz:g} Hz, "
                 f"position {t.position_hz:g} Hz, motor lag {self.motor_tau_s * 1e3:g} ms, sensor delay "
                 f"{t.delay_s * 1e3:g} ms, ESO input: {ctl}",
                 f"(pass: gain margin >= {g:g} dB both ways, phase >= {p:g} deg, delay >= {d * 1e3:g} ms; "
                 f"rho: spectral radius per schedule period)",
                 f"{'loop':<9}{'axis':<5}{'rho':>9}{'GM up dB':>10}{'GM dn dB':>10}{'PM deg':>8}{'DM ms':>8}  ok"]
        for r in self.rows:
            m = r.margins
            lines.append(f"{r.loop:<9}{r.axis:<5}{m.spectral_radius:>9.5f}{_f(m.gain_up_db):>10}"
                         f"{_f(m.gain_down_db):>10}{_f(m.phase_deg, 1):>8}"
                         f"{_f(m.delay_s * 1e3, 0) if math.isfinite(m.delay_s) else f'>{_MAX_DELAY_S * 1e3:g}':>8}"
                         f"  {'yes' if r.ok else 'NO'}")
        return "\n".join(lines)


def _f(x: float, digits: int = 2) -> str:
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.{digits}f}"


def axis_models(config, vehicle, timing: Timing = Timing()) -> dict[str, AxisModel]:
    """The four linearised models ("horizontal_x", "horizontal_y", "vertical", "yaw") of
    ``config`` (a :class:`~pregme.control.PreGMEConfig`) on ``vehicle`` (a ``VehicleInfo``; only its
    motor time constant and gravity are read)."""
    from pregme.control.config import _scalar
    from pregme.control.core import VariableGainESO

    cfg = config.validated()
    t = timing.validated()
    tau_vehicle = _scalar("vehicle.motor_time_constant_s", vehicle.motor_time_constant_s, low=0.0,
                          low_inclusive=True)
    g = _scalar("vehicle.gravity_mps2", vehicle.gravity_mps2, low=0.0)
    tau = tau_vehicle if t.motor_tau_s is None else t.motor_tau_s
    # the controller's motor model: the vehicle's lag (core_params) when motor_model is on
    ctau = (t.controller_motor_tau_s if t.controller_motor_tau_s is not None
            else (tau_vehicle if cfg.motor_model else 0.0))
    bw = {name: VariableGainESO(getattr(cfg, name).alpha, getattr(cfg, name).eps, cfg.w, cfg.d,
                                cfg.observer_gain).small_error_bandwidth() for name in ("position", "attitude")}
    P, A = cfg.position, cfg.attitude
    common = dict(eso_compensation=cfg.eso_compensation, omega_d_feedforward=cfg.omega_d_feedforward,
                  omega_d_max=cfg.omega_d_max, omega_d_dot_max=cfg.omega_d_dot_max,
                  omega_d_filter_s=cfg.omega_d_filter_s, motor_tau_s=tau, controller_motor_tau_s=ctau,
                  attitude_hz=t.attitude_hz, position_hz=t.position_hz, delay_s=t.delay_s, gravity=g)
    # position x goes with pitch (attitude axis 1), position y with roll (attitude axis 0)
    return {
        "horizontal_x": AxisModel("horizontal", Kp=P.K[0], Lp=P.Lambda[0], Lv=bw["position"][0],
                                  Kq=A.K[1], Lq=A.Lambda[1], Lw=bw["attitude"][1], **common),
        "horizontal_y": AxisModel("horizontal", Kp=P.K[1], Lp=P.Lambda[1], Lv=bw["position"][1],
                                  Kq=A.K[0], Lq=A.Lambda[0], Lw=bw["attitude"][0], **common),
        "vertical": AxisModel("vertical", Kp=P.K[2], Lp=P.Lambda[2], Lv=bw["position"][2], **common),
        "yaw": AxisModel("yaw", Kq=A.K[2], Lq=A.Lambda[2], Lw=bw["attitude"][2], **common),
    }


def analyse_margins(config, vehicle, timing: Timing = Timing(), *,
                    thresholds: tuple[float, float, float] = DEFAULT_THRESHOLDS,
                    max_delay_s: float = _MAX_DELAY_S, stop_at_first_failure: bool = False) -> MarginReport:
    """Margins of every loop and axis (:data:`LOOPS`) of ``config`` on ``vehicle`` at ``timing``
    (with ``stop_at_first_failure``: up to the first loop that fails).

    Raises
    ------
    ConfigError
        An invalid configuration, vehicle number, timing or threshold (the message names it).
    """
    from pregme.control.config import _vec3
    thr = _vec3("thresholds", thresholds, low=0.0, low_inclusive=True)
    models = axis_models(config, vehicle, timing)
    m0 = models["yaw"]
    rows = []
    for loop, axis, model, brk in LOOPS:
        rows.append(LoopMargin(loop, axis, models[model].margins(brk, max_delay_s=max_delay_s), thr))
        if stop_at_first_failure and not rows[-1].ok:
            break
    rows = tuple(rows)
    return MarginReport(config.name, timing.validated(), m0.motor_tau_s, m0.controller_motor_tau_s or 0.0, rows)


def is_stable(config, vehicle, timing: Timing = Timing()) -> bool:
    """The linearised closed loop's verdict alone (all axes), without the margin searches."""
    return all(spectral_radius(m.monodromy()) < _STABLE for m in axis_models(config, vehicle, timing).values())

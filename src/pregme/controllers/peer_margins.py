"""Linearised, discrete-time stability margins of the peers: the PX4 v1.13 cascade and INDI.

The same analysis as the PreGME family's (:mod:`pregme.control.margins`), so that one robustness gate
can judge every tunable controller: the same thresholds (:data:`~pregme.control.margins.DEFAULT_THRESHOLDS`,
6 dB / 30° / 10 ms), the same break points, the same searches
(:func:`~pregme.control.margins.loop_margins`), the same :class:`~pregme.control.margins.Timing`
(position samples at ``position_hz``, the plant's motor lag ``motor_tau_s`` — default the vehicle's —
and a sensor delay ``delay_s`` on every measurement). Each controller runs at its own inner rates, as it
flies in the simulator (PX4: rate loop at ``rate_loop_hz``, attitude loop at ``att_rate_hz``; INDI:
everything at ``rate_hz``); ``Timing.attitude_hz`` is the PreGME family's and is not read here.

Linearisation about hover at yaw 0 (small angles, no saturation, limits or anti-windup active), per
axis, with an effective tilt φ per horizontal axis (v' = g φ; the signs of roll and pitch are absorbed,
as in :mod:`pregme.control.margins`). The plant is the same as there: a rigid body, the commanded
angular (or vertical) acceleration reaching it through a first-order lag (exact zero-order hold),
inertia cancelling, off-diagonal inertia and gyroscopic terms left out. Four models per controller:
horizontal x (position x + pitch), horizontal y (position y + roll), vertical z, yaw.

**PX4** (``cpp/include/pregme/px4``, reference ``px4-v1.13-cascade.md``), in the order of one call:

* position loop on the ticks where a new position sample arrived: ``v_sp = MPC_XY_P (p_sp − p)``,
  velocity PID ``a = P (v_sp − v) + i − D ṽ`` with ``ṽ`` PX4's BlockDerivative of v (raw difference
  over the interval, first-order low-pass at ``MPC_VELD_LP``), then ``i += I (v_sp − v) dt``;
  horizontal: the desired tilt ``φ_d = a / g`` (bodyzToAttitude, g = PX4's 9.80665); vertical: the
  collective's change, which reaches the vertical acceleration with the gain
  ``k_z = N s T_hover / (m g)`` (N rotors; s: the ESC curve's slope at the hover command; 1 on a linear curve);
* attitude P at ``att_rate_hz`` (every ⌈rate/att − ½⌉ calls, PX4's ``since ≥ 1/f − dt/2``):
  ``ω_sp = K (θ_d − θ)`` (2·Im(q⁻¹ q_sp) ≈ the angle error; yaw: ``MC_YAW_P``, the yaw weight cancels);
* rate PID at every call on the 2nd-order Butterworth-filtered gyro (``IMU_GYRO_CUTOFF``), D on the
  raw gyro's difference filtered at ``IMU_DGYRO_CUTOFF``: ``u = P e + i − D ω̇_f``, then
  ``i += I e dt``; the normalised torque reaches the angular acceleration through the control
  effectiveness ``b`` (:func:`pregme.controllers.px4.control_effectiveness`), the command held over
  the call (the mixer is linear at hover, airmode off).

**INDI** (``cpp/include/pregme/indi.hpp``, reference ``indi-and-linear-eso.md`` §A), every call at
``rate_hz`` on the newest samples (position and velocity held between position samples):

* outer loop: ``a_c = K_v (K_p (p_sp − p) − v)``; horizontal: ``τ_c = τ_f + a_c − a_f`` with
  ``τ_f = H[−(T_a/m) R e3]`` and ``a_f = H[R f_B + g e3]``, both ``g φ`` to first order from the same
  (IMU) samples, so they cancel and ``φ_d = a_c / g``; vertical: ``c = H[y_m] + a_c − H[a_z]``, the
  commanded downward acceleration, with ``y_m`` the actuator model's collective (in acceleration
  units) and ``a_z`` the measured vertical acceleration (the plant's lagged acceleration);
* inner loop: ``ν = K_Ω ((K_η/K_Ω)(θ_d − θ) − ω)`` on the raw gyro, ``ω̇_f`` the difference of the
  filtered rate ``H[ω]``, the command ``c = H[y_m] + ν − ω̇_f`` (angular acceleration units);
* the actuator model ``y_m ← y_m + α (c − y_m)``, ``α = 1 − e^{−T_s/τ_m}`` with the vehicle's
  nominal τ_m (what the controller is told), fed the controller's own command; H: one 2nd-order
  Butterworth at ``filter_cutoff_hz``.

Break points as for PreGME: ``attitude`` at the actuator (the command into the lag; the INDI
actuator model still sees the unbroken command, as the core feeds it), ``position`` at the position
law's output (PX4: the velocity PID's acceleration ``a``; INDI: ``a_c``). The delay margin adds
delay to one loop's measurements (position: p, v; attitude: the IMU's θ, ω and, for INDI, the
accelerometer). Base step: one call of the controller (PX4 1 ms, INDI 2 ms by default), so delays
are resolved to it.

Cross-validated against the rigid-body plant (:mod:`pregme.sim.rigid_body`) in
``tests/test_peer_margins.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from pregme.control.margins import (DEFAULT_THRESHOLDS, LOOPS, LoopMargin, MarginReport, Timing, _MAX_DELAY_S,
                                    _STABLE, loop_margins, spectral_radius, zoh)
from pregme.errors import ConfigError

PX4_G = 9.80665  # PX4's CONSTANTS_ONE_G (the position controller's g)
PEERS = ("px4", "indi")

_PLANT = {"horizontal": ("p", "v", "th", "om", "a"), "vertical": ("p", "v", "a"), "yaw": ("th", "om", "a")}


def _lowpass2_coeffs(fs: float, fc: float):
    """(b0, b1, b2, a1, a2) of the 2nd-order Butterworth of ``pregme/px4/filters.hpp``; None: disabled."""
    if not (fs > 0 and 0 < fc < 0.5 * fs):
        return None
    k = math.tan(math.pi * fc / fs)
    p = k * k + math.sqrt(2.0) * k + 1.0
    b0 = k * k / p
    return b0, 2 * b0, b0, 2 * (k * k - 1) / p, (k * k - math.sqrt(2.0) * k + 1) / p


def _position_ticks(position_hz: float, rate_hz: float) -> list[bool]:
    """Calls of one period that see a new position sample (the first does): ⌊j r⌋ changes, r = pos/rate."""
    ratio = Fraction(position_hz / rate_hz).limit_denominator(1000)
    if not 0 < ratio <= 1:
        raise ConfigError(f"position_hz={position_hz!r}: must be in (0, the controller's rate {rate_hz:g} Hz]")
    return [j == 0 or math.floor(j * ratio) != math.floor((j - 1) * ratio) for j in range(ratio.denominator)]


@dataclass(frozen=True)
class _Loop:
    """A linear loop run as row operations on a matrix whose rows are named states (the identity
    carried through one schedule period gives the monodromy matrix, as in pregme.control.margins)."""

    kind: str                      # "horizontal", "vertical", "yaw"
    rate_hz: float                 # the controller's call rate: one base step per call
    position_hz: float
    motor_tau_s: float
    delay_s: float
    gravity: float

    # subclasses: CTRL (controller state names), GROUPS (measurement groups), _tick, _period
    @property
    def base_step_s(self) -> float:
        return 1.0 / self.rate_hz

    def _groups(self) -> dict:
        return self.GROUPS[self.kind]

    def _layout(self, extra: dict) -> dict:
        nd = int(round(self.delay_s / self.base_step_s))
        lay, i = {}, 0
        for nm in _PLANT[self.kind]:
            lay[nm] = i
            i += 1
        lay["buf"] = {}
        for grp, keys in self._groups().items():
            length = nd + extra.get(grp, 0)
            lay["buf"][grp] = (i, length, keys)
            i += len(keys) * length
        for nm in self.CTRL[self.kind]:
            lay[nm] = i
            i += 1
        lay["n"] = i
        return lay

    def _plant_maps(self):
        g, tau = self.gravity, self.motor_tau_s
        keys = _PLANT[self.kind]
        n = len(keys)
        ix = {k: j for j, k in enumerate(keys)}
        A, B = np.zeros((n, n)), np.zeros((n, 1))
        if self.kind == "horizontal":
            A[ix["p"], ix["v"]] = 1.0
            A[ix["v"], ix["th"]] = g
            A[ix["th"], ix["om"]] = 1.0
            A[ix["om"], ix["a"]] = 1.0
        elif self.kind == "vertical":
            A[ix["p"], ix["v"]] = 1.0
            A[ix["v"], ix["a"]] = 1.0
        else:
            A[ix["th"], ix["om"]] = 1.0
            A[ix["om"], ix["a"]] = 1.0
        if tau > 0:
            A[-1, -1] = -1.0 / tau
            B[-1, 0] = 1.0 / tau
            Phi, Gam = zoh(A, B, self.base_step_s)
            return Phi, Gam, False
        B[:-1, 0] = A[:-1, -1]  # no lag: the actuator state is the command from the start of the step
        Phi, Gam = zoh(A[:-1, :-1], B[:-1], self.base_step_s)
        return Phi, Gam, True

    def _meas(self, X, lay, grp):
        start, length, keys = lay["buf"][grp]
        if length == 0:
            return {k: X[lay[k]].copy() for k in keys}
        b = start + len(keys) * (length - 1)
        return {k: X[b + j].copy() for j, k in enumerate(keys)}

    def monodromy(self, break_at: str = "attitude", gain: complex = 1.0, extra_delay: dict | None = None):
        """The closed loop's map over one schedule period (``gain`` at ``break_at``, extra delay steps
        per measurement group)."""
        if break_at not in ("attitude", "position"):
            raise ValueError(f"break_at={break_at!r}: valid: 'attitude', 'position'")
        lay = self._layout(extra_delay or {})
        X = np.eye(lay["n"], dtype=complex if isinstance(gain, complex) else float)
        return self._propagate(X, lay, len(self._period()), break_at, gain)

    def response(self, steps: int, **initial) -> dict:
        """The linear loop flown ``steps`` calls from ``initial`` plant states (e.g. ``om=0.01``, a
        rate kick) with everything else 0: ``{plant state: (steps,) array}`` after each call."""
        lay = self._layout({})
        X = np.zeros((lay["n"], 1))
        for k, v in initial.items():
            X[lay[k], 0] = v
        out = {k: np.zeros(steps) for k in _PLANT[self.kind]}

        def record(X, j):
            for k in out:
                out[k][j] = X[lay[k], 0]
        self._propagate(X, lay, steps, "attitude", 1.0, record)
        return out

    def _propagate(self, X, lay, steps, break_at, gain, record=None):
        Phi, Gam, no_lag = self._plant_maps()
        idx = [lay[k] for k in _PLANT[self.kind]]
        moved = idx[:-1] if no_lag else idx
        period = self._period()
        for k in range(steps):
            pos_tick = period[k % len(period)]
            meas = {}
            for grp in self._groups():
                meas.update(self._meas(X, lay, grp))
            cmd = self._tick(X, lay, k % len(period), pos_tick, meas, gain if break_at == "position" else 1.0)
            u = gain * cmd if break_at == "attitude" else cmd
            for start, length, keys in lay["buf"].values():
                if length:
                    m = len(keys)
                    X[start + m:start + m * length] = X[start:start + m * (length - 1)].copy()
                    for j, key in enumerate(keys):
                        X[start + j] = X[lay[key]]
            X[moved] = Phi @ X[moved] + Gam @ u[None, :]
            if no_lag:
                X[idx[-1]] = u
            if record is not None:
                record(X, k)
        return X

    def stable(self) -> bool:
        return spectral_radius(self.monodromy()) < _STABLE

    def margins(self, break_at: str, *, max_delay_s: float = _MAX_DELAY_S):
        """:class:`~pregme.control.margins.Margins` at ``break_at`` (``"attitude"`` or ``"position"``)."""
        group = "position" if break_at == "position" else "attitude"
        return loop_margins(lambda gain, delay: self.monodromy(break_at, gain, {group: delay} if delay else None),
                            base_step_s=self.base_step_s, max_delay_s=max_delay_s)

    @staticmethod
    def _lowpass(X, lay, prefix, x, coeffs):
        """One sample of the 2nd-order low-pass with states ``<prefix>x1, x2, y1, y2``; returns y."""
        if coeffs is None:  # disabled: the output is the input; the unused rows kept out of the spectrum
            for s in ("x1", "x2", "y2"):
                X[lay[prefix + s]] = 0.0
            X[lay[prefix + "y1"]] = x
            return x
        b0, b1, b2, a1, a2 = coeffs
        x1, x2, y1, y2 = (X[lay[prefix + s]].copy() for s in ("x1", "x2", "y1", "y2"))
        y = b0 * x + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2
        X[lay[prefix + "x2"]] = x1
        X[lay[prefix + "x1"]] = x
        X[lay[prefix + "y2"]] = y1
        X[lay[prefix + "y1"]] = y
        return y


_LP = ("x1", "x2", "y1", "y2")


@dataclass(frozen=True)
class Px4AxisModel(_Loop):
    """One linearised axis of the PX4 cascade (module docstring). Gains in the core's SI units:
    ``pos_p`` 1/s, ``vel_p`` 1/s, ``vel_i`` 1/s², ``vel_d`` 1, ``att_p`` 1/s, rate ``rate_p``,
    ``rate_i``, ``rate_d`` per rad/s (normalised torque), ``b`` rad/s² per unit torque; ``k_z`` the
    vertical acceleration per unit of the velocity PID's output."""

    att_rate_hz: float = 250.0
    pos_p: float = 0.95
    vel_p: float = 1.8
    vel_i: float = 0.4
    vel_d: float = 0.2
    vel_deriv_cutoff_hz: float = 5.0
    att_p: float = 6.5
    rate_p: float = 0.15
    rate_i: float = 0.2
    rate_d: float = 0.003
    b: float = 100.0
    k_z: float = 1.0
    gyro_cutoff_hz: float = 40.0
    dgyro_cutoff_hz: float = 30.0

    CTRL = {"horizontal": ("vint", "vprev", "vdot", "thd", "wsp", "rint", "gprev")
            + tuple("g" + s for s in _LP) + tuple("d" + s for s in _LP),
            "vertical": ("vint", "vprev", "vdot", "acc"),
            "yaw": ("wsp", "rint", "gprev") + tuple("g" + s for s in _LP) + tuple("d" + s for s in _LP)}
    GROUPS = {"horizontal": {"position": ("p", "v"), "attitude": ("th", "om")},
              "vertical": {"position": ("p", "v")},
              "yaw": {"attitude": ("th", "om")}}

    def _att_every(self) -> int:
        return max(1, math.ceil(self.rate_hz / self.att_rate_hz - 0.5 - 1e-9))

    def _period(self) -> list[bool]:
        pos = _position_ticks(self.position_hz, self.rate_hz)
        n_att = self._att_every()
        n = len(pos) * n_att // math.gcd(len(pos), n_att)
        return [pos[j % len(pos)] for j in range(n)]

    def _dt_pos(self, k: int) -> float:
        """The interval a position tick at call k closes: back to the previous one (cyclically)."""
        period = self._period()
        j = 1
        while not period[(k - j) % len(period)]:
            j += 1
        return j * self.base_step_s

    def _position(self, X, lay, k, pos_tick, meas, gain):
        """The position loop on a position tick: updates the held output row; returns it."""
        if not pos_tick:
            return None
        dt_p = self._dt_pos(k)
        p, v = meas["p"], meas["v"]
        bb = 2 * math.pi * self.vel_deriv_cutoff_hz * dt_p
        a = bb / (1 + bb)
        raw = (v - X[lay["vprev"]]) / dt_p
        X[lay["vprev"]] = v
        X[lay["vdot"]] = a * raw + (1 - a) * X[lay["vdot"]] if a > 0 else 0.0  # no filter: PX4's stays 0
        err = self.pos_p * (-p) - v
        acc = self.vel_p * err + X[lay["vint"]] - self.vel_d * X[lay["vdot"]]
        X[lay["vint"]] = X[lay["vint"]] + self.vel_i * err * dt_p
        return gain * acc

    def _tick(self, X, lay, k, pos_tick, meas, pos_gain):
        if self.kind == "vertical":
            acc = self._position(X, lay, k, pos_tick, meas, pos_gain)
            if acc is not None:
                X[lay["acc"]] = acc
            return self.k_z * X[lay["acc"]]
        if self.kind == "horizontal":
            acc = self._position(X, lay, k, pos_tick, meas, pos_gain)
            if acc is not None:
                X[lay["thd"]] = acc / PX4_G
            thd = X[lay["thd"]]
        else:
            thd = 0.0
        th, om = meas["th"], meas["om"]
        if k % self._att_every() == 0:
            X[lay["wsp"]] = self.att_p * (thd - th)
        dt = self.base_step_s
        fs = self.rate_hz
        om_f = self._lowpass(X, lay, "g", om, _lowpass2_coeffs(fs, self.gyro_cutoff_hz))
        dom = self._lowpass(X, lay, "d", (om - X[lay["gprev"]]) / dt, _lowpass2_coeffs(fs, self.dgyro_cutoff_hz))
        X[lay["gprev"]] = om
        e = X[lay["wsp"]] - om_f
        u = self.rate_p * e + X[lay["rint"]] - self.rate_d * dom
        X[lay["rint"]] = X[lay["rint"]] + self.rate_i * e * dt
        return self.b * u


@dataclass(frozen=True)
class IndiAxisModel(_Loop):
    """One linearised axis of INDI (module docstring). ``k_att`` K_η (1/s²), ``k_rate`` K_Ω (1/s),
    ``k_pos`` K_p, ``k_vel`` K_v (1/s), ``model_tau_s`` the actuator model's time constant."""

    k_att: float = 39.0
    k_rate: float = 10.0
    k_pos: float = 0.87
    k_vel: float = 2.8
    filter_cutoff_hz: float = 10.0
    model_tau_s: float = 0.05

    CTRL = {"horizontal": ("ph", "vh", "ym", "wprev") + tuple("w" + s for s in _LP) + tuple("u" + s for s in _LP),
            "vertical": ("ph", "vh", "ym") + tuple("u" + s for s in _LP) + tuple("z" + s for s in _LP),
            "yaw": ("ym", "wprev") + tuple("w" + s for s in _LP) + tuple("u" + s for s in _LP)}
    GROUPS = {"horizontal": {"position": ("p", "v"), "attitude": ("th", "om")},
              "vertical": {"position": ("p", "v"), "attitude": ("a",)},
              "yaw": {"attitude": ("th", "om")}}

    def _period(self) -> list[bool]:
        return _position_ticks(self.position_hz, self.rate_hz)

    def _tick(self, X, lay, k, pos_tick, meas, pos_gain):
        H = _lowpass2_coeffs(self.rate_hz, self.filter_cutoff_hz)
        if self.kind != "yaw" and pos_tick:  # the outer loop reads the newest sample, held in between
            X[lay["ph"]] = meas["p"]
            X[lay["vh"]] = meas["v"]
        a_c = None
        if self.kind != "yaw":
            a_c = pos_gain * (self.k_vel * (self.k_pos * (-X[lay["ph"]]) - X[lay["vh"]]))
        # the filtered actuator model, before this call's update (u_f = H[u_a] up to the last call)
        y_f = X[lay["uy1"]].copy() if H is not None else X[lay["ym"]].copy()
        if self.kind == "vertical":
            a_f = self._lowpass(X, lay, "z", meas["a"], H)
            cmd = y_f + a_c - a_f
        else:
            thd = a_c / self.gravity if self.kind == "horizontal" else 0.0
            th, om = meas["th"], meas["om"]
            om_f = self._lowpass(X, lay, "w", om, H)
            dom = (om_f - X[lay["wprev"]]) * self.rate_hz
            X[lay["wprev"]] = om_f
            nu = self.k_att * (thd - th) - self.k_rate * om
            cmd = y_f + nu - dom
        alpha = 1.0 - math.exp(-self.base_step_s / self.model_tau_s)
        X[lay["ym"]] = X[lay["ym"]] + alpha * (cmd - X[lay["ym"]])
        self._lowpass(X, lay, "u", X[lay["ym"]].copy(), H)
        return cmd


# ------------------------------------------------------------------------------------------------
# A controller's options on a vehicle


def _plant_numbers(vehicle, timing: Timing):
    from pregme.control.config import _scalar
    t = timing.validated()
    tau_v = _scalar("vehicle.motor_time_constant_s", vehicle.motor_time_constant_s, low=0.0, low_inclusive=True)
    g = _scalar("vehicle.gravity_mps2", vehicle.gravity_mps2, low=0.0)
    return t, (tau_v if t.motor_tau_s is None else t.motor_tau_s), tau_v, g


def px4_axis_models(vehicle, timing: Timing = Timing(), **options) -> dict[str, Px4AxisModel]:
    """The four linearised models of the PX4 cascade built with ``options`` (those of
    :func:`pregme.controllers.px4.make_px4`) for ``vehicle``."""
    from pregme.controllers.base import hover_command, motor_thrust_slope_N
    from pregme.controllers.px4 import control_effectiveness, px4_cascade_params

    p = px4_cascade_params(vehicle, **options)
    t, tau, _, g = _plant_numbers(vehicle, timing)
    b = control_effectiveness(vehicle)
    hover = float(p.position.hover_thrust)
    slope = float(motor_thrust_slope_N(hover, vehicle))
    k_z = vehicle.n_rotors * slope * hover / (float(vehicle.mass_total_kg) * PX4_G)
    pos, att, rate = p.position, p.attitude, p.rate
    common = dict(rate_hz=float(p.rate_loop_hz), position_hz=t.position_hz, motor_tau_s=tau, delay_s=t.delay_s,
                  gravity=g, att_rate_hz=float(p.att_rate_hz), gyro_cutoff_hz=float(p.gyro_cutoff_hz),
                  dgyro_cutoff_hz=float(p.dgyro_cutoff_hz), vel_deriv_cutoff_hz=float(p.vel_deriv_cutoff_hz))

    def lateral(i_pos, i_att):
        return dict(pos_p=float(pos.pos_p[i_pos]), vel_p=float(pos.vel_p[i_pos]), vel_i=float(pos.vel_i[i_pos]),
                    vel_d=float(pos.vel_d[i_pos]), att_p=float(att.gain[i_att]), rate_p=float(rate.p[i_att]),
                    rate_i=float(rate.i[i_att]), rate_d=float(rate.d[i_att]), b=float(b[i_att]))

    return {
        "horizontal_x": Px4AxisModel("horizontal", **common, **lateral(0, 1)),  # x with pitch
        "horizontal_y": Px4AxisModel("horizontal", **common, **lateral(1, 0)),  # y with roll
        "vertical": Px4AxisModel("vertical", **common, pos_p=float(pos.pos_p[2]), vel_p=float(pos.vel_p[2]),
                                 vel_i=float(pos.vel_i[2]), vel_d=float(pos.vel_d[2]), k_z=k_z),
        "yaw": Px4AxisModel("yaw", **common, att_p=float(att.gain[2]), rate_p=float(rate.p[2]),
                            rate_i=float(rate.i[2]), rate_d=float(rate.d[2]), b=float(b[2])),
    }


def indi_axis_models(vehicle, timing: Timing = Timing(), **options) -> dict[str, IndiAxisModel]:
    """The four linearised models of INDI built with ``options`` (those of
    :func:`pregme.controllers.indi.make_indi`) for ``vehicle``."""
    from pregme.controllers.indi import indi_params

    p, rate_hz = indi_params(vehicle, **options)
    t, tau, _, g = _plant_numbers(vehicle, timing)
    common = dict(rate_hz=float(rate_hz), position_hz=t.position_hz, motor_tau_s=tau, delay_s=t.delay_s, gravity=g,
                  filter_cutoff_hz=float(p.filter_cutoff_hz), model_tau_s=float(p.motor_time_constant))
    ka, kr, kp, kv = (np.asarray(x, dtype=float) for x in (p.k_att, p.k_rate, p.k_pos, p.k_vel))
    return {
        "horizontal_x": IndiAxisModel("horizontal", **common, k_att=ka[1], k_rate=kr[1], k_pos=kp[0], k_vel=kv[0]),
        "horizontal_y": IndiAxisModel("horizontal", **common, k_att=ka[0], k_rate=kr[0], k_pos=kp[1], k_vel=kv[1]),
        "vertical": IndiAxisModel("vertical", **common, k_pos=kp[2], k_vel=kv[2]),
        "yaw": IndiAxisModel("yaw", **common, k_att=ka[2], k_rate=kr[2]),
    }


def peer_axis_models(controller: str, vehicle, timing: Timing = Timing(), **options) -> dict:
    if controller == "px4":
        return px4_axis_models(vehicle, timing, **options)
    if controller == "indi":
        return indi_axis_models(vehicle, timing, **options)
    raise ConfigError(f"controller={controller!r} has no peer margin model; valid: {', '.join(PEERS)}")


def analyse_peer_margins(controller: str, vehicle, timing: Timing = Timing(), *,
                         thresholds=DEFAULT_THRESHOLDS, max_delay_s: float = _MAX_DELAY_S,
                         stop_at_first_failure: bool = False, **options) -> MarginReport:
    """Margins of every loop and axis (:data:`~pregme.control.margins.LOOPS`) of ``controller``
    ("px4" or "indi") built with ``options`` on ``vehicle`` at ``timing``; a
    :class:`~pregme.control.margins.MarginReport` as for the PreGME family."""
    from pregme.control.config import _vec3
    thr = _vec3("thresholds", thresholds, low=0.0, low_inclusive=True)
    models = peer_axis_models(controller, vehicle, timing, **options)
    rows = []
    for loop, axis, model, brk in LOOPS:
        rows.append(LoopMargin(loop, axis, models[model].margins(brk, max_delay_s=max_delay_s), thr))
        if stop_at_first_failure and not rows[-1].ok:
            break
    m0 = models["yaw"]
    model_tau = m0.model_tau_s if isinstance(m0, IndiAxisModel) else 0.0
    return MarginReport(controller, timing.validated(), m0.motor_tau_s, model_tau, tuple(rows))


def peer_is_stable(controller: str, vehicle, timing: Timing = Timing(), **options) -> bool:
    """The linearised closed loop's verdict alone (all axes)."""
    return all(m.stable() for m in peer_axis_models(controller, vehicle, timing, **options).values())


def analyse_controller_margins(controller: str, vehicle, timing: Timing = Timing(), *,
                               stop_at_first_failure: bool = False, **options) -> MarginReport:
    """One margin analysis for every tunable controller: the peers here, the PreGME family (any
    controller whose adapter carries a ``config``) by :func:`pregme.control.margins.analyse_margins`
    on the configuration its factory builds from ``options``."""
    if controller in PEERS:
        return analyse_peer_margins(controller, vehicle, timing, stop_at_first_failure=stop_at_first_failure,
                                    **options)
    from pregme.control.margins import analyse_margins
    from pregme.controllers.registry import make_controller
    config = getattr(make_controller(controller, vehicle, **options), "config", None)
    if config is None:
        raise ConfigError(f"controller={controller!r} has no margin analysis; valid: the PreGME family, "
                          f"{', '.join(PEERS)}")
    return analyse_margins(config, vehicle, timing, stop_at_first_failure=stop_at_first_failure)

"""A plant that is not the MuJoCo simulator: one rigid body with N lagged rotors, exact state.

For checking a controller on a model other than ours (the parameter checker's cross-validation,
model-error tolerance): the vehicle's total mass and base inertia, its rotor geometry, thrust
limits and drag-torque coefficient, a first-order lag per rotor (exact update), gravity; no arm,
no aerodynamics, no noise. Conventions as everywhere (world NED, body FRD, Hamilton scalar-first
``q_WB``, SI units).

Dynamics: ``p' = v``, ``m v' = m g n + R F_B + f_ext``, ``F_B = (0, 0, −Σf_i)``,
``I ω' = τ − ω×Iω + τ_ext``, ``τ = Σ (r_i − c) × (0, 0, −f_i) + spin_i κ f_i n``, ``q' = ½ q ⊗ (0, ω)``
with ``c`` the centre-of-mass offset from the point the rotor positions are measured from; tilted
rotors (``VehicleInfo.rotor_axis_B``, unit axes ``a_i``): ``F_B = Σ a_i f_i``,
``τ = Σ (r_i − c) × a_i f_i − spin_i κ f_i a_i``.
Integration: classical RK4 on (p, v, q, ω) per physics step with the rotor thrusts at their exact
mean over the step (``f' = (f_cmd − f)/τ_m``, command held).

:func:`fly` runs a controller from the registry on it: attitude loop at ``attitude_hz``, position
loop on a new sample at ``position_hz`` (``mocap_new`` as the simulator sets it), exact state
delayed by ``delay_s``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from pregme.controllers.base import Reference, SensorData
from pregme.vehicle import VehicleInfo
from pregme.errors import ConfigError

_N = np.array([0.0, 0.0, 1.0])


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product, scalar-first."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def quat_to_rot(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (body to world) of a unit quaternion, scalar-first."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


@functools.lru_cache(maxsize=None)
def vehicle_info(name: str = "paper") -> VehicleInfo:
    """The nominal numbers the simulator hands controllers for vehicle ``name`` (read once from
    the compiled MuJoCo model; the rigid body itself does not use MuJoCo)."""
    from pregme.sim.plant import Plant
    return Plant(vehicle=name).vehicle_info


@dataclass
class RigidBodyState:
    p_W: np.ndarray
    v_W: np.ndarray
    q_WB: np.ndarray
    omega_B: np.ndarray
    f_B: np.ndarray = field(default_factory=lambda: np.zeros(3))  # specific force, FRD, m/s² (the accelerometer)


class RigidBodyPlant:
    """A rigid body with the vehicle's mass, inertia and rotors (see the module docstring).

    Parameters
    ----------
    vehicle : VehicleInfo
        The numbers (the controller may be told different ones: that is the model error).
    motor_tau_s : float or None
        Rotor lag, s, >= 0 (None: the vehicle's).
    inertia_scale : float
        The true inertia is ``inertia_scale · vehicle.inertia_base_B``, > 0.
    com_offset_B : (3,)
        True centre of mass relative to the vehicle's (FRD, m): rotors act about it.
    physics_dt : float
        Integration step, s, > 0.
    """

    def __init__(self, vehicle: VehicleInfo, *, motor_tau_s: float | None = None, inertia_scale: float = 1.0,
                 com_offset_B=(0.0, 0.0, 0.0), physics_dt: float = 0.001):
        from pregme.control.config import _scalar, _vec3
        self.vehicle = vehicle
        self.mass = float(vehicle.mass_total_kg)
        self.g = float(vehicle.gravity_mps2)
        self.tau_m = float(vehicle.motor_time_constant_s if motor_tau_s is None else
                           _scalar("motor_tau_s", motor_tau_s, low=0.0, high=1.0, low_inclusive=True))
        self.inertia = _scalar("inertia_scale", inertia_scale, low=0.0, high=100.0) * np.asarray(
            vehicle.inertia_base_B, dtype=float)
        self.inertia_inv = np.linalg.inv(self.inertia)
        self._I, self._Iinv = self.inertia.tolist(), self.inertia_inv.tolist()
        com = np.asarray(_vec3("com_offset_B", com_offset_B, low=-1.0, high=1.0), dtype=float)
        self.physics_dt = _scalar("physics_dt", physics_dt, low=0.0, high=0.1)
        r = np.asarray(vehicle.rotor_pos_B, dtype=float) - com
        spin = np.asarray(vehicle.rotor_spin, dtype=float)
        # torque per unit rotor thrust: r_i × (−n) + spin_i κ n (tilted: r_i × a_i − spin_i κ a_i), one column per rotor
        kappa = vehicle.yaw_moment_coeff_m
        self.axes = None if vehicle.rotor_axis_B is None else np.asarray(vehicle.rotor_axis_B, dtype=float)
        if self.axes is None:
            self.torque_map = np.stack([np.cross(ri, -_N) + s * kappa * _N for ri, s in zip(r, spin)], axis=1)
        else:
            self.torque_map = np.stack([np.cross(ri, a) - s * kappa * a for ri, a, s in zip(r, self.axes, spin)], axis=1)
        self.n_rotors = len(r)
        self.f_lo, self.f_hi = float(vehicle.thrust_min_N), float(vehicle.thrust_max_N)
        self.reset()

    def reset(self, p_W=(0.0, 0.0, -2.0), q_WB=(1.0, 0.0, 0.0, 0.0), omega_B=(0.0, 0.0, 0.0)) -> None:
        """At rest at ``p_W`` with the rotors at hover thrust."""
        q = np.asarray(q_WB, dtype=float)
        self.state = RigidBodyState(np.asarray(p_W, dtype=float).copy(), np.zeros(3), q / np.linalg.norm(q),
                                    np.asarray(omega_B, dtype=float).copy(), np.array([0.0, 0.0, -self.g]))
        lift = float(self.n_rotors) if self.axes is None else float(-self.axes[:, 2].sum())
        self.rotor_thrust = np.full(self.n_rotors, self.mass * self.g / lift)
        self.t = 0.0

    def _deriv(self, y, fsum: float, tau: tuple, force_W: tuple, side: tuple | None = None) -> list:
        """d/dt of (p, v, q, ω) as a list; plain floats (numpy is slow on 3-vectors). ``fsum``: the
        rotors' thrust along −z_B; ``side``: tilted rotors' force along x_B, y_B (None: none)."""
        _, _, _, vx, vy, vz, w, x, yq, z, wx, wy, wz = y
        nq = math.sqrt(w * w + x * x + yq * yq + z * z)
        w, x, yq, z = w / nq, x / nq, yq / nq, z / nq
        # third column of R times −Σf: the thrust along −z_B in the world
        r13, r23, r33 = 2 * (x * z + w * yq), 2 * (yq * z - w * x), 1 - 2 * (x * x + yq * yq)
        m = self.mass
        ax = (-fsum * r13 + force_W[0]) / m
        ay = (-fsum * r23 + force_W[1]) / m
        az = self.g + (-fsum * r33 + force_W[2]) / m
        if side is not None:  # R's first two columns times the side force
            fx, fy = side
            ax += (fx * (1 - 2 * (yq * yq + z * z)) + fy * 2 * (x * yq - w * z)) / m
            ay += (fx * 2 * (x * yq + w * z) + fy * (1 - 2 * (x * x + z * z))) / m
            az += (fx * 2 * (x * z - w * yq) + fy * 2 * (yq * z + w * x)) / m
        I = self._I
        Iw0 = I[0][0] * wx + I[0][1] * wy + I[0][2] * wz
        Iw1 = I[1][0] * wx + I[1][1] * wy + I[1][2] * wz
        Iw2 = I[2][0] * wx + I[2][1] * wy + I[2][2] * wz
        t0 = tau[0] - (wy * Iw2 - wz * Iw1)
        t1 = tau[1] - (wz * Iw0 - wx * Iw2)
        t2 = tau[2] - (wx * Iw1 - wy * Iw0)
        J = self._Iinv
        dw0 = J[0][0] * t0 + J[0][1] * t1 + J[0][2] * t2
        dw1 = J[1][0] * t0 + J[1][1] * t1 + J[1][2] * t2
        dw2 = J[2][0] * t0 + J[2][1] * t1 + J[2][2] * t2
        qd = (0.5 * (-x * wx - yq * wy - z * wz), 0.5 * (w * wx + yq * wz - z * wy),
              0.5 * (w * wy - x * wz + z * wx), 0.5 * (w * wz + x * wy - yq * wx))
        return [vx, vy, vz, ax, ay, az, qd[0], qd[1], qd[2], qd[3], dw0, dw1, dw2]

    def step(self, rotor_cmd_N, duration_s: float, *, force_W=(0.0, 0.0, 0.0), torque_B=(0.0, 0.0, 0.0)) -> None:
        """Advance ``duration_s`` with the rotor commands held (clipped to the limits)."""
        cmd = np.clip(np.asarray(rotor_cmd_N, dtype=float), self.f_lo, self.f_hi)
        fW, tB = np.asarray(force_W, dtype=float), np.asarray(torque_B, dtype=float)
        n = max(1, int(round(duration_s / self.physics_dt)))
        h = duration_s / n
        s = self.state
        y = [*s.p_W.tolist(), *s.v_W.tolist(), *s.q_WB.tolist(), *s.omega_B.tolist()]
        fw = tuple(fW.tolist())
        for _ in range(n):
            if self.tau_m > 0:
                a = math.exp(-h / self.tau_m)
                gap = self.rotor_thrust - cmd
                f_mean = cmd + gap * (self.tau_m / h) * (1.0 - a)
                self.rotor_thrust = cmd + a * gap
            else:
                f_mean = self.rotor_thrust = cmd
            tau = tuple((self.torque_map @ f_mean + tB).tolist())
            if self.axes is None:
                fsum, side = float(f_mean.sum()), None
            else:
                F = self.axes.T @ f_mean
                fsum, side = float(-F[2]), (float(F[0]), float(F[1]))
            k1 = self._deriv(y, fsum, tau, fw, side)
            k2 = self._deriv([a + 0.5 * h * b for a, b in zip(y, k1)], fsum, tau, fw, side)
            k3 = self._deriv([a + 0.5 * h * b for a, b in zip(y, k2)], fsum, tau, fw, side)
            k4 = self._deriv([a + h * b for a, b in zip(y, k3)], fsum, tau, fw, side)
            y = [a + (h / 6.0) * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4)]
            nq = math.sqrt(sum(v * v for v in y[6:10]))
            y[6:10] = [v / nq for v in y[6:10]]
        y = np.array(y)
        self.t += duration_s
        # the accelerometer at the end of the step: rotor thrust along -z_B and the external force, per unit mass
        F_B = (np.array([0.0, 0.0, -float(self.rotor_thrust.sum())]) if self.axes is None
               else self.axes.T @ self.rotor_thrust)
        f_B = (F_B + quat_to_rot(y[6:10]).T @ fW) / self.mass
        self.state = RigidBodyState(y[0:3].copy(), y[3:6].copy(), y[6:10].copy(), y[10:13].copy(), f_B)


@dataclass
class RigidBodyFlight:
    """The result of :func:`fly`, one row per attitude tick (arrays), and its verdicts."""

    t: np.ndarray
    p_W: np.ndarray            # (n, 3) true position
    p_err: np.ndarray          # (n, 3) p − p_d
    q_err_v: np.ndarray        # (n, 3) the controller's attitude error q̃_v
    rho_p: np.ndarray          # (n, 3)
    beta_p: np.ndarray         # (n, 3)
    rho_q: np.ndarray          # (n, 3)
    beta_q: np.ndarray         # (n, 3)
    rotor_cmd: np.ndarray      # (n, N)
    diverged: bool             # tilt beyond 80°, |p − p_d| beyond 10 m, or a non-finite state
    info: dict = field(default_factory=dict)
    attitude: np.ndarray | None = None   # (n, 3) true 2·q_v of q_WB (≈ roll, pitch, yaw for small angles), rad

    def peak(self, x: np.ndarray, t0: float, t1: float) -> float:
        m = (self.t >= t0) & (self.t < t1)
        return float(np.max(np.abs(x[m]))) if np.any(m) else math.nan

    def envelope_violation(self, t0: float = 0.0, loop: str = "position") -> float:
        """Fraction of ticks from ``t0`` on where some |error_i| >= ρ_i (position: p − p_d; attitude: q̃_v)."""
        m = self.t >= t0
        err, rho = (self.p_err, self.rho_p) if loop == "position" else (self.q_err_v, self.rho_q)
        return float(np.mean(np.any(np.abs(err[m]) >= rho[m], axis=1))) if np.any(m) else 0.0


def fly(controller: str, vehicle: VehicleInfo, *, duration_s: float = 4.0, attitude_hz: float = 250.0,
        position_hz: float = 100.0, delay_s: float = 0.0, motor_tau_s: float | None = None,
        inertia_scale: float = 1.0, com_offset_B=(0.0, 0.0, 0.0), step_W=(0.0, 0.0, 0.0), step_at_s: float = 0.5,
        torque_step_B=(0.0, 0.0, 0.0), torque_at_s: float = 0.0, force_step_W=(0.0, 0.0, 0.0),
        initial_omega_B=(0.0, 0.0, 0.0), hold_position: bool = False,
        physics_dt: float = 0.001, controller_vehicle: VehicleInfo | None = None, **options) -> RigidBodyFlight:
    """Fly registry controller ``controller`` (e.g. ``"pregme-checked"``; ``options`` go to its
    factory) on a :class:`RigidBodyPlant` of ``vehicle`` from hover at (0, 0, −2) m.

    The setpoint steps by ``step_W`` (m, NED) at ``step_at_s`` (a new manoeuvre); a constant body
    torque ``torque_step_B`` (N·m) and world force ``force_step_W`` (N) act from ``torque_at_s``;
    ``initial_omega_B`` (rad/s) kicks the start. ``hold_position``: position and velocity are held
    between the ``position_hz`` samples (as the simulator's motion capture; default: exact at every
    tick, which only a controller that reads them between samples can tell). The accelerometer reads
    the true specific force (``RigidBodyState.f_B``). The controller is told
    ``controller_vehicle`` (default ``vehicle``); the plant's lag, inertia and centre of mass may
    differ (``motor_tau_s``, ``inertia_scale``, ``com_offset_B``). Stops early (``diverged``) when
    the tilt passes 80°, the position error 10 m, or a state is not finite.
    """
    from pregme.control.config import _scalar
    from pregme.controllers.registry import make_controller

    att = _scalar("attitude_hz", attitude_hz, low=0.0, high=10000.0)
    pos = _scalar("position_hz", position_hz, low=0.0, high=att, high_inclusive=True)
    delay = _scalar("delay_s", delay_s, low=0.0, high=1.0, low_inclusive=True)
    plant = RigidBodyPlant(vehicle, motor_tau_s=motor_tau_s, inertia_scale=inertia_scale,
                           com_offset_B=com_offset_B, physics_dt=physics_dt)
    plant.reset(omega_B=initial_omega_B)
    ctrl = make_controller(controller, controller_vehicle or vehicle, rate_hz=att, **options)
    dt = 1.0 / att
    n = int(round(duration_s / dt))
    nd = int(round(delay / dt))
    p0 = plant.state.p_W.copy()
    step = np.asarray(step_W, dtype=float)
    history: list[RigidBodyState] = []
    rows = {k: np.full((n, 3), np.nan) for k in ("p_W", "p_err", "q_err_v", "rho_p", "beta_p", "rho_q", "beta_q")}
    rotor = np.full((n, plant.n_rotors), np.nan)
    n_joints = len((controller_vehicle or vehicle).arm_joint_names)
    attitude = np.full((n, 3), np.nan)
    held = None
    t_arr = np.arange(n) * dt
    diverged = False
    last_sample = -1
    stepped = False
    k_last = n
    for k in range(n):
        t = k * dt
        history.append(plant.state)
        s = history[max(0, len(history) - 1 - nd)]
        if len(history) > nd + 1:
            history.pop(0)
        sample = math.floor(t * pos + 1e-9)
        new = sample != last_sample
        last_sample = sample
        if new or held is None:
            held = s
        p_d = p0 + (step if t >= step_at_s else 0.0)
        new_manoeuvre = t >= step_at_s and not stepped and np.any(step != 0)
        stepped = stepped or t >= step_at_s
        pv = held if hold_position else s
        sensors = SensorData(t=t, p_W=pv.p_W, v_W=pv.v_W, q_WB=s.q_WB, omega_B=s.omega_B,
                             accel_B=s.f_B.copy(), joint_pos=np.zeros(n_joints), joint_vel=np.zeros(n_joints),
                             mocap_stamp=t, mocap_new=new)
        ref = Reference(p_W=p_d, new_manoeuvre=bool(new_manoeuvre))
        if k == 0:
            ctrl.reset(sensors, ref)
        cmd = ctrl.update(sensors, ref, dt)
        log = cmd.log
        rows["p_W"][k] = plant.state.p_W
        rows["p_err"][k] = plant.state.p_W - p_d
        for key in ("rho_p", "beta_p", "rho_q", "beta_q"):
            if key in log:
                rows[key][k] = log[key]
        if "q_err_v" in log:
            rows["q_err_v"][k] = log["q_err_v"]
        rotor[k] = cmd.rotor_thrust_N
        q = plant.state.q_WB
        attitude[k] = 2.0 * np.sign(q[0] or 1.0) * q[1:]
        on = t >= torque_at_s
        plant.step(cmd.rotor_thrust_N, dt, torque_B=np.asarray(torque_step_B, dtype=float) * on,
                   force_W=np.asarray(force_step_W, dtype=float) * on)
        st = plant.state
        tilt_cos = quat_to_rot(st.q_WB)[2, 2]
        if (not np.all(np.isfinite(np.concatenate([st.p_W, st.v_W, st.q_WB, st.omega_B])))
                or tilt_cos < math.cos(math.radians(80.0)) or np.linalg.norm(st.p_W - p_d) > 10.0):
            diverged = True
            k_last = k + 1
            break
    cut = slice(0, k_last)
    return RigidBodyFlight(t_arr[cut], rows["p_W"][cut], rows["p_err"][cut], rows["q_err_v"][cut],
                           rows["rho_p"][cut], rows["beta_p"][cut], rows["rho_q"][cut], rows["beta_q"][cut],
                           rotor[cut], diverged,
                           {"controller": controller, "motor_tau_s": plant.tau_m, "attitude_hz": att,
                            "position_hz": pos, "delay_s": delay}, attitude[cut])


def simulated_stable(flight: RigidBodyFlight, *, decay: float = 0.9) -> bool:
    """The simulation's stability verdict after a transient perturbation (e.g. ``initial_omega_B``):
    not diverged, and the attitude error's peak over the last second at most ``decay`` times its
    peak over the second after the first (a growing or sustained oscillation, a saturated limit
    cycle included, fails; a decaying response passes)."""
    if flight.diverged:
        return False
    T = flight.t[-1]
    early = flight.peak(flight.q_err_v, 1.0, 2.0)
    late = flight.peak(flight.q_err_v, T - 1.0, T + 1.0)
    if not (math.isfinite(early) and math.isfinite(late)) or T < 2.9:
        raise ConfigError("duration_s: a stability verdict needs at least 3 s of flight by a controller that "
                          "logs q_err_v (the PreGME family)")
    return late <= decay * early or late < 1e-12


def kick_response_stable(flight: RigidBodyFlight, *, decay: float = 0.9, settled: float = 0.1) -> bool:
    """The simulation's stability verdict for any controller (it reads the true attitude, so a peer
    without an attitude-error log is judged too), after a transient perturbation at t = 0: not
    diverged, and the attitude's largest component peaks over the last second at most ``decay``
    times its peak over the second after the first, or at most ``settled`` times its peak over the
    first second. The second clause admits a response that has settled into a residual far below
    the kick's: the slow position modes of a stable cascade, and the sub-0.03° limit cycle of PX4's
    ``limitTilt`` corner case (a tilt below √FLT_EPSILON rad is turned towards x), which INDI's
    outer loop shares."""
    if flight.diverged:
        return False
    T = flight.t[-1]
    if flight.attitude is None or T < 2.9:
        raise ConfigError("duration_s: a stability verdict needs at least 3 s of flight")
    a = np.max(np.abs(flight.attitude), axis=1)

    def peak(t0, t1):
        m = (flight.t >= t0) & (flight.t < t1)
        return float(np.max(a[m]))

    first, early, late = peak(0.0, 1.0), peak(1.0, 2.0), peak(T - 1.0, T + 1.0)
    return late <= decay * early or late <= settled * first

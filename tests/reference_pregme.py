"""An independent numpy implementation of the PreGME controller equations (the test oracle).

Written from DESIGN.md ("The method"), not from the C++ core: the ESO's implicit step is solved
by bisection (the core uses Newton), β' and β'' are differentiated in another algebraic form,
the rotation→quaternion conversion uses the eigenvector of Bar-Itzhack's 4×4 matrix (the core
uses Shepperd's branches), Q⁻¹ is a numerical inverse, and the desaturation searches the yaw
scale by bisection. The discrete-time semantics are the core's (stated in controller.hpp):
the input of the last interval is the previous tick's allocation with the previous tick's
measured R and ω; the position loop runs on position ticks with the mean input over its
interval; R_d is differentiated by a first-order-filtered finite difference. The ESOs' input may
pass through the first-order motor lag (``tau``), and the position law's force vector through the
tilt/thrust limit (``sat``), written here in polar form. Not modelled: the feasible preset rate
and the attitude-envelope restart (manoeuvre restarts; tested in cpp/tests/limits_test.cpp).

Frames NED/FRD, quaternions scalar-first, SI units.
"""

from __future__ import annotations

import math

import numpy as np

E3 = np.array([0.0, 0.0, 1.0])


def g_fun(e, w, d, linear=False):
    """g(e) = (eᵉ+e⁻ᵉ)/(w(eᵉ+e⁻ᵉ)+d)·e; for |e| > 30 the d term is below 1e-12 relative."""
    e = np.asarray(e, dtype=float)
    if linear:
        return e / w
    big = np.abs(e) > 30.0
    safe = np.where(big, 0.0, e)
    ch = np.exp(safe) + np.exp(-safe)
    return np.where(big, e / w, ch / (w * ch + d) * safe)


def skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def vee(m):
    return 0.5 * np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])


def rot_from_quat(q):
    q = np.asarray(q, float) / np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def quat_from_rot(R):
    """Bar-Itzhack: the unit eigenvector of the largest eigenvalue of a symmetric 4×4 matrix."""
    K = np.array([
        [R[0, 0] - R[1, 1] - R[2, 2], R[1, 0] + R[0, 1], R[2, 0] + R[0, 2], R[2, 1] - R[1, 2]],
        [R[1, 0] + R[0, 1], R[1, 1] - R[0, 0] - R[2, 2], R[2, 1] + R[1, 2], R[0, 2] - R[2, 0]],
        [R[2, 0] + R[0, 2], R[2, 1] + R[1, 2], R[2, 2] - R[0, 0] - R[1, 1], R[1, 0] - R[0, 1]],
        [R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1], R[0, 0] + R[1, 1] + R[2, 2]],
    ]) / 3.0
    vals, vecs = np.linalg.eigh(K)
    x, y, z, w = vecs[:, np.argmax(vals)]
    q = np.array([w, x, y, z])
    return q if q[0] >= 0 else -q


def rotvec_from_rot(R):
    q = quat_from_rot(R)
    s = np.linalg.norm(q[1:])
    if s < 1e-12:
        return 2.0 * q[1:]
    return 2.0 * math.atan2(s, q[0]) * q[1:] / s


class Eso:
    """Three scalar ESOs, backward Euler solved by bisection."""

    def __init__(self, alpha, eps, w, d, linear=False):
        self.k = np.asarray(alpha, float) / np.asarray(eps, float)
        self.w, self.d, self.linear = w, d, linear
        self.h = np.zeros(3)
        self.dh = np.zeros(3)

    def reset(self, x):
        self.h = np.array(x, float)
        self.dh = np.zeros(3)

    def update(self, x, u, dt):
        e_minus = x - (self.h + dt * u)
        e = np.empty(3)
        for i in range(3):
            kappa = dt * self.k[i]
            lo, hi = sorted((0.0, e_minus[i]))
            for _ in range(70):  # halves |e⁻| to below 1e-21 of itself
                mid = 0.5 * (lo + hi)
                f = mid + kappa * float(g_fun(mid, self.w, self.d, self.linear)) - e_minus[i]
                lo, hi = (lo, mid) if f > 0 else (mid, hi)
            e[i] = 0.5 * (lo + hi)
        self.dh = (e_minus - e) / dt
        self.h = x - e


def preset(beta0, b, l, c, t):
    """β, β', β'' written as β = β0 E + (b/c)(E − E F)."""
    t = max(t, 0.0)
    E, F = np.exp(-l * t), np.exp(-c * t)
    beta = beta0 * E + (b / c) * (E - E * F)
    d1 = -l * beta0 * E + (b / c) * (-l * E + (l + c) * E * F)
    d2 = l * l * beta0 * E + (b / c) * (l * l * E - (l + c) ** 2 * E * F)
    return beta, d1, d2


def rho(rho0, rho_inf, l, t):
    return (rho0 - rho_inf) * np.exp(-l * max(t, 0.0)) + rho_inf


class Allocation:
    def __init__(self, pos, spin, km, fmin, fmax):
        self.B = np.vstack([np.ones(4), -pos[:, 1], pos[:, 0], spin * km])
        self.Binv = np.linalg.inv(self.B)
        self.fmin, self.fmax = fmin, fmax

    def allocate(self, T, tau):
        span = self.fmax - self.fmin
        f_rp = self.Binv[:, 1] * tau[0] + self.Binv[:, 2] * tau[1]
        f_y = self.Binv[:, 3] * tau[2]
        spread = lambda f: f.max() - f.min()  # noqa: E731
        if spread(f_rp + f_y) > span:
            if spread(f_rp) > span:
                f_rp = f_rp * span / spread(f_rp)
                f_y = 0 * f_y
            else:
                lo, hi = 0.0, 1.0
                for _ in range(100):
                    mid = 0.5 * (lo + hi)
                    lo, hi = (mid, hi) if spread(f_rp + mid * f_y) <= span else (lo, mid)
                f_y = lo * f_y
        f_tau = f_rp + f_y
        share = self.Binv[:, 0]
        t_lo = np.max((self.fmin - f_tau) / share)
        t_hi = np.min((self.fmax - f_tau) / share)
        f = np.clip(f_tau + np.clip(T, t_lo, t_hi) * share, self.fmin, self.fmax)
        wrench = self.B @ f
        return f, wrench[0], wrench[1:]


class ReferencePreGME:
    """The whole controller; ``params`` is a dict with the C++ ControllerParams' fields."""

    def __init__(self, P):
        self.P = P
        lin = P["gain"] == "linear"
        self.eso_v = Eso(P["pos"]["alpha"], P["pos"]["eps"], P["w"], P["d"], lin)
        self.eso_w = Eso(P["att"]["alpha"], P["att"]["eps"], P["w"], P["d"], lin)
        self.alloc = Allocation(P["rotor_pos"], P["spin"], P["km"], P["fmin"], P["fmax"])
        self.I = P["inertia"]
        self.Iinv = np.linalg.inv(self.I)

    def _desired(self, T_vec, yaw, fallback):
        T = np.linalg.norm(T_vec)
        b3 = fallback[:, 2] if T < self.P["min_thrust"] else T_vec / T
        a = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        c = np.cross(b3, a)
        b2 = c / np.linalg.norm(c)
        return np.column_stack([np.cross(b2, b3), b2, b3]), (0.0 if T < self.P["min_thrust"] else T)

    def _position(self, x, sp):
        P, pp = self.P, self.P["pos"]
        if P["preset"]:
            beta, bd, bdd = preset(self.beta0_p, self.b_p, pp["l"], pp["c"], self.t_p)
        else:
            beta = bd = bdd = np.zeros(3)
        z = (x["p"] - sp["p"]) - beta
        zd = (x["v"] - sp["v"]) - bd
        s = zd + pp["Lambda"] * z
        dh = self.eso_v.dh if P["eso"] else np.zeros(3)
        T_vec = P["m"] * (P["g"] * E3 + dh - sp["a"] - bdd + pp["Lambda"] * zd + pp["K"] * s)
        if P["sat"]:
            T_vec = limited_thrust(T_vec, P["tilt_max"], P["T_min"], P["T_max"])
        fallback = self.R_d if self.have_prev else rot_from_quat(x["q"])
        self.R_d, self.T = self._desired(T_vec, sp["yaw"], fallback)
        self.rho_p = rho(pp["rho0"], pp["rho_inf"], pp["l"], self.t_p)
        self.beta_p = beta

    def _attitude(self, x):
        P, pq = self.P, self.P["att"]
        if P["preset"]:
            beta, bd, bdd = preset(self.beta0_q, self.b_q, pq["l"], pq["c"], self.t_q)
        else:
            beta = bd = bdd = np.zeros(3)
        R = rot_from_quat(x["q"])
        w = x["w"]
        Rt = R.T @ self.R_d  # R̃ᵀ
        q = quat_from_rot(self.R_d.T @ R)
        q0, qv = q[0], q[1:]
        wt = w - Rt @ self.w_d
        Q = q0 * np.eye(3) + skew(qv)
        qv_dot = 0.5 * Q @ wt
        q0_dot = -0.5 * qv @ wt
        Q_dot = q0_dot * np.eye(3) + skew(qv_dot)
        Rt_dot = -skew(w) @ Rt + Rt @ skew(self.w_d)
        f = (0.5 * Q_dot @ wt - 0.5 * Q @ self.Iinv @ np.cross(w, self.I @ w)
             - 0.5 * Q @ Rt_dot @ self.w_d - 0.5 * Q @ Rt @ self.w_d_dot)
        z = qv - beta
        zd = qv_dot - bd
        s = zd + pq["Lambda"] * z
        dh = self.eso_w.dh if P["eso"] else np.zeros(3)
        Qg = max(q0, P["q0_min"]) * np.eye(3) + skew(qv)
        rhs = -f - 0.5 * Q @ dh + bdd - pq["Lambda"] * zd - pq["K"] * s
        tau = 2.0 * self.I @ np.linalg.solve(Qg, rhs)
        self.f_cmd, self.T_ach, self.tau_ach = self.alloc.allocate(self.T, tau)
        self.b3_prev = R[:, 2].copy()
        self.w_prev = w.copy()
        self.q_err = q
        self.rho_q = rho(pq["rho0"], pq["rho_inf"], pq["l"], self.t_q)
        self.beta_q = beta

    def reset(self, x, sp):
        P = self.P
        self.eso_v.reset(x["v"])
        self.eso_w.reset(x["w"])
        self.u_int = np.zeros(3)
        self.t_int = 0.0
        self.w_d = np.zeros(3)
        self.w_d_dot = np.zeros(3)
        self.have_prev = False
        self.R_d = np.eye(3)
        self.t_p = self.t_q = 0.0
        self.beta0_p = x["p"] - sp["p"]
        self.b_p = P["pos"]["l"] * self.beta0_p + (x["v"] - sp["v"])
        self._position(x, sp)
        R = rot_from_quat(x["q"])
        q = quat_from_rot(self.R_d.T @ R)
        Q = q[0] * np.eye(3) + skew(q[1:])
        self.beta0_q = q[1:]
        self.b_q = P["att"]["l"] * q[1:] + 0.5 * Q @ (x["w"] - (R.T @ self.R_d) @ np.zeros(3))
        self._attitude(x)
        self.f_applied = np.full(4, P["m"] * P["g"] / 4.0)  # hovering: the rotors at hover thrust

    def update(self, x, sp, dt, position_tick):
        P = self.P
        f = self.f_cmd
        if P["tau"] > 0:  # mean over the interval of f_cmd + (f0 − f_cmd) e^{−t/τ}
            decay = math.exp(-dt / P["tau"])
            f0 = self.f_applied
            f = self.f_cmd + (f0 - self.f_cmd) * P["tau"] * (1.0 - decay) / dt
            self.f_applied = self.f_cmd + (f0 - self.f_cmd) * decay
        wrench = self.alloc.B @ f
        u_v = P["g"] * E3 - wrench[0] / P["m"] * self.b3_prev
        u_w = self.Iinv @ (wrench[1:] - np.cross(self.w_prev, self.I @ self.w_prev))
        self.u_int = self.u_int + u_v * dt
        self.t_int += dt
        self.t_q += dt
        self.eso_w.update(x["w"], u_w, dt)
        if position_tick:
            self.t_p += self.t_int
            self.eso_v.update(x["v"], self.u_int / self.t_int, self.t_int)
            dt_p = self.t_int
            self.u_int = np.zeros(3)
            self.t_int = 0.0
            R_d_old = self.R_d
            self._position(x, sp)
            if self.have_prev:
                raw = rotvec_from_rot(R_d_old.T @ self.R_d) / dt_p
                k = dt_p / (P["omega_d_filter_s"] + dt_p)
                prev = self.w_d.copy()
                self.w_d = np.clip(self.w_d + k * (raw - self.w_d), -P["omega_d_max"], P["omega_d_max"])
                raw_dot = (self.w_d - prev) / dt_p
                self.w_d_dot = np.clip(self.w_d_dot + k * (raw_dot - self.w_d_dot),
                                       -P["omega_d_dot_max"], P["omega_d_dot_max"])
            self.have_prev = True
        self._attitude(x)
        return self.f_cmd, self.T_ach, self.tau_ach


def limited_thrust(T_vec, tilt_max, T_min, T_max):
    """The thrust-vector limit in polar form: heading kept, the vertical part at least what the tilt
    limit needs for the horizontal demand, then tilt and magnitude capped."""
    h = math.hypot(T_vec[0], T_vec[1])
    heading = math.atan2(T_vec[1], T_vec[0])
    v = max(T_vec[2], T_min)
    if tilt_max < math.pi / 2 and v < h / math.tan(tilt_max):
        v = min(h / math.tan(tilt_max), T_max * math.cos(tilt_max))  # up to the cone's edge at T_max
    v = min(v, T_max)
    h_cap = min(v * math.tan(tilt_max) if tilt_max < math.pi / 2 else math.inf, math.sqrt(max(0.0, T_max**2 - v**2)))
    h = min(h, h_cap)
    return np.array([h * math.cos(heading), h * math.sin(heading), v])


def paper_like_vehicle():
    """A VehicleInfo with the paper's numbers (DESIGN.md) and round rotor numbers, for tests."""
    from pregme.vehicle import VehicleInfo

    a = 0.45 / math.sqrt(2.0)
    mass = 5.40 + 2.32 + 0.206
    return VehicleInfo(
        mass_total_kg=mass, mass_base_kg=5.40, inertia_base_B=np.diag([0.19, 0.18, 0.29]),
        rotor_pos_B=np.array([[a, a, 0.0], [-a, -a, 0.0], [a, -a, 0.0], [-a, a, 0.0]]),
        rotor_spin=np.array([1.0, 1.0, -1.0, -1.0]), yaw_moment_coeff_m=0.016, thrust_min_N=0.0,
        thrust_max_N=2.0 * mass * 9.81 / 4.0, motor_time_constant_s=0.03)


def params_from(config, vehicle):
    """The oracle's parameter dict for a PreGMEConfig on a VehicleInfo."""
    cfg = config.validated()

    def loop(lc):
        return {k: np.array(getattr(lc, k)) for k in ("rho0", "rho_inf", "l", "c", "alpha", "eps", "K", "Lambda")}

    m, g = vehicle.mass_total_kg, vehicle.gravity_mps2
    return {
        "m": m, "g": g, "inertia": np.asarray(vehicle.inertia_base_B, float),
        "rotor_pos": np.asarray(vehicle.rotor_pos_B, float), "spin": np.asarray(vehicle.rotor_spin, float),
        "km": vehicle.yaw_moment_coeff_m, "fmin": vehicle.thrust_min_N, "fmax": vehicle.thrust_max_N,
        "pos": loop(cfg.position), "att": loop(cfg.attitude), "w": cfg.w, "d": cfg.d,
        "gain": cfg.observer_gain, "eso": cfg.eso_compensation, "preset": cfg.preset_trajectory,
        "q0_min": cfg.q0_min, "min_thrust": 1e-3 * m * g, "omega_d_filter_s": cfg.omega_d_filter_s,
        "omega_d_max": cfg.omega_d_max, "omega_d_dot_max": cfg.omega_d_dot_max,
        "tau": vehicle.motor_time_constant_s if cfg.motor_model else 0.0, "sat": cfg.saturation_limits,
        "tilt_max": cfg.tilt_max_rad, "T_min": cfg.thrust_min_share * 4 * vehicle.thrust_max_N,
        "T_max": cfg.thrust_max_share * 4 * vehicle.thrust_max_N,
    }

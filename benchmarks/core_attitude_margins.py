"""Linearised attitude loop of PreGME against a first-order motor lag: closed-loop poles.

Usage: python benchmarks/core_attitude_margins.py [motor_time_constant_s ...]   (default 0.03 0.05)

Per axis, small angles (θ = 2 q̃_v), continuous time (the 250 Hz sampling is left out): the law
commands the angular acceleration a_c = −(Λ+K) θ' − ΛK θ − Δ̂, the rotors deliver
a_c/(τ_m s + 1), and the ESO in its small-error regime is Δ̂ = k/(s + k)·(s ω − u),
k = α/(ε(w + d/2)), with u = a_c (``motor_model=False``, the default: the allocated torque) or
u = a_c/(τ_m s + 1) (``motor_model=True``). The characteristic polynomials are
  allocated:    s²(τ_m s + 1)(s + k) + C(s)(s + k) − k τ_m s³ = 0,   C(s) = (Λ+K) s + ΛK,
  motor model:  s²(τ_m s + 1) + C(s) = 0                           (the ESO drops out).
With the allocated input the ESO also acts on the lag: to first order in τ_m s, and counting
only the compensation part of a_c (a_c ≈ −Δ̂), its estimate of a disturbance has the effective
rate k/(1 − k τ_m), faster than k, without a stable limit once k τ_m >= 1. Prints the slowest pole's real part and the smallest damping ratio.
"""

from __future__ import annotations

import sys

import numpy as np

from pregme.control import get_preset


def poles(K: float, Lam: float, k: float, tau: float, motor_model: bool) -> np.ndarray:
    C = np.array([Lam + K, Lam * K])
    if motor_model:
        return np.roots(np.polyadd(np.polymul([1, 0, 0], [tau, 1]), C))
    a = np.polymul(np.polymul([1, 0, 0], [tau, 1]), [1, k])
    return np.roots(np.polyadd(np.polysub(a, [k * tau, 0, 0, 0]), np.polymul(C, [1, k])))


def main(taus: list[float]) -> None:
    print(f"{'preset':<8}{'axis':<6}{'k [rad/s]':>10}{'k*tau_m':>9}{'tau_m [s]':>10}{'ESO input':>21}"
          f"{'max Re(pole)':>14}{'min damping':>13}")
    for name in ("paper", "tuned"):
        cfg = get_preset(name)
        a = cfg.attitude
        for axis in (0, 2):
            k = a.alpha[axis] / (a.eps[axis] * (cfg.w + cfg.d / 2))
            for tau in taus:
                for mm in (False, True):
                    r = poles(a.K[axis], a.Lambda[axis], k, tau, mm)
                    label = "motor model" if mm else "allocated (default)"
                    print(f"{name:<8}{'xyz'[axis]:<6}{k:>10.2f}{k * tau:>9.2f}{tau:>10.3f}{label:>21}"
                          f"{r.real.max():>14.2f}{np.min(-r.real / np.abs(r)):>13.3f}")


if __name__ == "__main__":
    main([float(x) for x in sys.argv[1:]] or [0.03, 0.05])

"""Per-trial metrics from a recorded time series (DESIGN.md, "Metrics").

Definitions (all over the scored window ``t0 <= t <= t1`` of the scenario, on recorded samples):

* ``e(t) = p - p_d``: the base's true position minus its reference (series ``err``), in cm here.
* ``mean_err_cm``, ``sd_err_cm``, ``max_err_cm``: mean, standard deviation (population, ddof 0)
  and maximum of ``‖e‖``.
* ``mean_abs_err_cm``: per-axis means of ``|e_i|``, ``[x, y, z]``.
* ``steady_mean_err_cm``: mean of ``‖e‖`` from the first sample where every ``|e_i| < band``
  (the paper's "after the system first enters the steady-state boundary ρ_p,∞"; band 0.05 m) to
  the end of the window; ``None`` if the error never enters the band. ``steady_entry_time_s`` is
  that sample's time. Both are the paper's Table I statistic for setpoint, and each controller's
  entry time differs, so they are reported beside the paper's numbers only.
* ``max_after_entry_cm``: the largest ``‖e‖`` from that entry to the end of the window (the
  overshoot after entry); ``None`` without an entry.
* ``settled_mean_err_cm``: mean of ``‖e‖`` over the **settled window** ``[settled_from_s, t1]``, the
  same for every controller (every comparison we make on a step uses it, not the paper's
  entry-based mean); ``settled_status`` says what it is: ``"settled"`` (the error entered the band
  at some point of the scored window; the mean then covers the fixed window whatever the entry
  time), ``"did not settle"`` (it never entered: no value, in every table and test), ``"not flown"``
  (the flight ended before the settled window began: the metric needs a longer flight), or ``None``
  when the scenario defines no settled window. ``settled_window_s`` is ``[settled_from_s, t1]``.
* ``envelope_violation_frac``: fraction of samples with ``|e_i| >= ρ_p,i(t)`` on any axis, or, where
  the controller also logs its attitude envelope (``rho_q``) and error (``q_err_v``, the vector part
  of the attitude-error quaternion), ``|q̃_v,i| >= ρ_q,i(t)`` on any axis. Counted over samples where
  ``ρ_p`` is known; ``None`` for controllers without an envelope. ``envelope_violation_frac_p`` and
  ``envelope_violation_frac_q`` give the two parts.
* ``eso_rmse_v`` (m/s²), ``eso_rmse_w`` (rad/s²): ``sqrt(mean ‖Δ̂ - Δ‖²)`` of the controller's
  estimates against the ground-truth coupling, over samples where the estimate exists; ``None`` for
  controllers without observers. ``eso_rmse_v_axes`` / ``eso_rmse_w_axes`` give them per axis.
* ``n_samples``: samples in the window.
"""

from __future__ import annotations

import numpy as np

STEADY_BAND_M = 0.05  # the paper's position ρ∞ (m)


def _rmse(est: np.ndarray | None, truth: np.ndarray | None) -> tuple[float | None, list | None]:
    if est is None or truth is None:
        return None, None
    ok = np.all(np.isfinite(est), axis=1) & np.all(np.isfinite(truth), axis=1)
    if not ok.any():
        return None, None
    d = est[ok] - truth[ok]
    return (float(np.sqrt(np.mean(np.sum(d * d, axis=1)))),
            np.sqrt(np.mean(d * d, axis=0)).tolist())


SETTLED = "settled"
DID_NOT_SETTLE = "did not settle"
NOT_FLOWN = "not flown"


def _settled_empty(settled_from_s: float | None, n: int) -> dict:
    """The settled-window keys of a flight with no finite error in its window."""
    if settled_from_s is None:
        return {"settled_mean_err_cm": None, "settled_status": None, "settled_window_s": None}
    return {"settled_mean_err_cm": None, "settled_status": NOT_FLOWN if n == 0 else None,
            "settled_window_s": None}


def _settled(t: np.ndarray, e_cm: np.ndarray, entered: bool, settled_from_s: float | None) -> dict:
    """``settled_mean_err_cm``, ``settled_status``, ``settled_window_s`` (module docstring)."""
    if settled_from_s is None:
        return {"settled_mean_err_cm": None, "settled_status": None, "settled_window_s": None}
    keep = t >= settled_from_s
    if not keep.any():
        return {"settled_mean_err_cm": None, "settled_status": NOT_FLOWN, "settled_window_s": None}
    span = [float(settled_from_s), float(t[keep][-1])]
    if not entered:
        return {"settled_mean_err_cm": None, "settled_status": DID_NOT_SETTLE, "settled_window_s": span}
    return {"settled_mean_err_cm": float(e_cm[keep].mean()), "settled_status": SETTLED, "settled_window_s": span}


def compute_metrics(series: dict[str, np.ndarray], *, window: tuple[float, float] | None = None,
                    steady_band_m: float = STEADY_BAND_M, settled_from_s: float | None = None) -> dict:
    """Metrics of one trial (see the module docstring for each definition).

    Parameters
    ----------
    series : dict of ndarray
        At least ``t`` (N,) s and ``err`` (N, 3) m; optionally ``rho_p`` (N, 3) m, ``rho_q`` and
        ``q_err_v`` (N, 3), ``delta_v``/``delta_hat_v`` (N, 3) m/s², ``delta_w``/``delta_hat_w``
        (N, 3) rad/s². NaN marks a missing value.
    window : (float, float), optional
        Scored phase ``[t0, t1]``, s, both ends included; default all samples.
    steady_band_m : float
        Per-axis band of the steady-state metric, m (> 0).
    settled_from_s : float, optional
        Start of the settled window, s (its end is the window's); None: no settled metrics.

    Returns
    -------
    dict
        JSON-ready: floats, lists of floats, ints or None.
    """
    if not steady_band_m > 0.0:
        raise ValueError(f"steady_band_m={steady_band_m!r} must be > 0")
    t = np.asarray(series["t"], dtype=float)
    mask = np.ones(t.shape, bool) if window is None else (t >= window[0]) & (t <= window[1])
    pick = {k: np.asarray(v)[mask] for k, v in series.items()
            if isinstance(v, np.ndarray) and v.shape[:1] == t.shape}
    err = pick["err"].astype(float)
    n = int(err.shape[0])
    out: dict = {"n_samples": n, "window_s": None if window is None else [float(window[0]), float(window[1])]}
    empty = {"mean_err_cm": None, "sd_err_cm": None, "max_err_cm": None, "mean_abs_err_cm": None,
             "steady_mean_err_cm": None, "steady_entry_time_s": None, "max_after_entry_cm": None,
             "settled_mean_err_cm": None, "settled_status": None, "settled_window_s": None,
             "envelope_violation_frac": None, "envelope_violation_frac_p": None,
             "envelope_violation_frac_q": None, "eso_rmse_v": None, "eso_rmse_w": None,
             "eso_rmse_v_axes": None, "eso_rmse_w_axes": None}
    if n == 0 or not np.all(np.isfinite(err)):
        return out | empty | _settled_empty(settled_from_s, n)
    e_cm = 100.0 * np.linalg.norm(err, axis=1)
    out |= {"mean_err_cm": float(e_cm.mean()), "sd_err_cm": float(e_cm.std()),
            "max_err_cm": float(e_cm.max()),
            "mean_abs_err_cm": (100.0 * np.abs(err).mean(axis=0)).tolist()}

    inside = np.all(np.abs(err) < steady_band_m, axis=1)
    if inside.any():
        first = int(np.argmax(inside))
        out["steady_mean_err_cm"] = float(e_cm[first:].mean())
        out["steady_entry_time_s"] = float(pick["t"][first])
        out["max_after_entry_cm"] = float(e_cm[first:].max())
    else:
        out["steady_mean_err_cm"] = out["steady_entry_time_s"] = out["max_after_entry_cm"] = None
    out |= _settled(pick["t"], e_cm, bool(inside.any()), settled_from_s)

    rho_p = pick.get("rho_p")
    out["envelope_violation_frac"] = out["envelope_violation_frac_p"] = None
    out["envelope_violation_frac_q"] = None
    if rho_p is not None:
        known = np.all(np.isfinite(rho_p), axis=1)
        if known.any():
            viol_p = np.any(np.abs(err[known]) >= rho_p[known], axis=1)
            viol = viol_p.copy()
            out["envelope_violation_frac_p"] = float(viol_p.mean())
            rho_q, qe = pick.get("rho_q"), pick.get("q_err_v")
            if rho_q is not None and qe is not None:
                q_known = np.all(np.isfinite(rho_q[known]), axis=1) & np.all(np.isfinite(qe[known]), axis=1)
                if q_known.any():
                    viol_q = np.zeros_like(viol_p)
                    viol_q[q_known] = np.any(np.abs(qe[known][q_known]) >= rho_q[known][q_known], axis=1)
                    out["envelope_violation_frac_q"] = float(viol_q[q_known].mean())
                    viol |= viol_q
            out["envelope_violation_frac"] = float(viol.mean())

    out["eso_rmse_v"], out["eso_rmse_v_axes"] = _rmse(pick.get("delta_hat_v"), pick.get("delta_v"))
    out["eso_rmse_w"], out["eso_rmse_w_axes"] = _rmse(pick.get("delta_hat_w"), pick.get("delta_w"))
    return out

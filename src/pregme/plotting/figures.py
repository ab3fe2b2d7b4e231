"""The figures of the paper's kind, from stored trial series.

Every function takes trial series (the dicts of arrays a trial stores, names and shapes as in
``docs/architecture.md``: positions NED in m, errors in m, time in s), writes one PNG to
``path`` and returns that path. Plots use matplotlib's object API with the Agg canvas (no
pyplot state, no display needed). Axes are shown in cm for errors and in m for positions;
"up" in 3-D is ``-z`` (NED).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

AXES = ("x", "y", "z")
#: One colour per controller label, stable across figures.
COLOURS = {"px4": "#d62728", "baseline-2": "#ff7f0e", "baseline-3": "#9467bd", "pregme": "#1f77b4",
           "pregme-tuned": "#2ca02c", "pregme-search": "#bcbd22", "pregme-flight": "#17becf",
           "pregme-flight-latest": "#9edae5", "gme-linear": "#8c564b",
           "indi": "#e377c2", "geometric": "#7f7f7f"}
_FALLBACK = ("#393b79", "#637939", "#8c6d31", "#843c39")
_DPI = 110


def colour(label: str, index: int = 0) -> str:
    """The colour of ``label`` (a fixed palette for known controllers)."""
    return COLOURS.get(label, _FALLBACK[index % len(_FALLBACK)])


def _new(figsize) -> Figure:
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=_DPI)
    return path


def trajectory_top(runs: Mapping[str, dict], path: str | Path, title: str = "Top view") -> Path:
    """Top view (north against east) of one flight per controller, with the reference.

    Parameters
    ----------
    runs : mapping label -> series
        Needs ``p`` and ``p_d`` (n, 3), NED, m.
    """
    fig = _new((5.5, 5.0))
    ax = fig.add_subplot()
    ref = next(iter(runs.values()))["p_d"]
    ax.plot(ref[:, 1], ref[:, 0], "k--", lw=1.2, label="reference")
    for i, (label, s) in enumerate(runs.items()):
        ax.plot(s["p"][:, 1], s["p"][:, 0], color=colour(label, i), lw=1.0, label=label)
    ax.set_xlabel("east y (m)")
    ax.set_ylabel("north x (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title)
    return _save(fig, path)


def trajectory_3d(runs: Mapping[str, dict], path: str | Path, title: str = "Trajectory") -> Path:
    """3-D view (north, east, up = -z) of one flight per controller, with the reference."""
    import mpl_toolkits.mplot3d  # noqa: F401  (registers the 3-D projection)

    fig = _new((6.0, 5.0))
    ax = fig.add_subplot(projection="3d")
    ref = next(iter(runs.values()))["p_d"]
    ax.plot(ref[:, 0], ref[:, 1], -ref[:, 2], "k--", lw=1.2, label="reference")
    for i, (label, s) in enumerate(runs.items()):
        ax.plot(s["p"][:, 0], s["p"][:, 1], -s["p"][:, 2], color=colour(label, i), lw=1.0, label=label)
    ax.set_xlabel("north x (m)")
    ax.set_ylabel("east y (m)")
    ax.set_zlabel("up -z (m)")
    ax.legend(fontsize=8)
    ax.set_title(title)
    return _save(fig, path)


def on_common_time(runs: Sequence[dict], key: str) -> tuple[np.ndarray, np.ndarray]:
    """Stack ``key`` of several trials on the time grid of the longest one.

    Returns
    -------
    t : ndarray (n,)
    values : ndarray (trials, n, ...)
        Linearly interpolated per trial; NaN where a trial has no sample (it ended earlier).
    """
    longest = max(runs, key=lambda s: s["t"][-1] if len(s["t"]) else -np.inf)
    t = np.asarray(longest["t"], dtype=float)
    stacked = []
    for s in runs:
        v = np.asarray(s[key], dtype=float).reshape(len(s["t"]), -1)
        out = np.full((t.size, v.shape[1]), np.nan)
        inside = (t >= s["t"][0]) & (t <= s["t"][-1])
        for j in range(v.shape[1]):
            out[inside, j] = np.interp(t[inside], s["t"], v[:, j])
        stacked.append(out.reshape((t.size,) + np.shape(s[key])[1:]))
    return t, np.stack(stacked)


def _nanstats(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and SD over axis 0, NaN-aware, without warnings where every trial is NaN."""
    finite = np.isfinite(values)
    n = finite.sum(axis=0)
    total = np.where(finite, values, 0.0).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, total / n, np.nan)
        dev = np.where(finite, values - mean, 0.0)
        sd = np.where(n > 0, np.sqrt((dev**2).sum(axis=0) / np.maximum(n, 1)), np.nan)
    return mean, sd


def error_band(runs: Mapping[str, Sequence[dict]], path: str | Path, title: str = "Position error",
               envelope_from: str | None = "pregme", window: tuple[float, float] | None = None) -> Path:
    """Position error per axis against time: mean ± SD over trials per controller, and ±ρ(t).

    Parameters
    ----------
    runs : mapping label -> list of series
        Needs ``t`` and ``err`` (n, 3), m; ``rho_p`` (n, 3), m, for the envelope.
    envelope_from : str, optional
        Label whose ``rho_p`` is drawn as ±ρ (the first label with a finite ``rho_p`` if absent).
    window : (float, float), optional
        The scored phase, s: time outside it is shaded grey.
    """
    fig = _new((8.0, 7.0))
    axes = fig.subplots(3, 1, sharex=True)
    envelope = None
    candidates = ([envelope_from] if envelope_from in runs else []) + list(runs)
    for label in candidates:
        trials = [s for s in runs[label] if "rho_p" in s and np.isfinite(s["rho_p"]).any()]
        if trials:
            envelope = on_common_time(trials, "rho_p")
            break
    for i, (label, trials) in enumerate(runs.items()):
        t, err = on_common_time(list(trials), "err")
        mean, sd = _nanstats(100.0 * err)
        for k, ax in enumerate(axes):
            c = colour(label, i)
            ax.plot(t, mean[:, k], color=c, lw=1.0, label=f"{label} (n={len(trials)})")
            ax.fill_between(t, mean[:, k] - sd[:, k], mean[:, k] + sd[:, k], color=c, alpha=0.2, lw=0)
    if envelope is not None:
        t_rho, rho = envelope
        rho_cm = 100.0 * _nanstats(rho)[0]
        for k, ax in enumerate(axes):
            ax.plot(t_rho, rho_cm[:, k], "k:", lw=1.0, label="±ρ(t)")
            ax.plot(t_rho, -rho_cm[:, k], "k:", lw=1.0)
    for k, ax in enumerate(axes):
        if window is not None:
            ax.axvspan(min(0.0, window[0]), window[0], color="0.85", lw=0, zorder=0)
        ax.set_ylabel(f"e_{AXES[k]} (cm)")
        ax.grid(alpha=0.3)
        # Zoom to the errors: the envelope starts at metres and would flatten them.
        spans = [np.nanmax(np.abs(100.0 * np.asarray(s["err"])[:, k])) for tr in runs.values() for s in tr
                 if np.isfinite(np.asarray(s["err"])[:, k]).any()]
        if spans:
            lim = 1.2 * max(spans) + 1e-3
            ax.set_ylim(-lim, lim)
    axes[-1].set_xlabel("time (s)")
    axes[0].legend(fontsize=7, ncol=3, loc="upper right")
    axes[0].set_title(f"{title}: mean ± SD over trials" + (" (grey: not scored)" if window else ""))
    return _save(fig, path)


def joint_tracking(series: dict, path: str | Path, joints: Sequence[int] = (0, 3, 5),
                   title: str = "Arm joint tracking") -> Path:
    """Measured against desired angle of the chosen arm joints (0-based) in one flight.

    Needs ``t``, ``joint_pos`` and ``joint_ref`` (n, 6), rad.
    """
    fig = _new((8.0, 2.2 * len(joints) + 0.6))
    axes = np.atleast_1d(fig.subplots(len(joints), 1, sharex=True))
    for ax, j in zip(axes, joints):
        ax.plot(series["t"], series["joint_ref"][:, j], "k--", lw=1.0, label="desired")
        ax.plot(series["t"], series["joint_pos"][:, j], color="#1f77b4", lw=1.0, label="measured")
        ax.set_ylabel(f"joint {j + 1} (rad)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[0].set_title(title)
    axes[-1].set_xlabel("time (s)")
    return _save(fig, path)


def _kde(samples: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Gaussian kernel density of ``samples`` on ``grid`` (Silverman's bandwidth)."""
    n = samples.size
    sd = samples.std()
    iqr = np.subtract(*np.percentile(samples, [75, 25]))
    spread = min(sd, iqr / 1.34) if iqr > 0 else sd
    h = 0.9 * (spread if spread > 0 else 1.0) * n ** (-0.2)
    u = (grid[:, None] - samples[None, :]) / h
    return np.exp(-0.5 * u**2).sum(axis=1) / (n * h * np.sqrt(2 * np.pi))


def raincloud(samples: Mapping[str, np.ndarray], path: str | Path, rng: np.random.Generator,
              title: str = "Position error distribution", unit: str = "cm",
              max_points: int = 1500) -> Path:
    """Raincloud plot per controller: half violin (density), box (quartiles, 1.5 IQR whiskers)
    and jittered points.

    Parameters
    ----------
    samples : mapping label -> 1-D array
        Error samples (e.g. ‖e‖ in cm over all trials).
    rng : numpy.random.Generator
        For the jitter and the subsample of drawn points (the statistics use every sample).
    """
    labels = [k for k, v in samples.items() if np.isfinite(np.asarray(v, dtype=float)).any()]
    fig = _new((7.0, 1.4 * max(len(labels), 1) + 1.2))
    ax = fig.add_subplot()
    for i, label in enumerate(labels):
        y0 = float(len(labels) - 1 - i)
        data = np.asarray(samples[label], dtype=float)
        data = data[np.isfinite(data)]
        c = colour(label, i)
        shown = data if data.size <= 5000 else rng.choice(data, 5000, replace=False)
        grid = np.linspace(data.min(), data.max(), 200) if data.max() > data.min() else data[:1] + [0.0]
        dens = _kde(shown, grid) if grid.size > 1 else np.ones(1)
        dens = 0.4 * dens / dens.max()
        ax.fill_between(grid, y0 + 0.05, y0 + 0.05 + dens, color=c, alpha=0.5, lw=0)  # the cloud
        q1, med, q3 = np.percentile(data, [25, 50, 75])
        iqr = q3 - q1
        lo, hi = data[data >= q1 - 1.5 * iqr].min(), data[data <= q3 + 1.5 * iqr].max()
        ax.add_patch(_box(q1, q3, y0, c))
        ax.plot([lo, q1], [y0, y0], color="k", lw=0.8)
        ax.plot([q3, hi], [y0, y0], color="k", lw=0.8)
        ax.plot([med, med], [y0 - 0.06, y0 + 0.06], color="k", lw=1.5, zorder=4)
        ax.plot([data.mean()], [y0], "wD", ms=4, mec="k", mew=0.6, zorder=5)
        drops = data if data.size <= max_points else rng.choice(data, max_points, replace=False)
        ax.scatter(drops, y0 - 0.12 - 0.22 * rng.random(drops.size), s=2, color=c, alpha=0.4, lw=0)  # rain
    ax.set_yticks(range(len(labels)), [f"{lbl}\nmean {np.nanmean(samples[lbl]):.2f}" for lbl in labels][::-1])
    ax.set_ylim(-0.5, len(labels) - 0.4)
    ax.set_xlabel(f"position error ‖e‖ ({unit})")
    ax.grid(alpha=0.3, axis="x")
    ax.set_title(f"{title} (diamond: mean; box: quartiles)")
    return _save(fig, path)


def _box(q1: float, q3: float, y: float, c: str):
    from matplotlib.patches import Rectangle

    return Rectangle((q1, y - 0.06), q3 - q1, 0.12, facecolor="white", edgecolor="k", lw=0.8, zorder=3)


def eso_estimates(series: dict, path: str | Path, title: str = "ESO estimates against ground truth") -> Path:
    """The observers' estimates Δ̂_v, Δ̂_ω against the simulator's true Δ_v, Δ_ω, per axis.

    Needs ``t``, ``delta_v``, ``delta_hat_v`` (n, 3), m/s², and ``delta_w``, ``delta_hat_w``
    (n, 3), rad/s². Each panel's title gives the RMSE over the samples where both are finite.
    """
    fig = _new((11.0, 5.5))
    axes = fig.subplots(2, 3, sharex=True)
    rows = (("delta_v", "delta_hat_v", "Δ_v", "m/s²"), ("delta_w", "delta_hat_w", "Δ_ω", "rad/s²"))
    for r, (true_key, hat_key, sym, unit) in enumerate(rows):
        truth = np.asarray(series[true_key], dtype=float)
        est = np.asarray(series[hat_key], dtype=float)
        for k in range(3):
            ax = axes[r, k]
            ax.plot(series["t"], truth[:, k], color="k", lw=0.8, label="truth (simulator)")
            ax.plot(series["t"], est[:, k], color="#1f77b4", lw=0.9, label="estimate")
            both = np.isfinite(truth[:, k]) & np.isfinite(est[:, k])
            rmse = np.sqrt(np.mean((truth[both, k] - est[both, k]) ** 2)) if both.any() else np.nan
            ax.set_title(f"{sym},{AXES[k]}  RMSE {rmse:.3g} {unit}", fontsize=9)
            ax.set_ylabel(f"{sym},{AXES[k]} ({unit})")
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title)
    return _save(fig, path)

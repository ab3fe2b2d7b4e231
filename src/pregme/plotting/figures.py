"""The figures of the paper's kind, from stored trial series.

Every drawing function takes trial series (the dicts of arrays a trial stores, names and shapes as
in ``docs/architecture.md``: positions NED in m, errors in m, time in s) and returns a matplotlib
``Figure`` (object API, Agg canvas: no pyplot state, no display); :func:`save` writes it as PNG.
Conventions a reader can rely on in every figure:

* legends sit outside the axes (right of them, below a path view, above a grid of panels), never
  over data;
* paths are drawn at equal scale on every axis (top view: equal aspect; 3-D: a cube of equal
  ranges), so a flat circle looks flat; "up" in 3-D is ``-z`` (NED);
* tracking is drawn as error (``p - p_d`` for the base, desired − measured for the joints), in cm
  for positions and degrees for joints;
* a band of mean ± SD over trials only where there are at least :data:`MIN_BAND_TRIALS` trials;
  below that every trial is drawn as its own thin line;
* a flight that ended early (a failed trial) is drawn up to its end, marked ``×`` there, its status
  in the legend.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

AXES = ("x", "y", "z")
#: One colour per controller, keyed by its name, the same in every figure (:func:`style`). A tuned
#: row (``"px4 (tuned)"``, a shipped ``"-shipped"`` preset) shares its controller's hue, dashed.
COLOURS = {"px4": "#d62728", "baseline-2": "#ff7f0e", "baseline-3": "#9467bd", "pregme": "#1f77b4",
           "pregme-checked": "#2ca02c", "pregme-flight": "#17becf",
           "pregme-flight-latest": "#8c564b", "gme-linear": "#e377c2",
           "indi": "#7f7f7f", "geometric": "#393b79"}
#: One colour per one-switch variant (``<row>~<switch>``), so the ablation's rows differ in hue too.
VARIANT_COLOURS = {"linear-gain": "#bcbd22", "no-preset": "#637939", "no-eso": "#843c39",
                   "no-envelope": "#8c6d31", "commanded-input": "#e7969c", "fixed-c": "#5254a3"}
#: Colours of labels outside both tables, picked by a hash of the name (stable across figures).
_FALLBACK = ("#7b4173", "#3182bd", "#e6550d", "#31a354")
TUNED_SUFFIXES = (" (tuned)", "-shipped")
_DPI = 100
#: Most series drawn in one axes (more go into another row or figure).
MAX_SERIES = 6
#: Fewest trials for which a mean ± SD band is drawn (below it: one line per trial).
MIN_BAND_TRIALS = 5
#: A joint whose desired angle spans less than this (rad) is idle and left out of joint plots.
IDLE_JOINT_RAD = 1e-3


def style(label: str) -> dict:
    """``{"color", "ls"}`` of a row, keyed by its name alone (never by its place in a figure): its
    controller's colour, or its switch's for a variant ``<row>~<switch>``; dashed for a tuned row."""
    import zlib

    base, _, variant = label.partition("~")
    tuned = base.endswith(TUNED_SUFFIXES)
    for suffix in TUNED_SUFFIXES:
        base = base.removesuffix(suffix)
    switch = variant.split("=", 1)[0]
    if switch in VARIANT_COLOURS:
        c = VARIANT_COLOURS[switch]
    else:
        c = COLOURS.get(base) or _FALLBACK[zlib.crc32(base.encode()) % len(_FALLBACK)]
    return {"color": c, "ls": "--" if tuned else "-"}


def colour(label: str, index: int = 0) -> str:
    """The colour of ``label`` (:func:`style`; ``index`` is ignored: a colour never depends on the order)."""
    return style(label)["color"]


def _new(figsize) -> Figure:
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` as PNG (folders made as needed); returns the path.

    The image is mapped, without dithering, onto a fixed palette that holds every controller colour
    with its paler tints (bands, clouds) and a ramp of greys (:func:`_palette`): no colour of a
    legend shifts, and the file shrinks about threefold, which keeps a report with every figure
    embedded small enough to mail.
    """
    import io

    from PIL import Image

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_DPI)
    buf.seek(0)
    with Image.open(buf) as im:
        rgb = np.asarray(im.convert("RGB"))
    palette = _palette()
    # Exact nearest palette entry per distinct colour (PIL's own lookup is approximate: white
    # would turn light grey).
    packed = (rgb[..., 0].astype(np.int32) << 16) | (rgb[..., 1].astype(np.int32) << 8) | rgb[..., 2]
    colours, inverse = np.unique(packed.reshape(-1), return_inverse=True)
    distinct = np.stack([(colours >> 16) & 255, (colours >> 8) & 255, colours & 255], axis=1).astype(float)
    nearest = np.argmin(((distinct[:, None, :] - palette[None, :, :]) ** 2).sum(axis=2), axis=1)
    out = Image.fromarray(nearest[inverse].reshape(packed.shape).astype(np.uint8))  # "L", then "P" with:
    out.putpalette(palette.astype(np.uint8).reshape(-1).tolist())
    out.save(path, format="PNG", optimize=True)
    return path


def _palette() -> np.ndarray:
    """(n ≤ 256, 3) RGB: white, each figure colour at full strength, tinted towards white (alpha over
    a white page), over the grey of unscored time, darkened; and 48 greys."""

    def rgb(hexcode: str) -> np.ndarray:
        return np.array([int(hexcode[i:i + 2], 16) for i in (1, 3, 5)], dtype=float)

    shade = rgb("#e0e0e0")
    entries = [np.full(3, 255.0)]
    for c in [rgb(h) for h in dict.fromkeys([*COLOURS.values(), *VARIANT_COLOURS.values(), *_FALLBACK])]:
        entries += [t * c + (1.0 - t) * 255.0 for t in (1.0, 0.8, 0.6, 0.45, 0.3, 0.2, 0.1)]
        entries += [0.5 * c + 0.5 * shade, 0.6 * c]
    entries += [np.full(3, g) for g in np.linspace(0.0, 255.0, 48)]
    return np.clip(np.round(entries), 0, 255)


def _legend_right(fig: Figure, ax, **kw) -> None:
    """One legend for the figure, outside the axes on the right."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside right upper", fontsize=8, **kw)


def _legend_below(fig: Figure, ax) -> None:
    """One legend for the figure, below the axes (for equal-aspect views, whose width the data set)."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", fontsize=8, ncol=min(3, len(handles)))


def _end_marker(ax, xyz: Sequence[np.ndarray], c: str) -> None:
    ax.plot(*[np.asarray(v)[-1:] for v in xyz], "x", color=c, ms=9, mew=2.2, zorder=6)


def trajectory_top(runs: Mapping[str, dict], title: str = "Top view",
                   ended: Mapping[str, str] | None = None) -> Figure:
    """Top view (north against east, equal aspect) of one flight per controller, with the reference.

    Parameters
    ----------
    runs : mapping label -> series
        Needs ``p`` and ``p_d`` (n, 3), NED, m.
    ended : mapping label -> str, optional
        Flights that ended early: their legend entry gets this note and their end an ``×``.
    """
    ended = ended or {}
    fig = _new((6.2, 5.6))
    ax = fig.add_subplot()
    ref = next(iter(runs.values()))["p_d"]
    ax.plot(ref[:, 1], ref[:, 0], "k--", lw=1.2, label="reference")
    for i, (label, s) in enumerate(runs.items()):
        c = colour(label, i)
        ax.plot(s["p"][:, 1], s["p"][:, 0], color=c, ls=style(label)["ls"], lw=1.0,
                label=label + (f" ({ended[label]}, ×)" if label in ended else ""))
        if label in ended:
            _end_marker(ax, (s["p"][:, 1], s["p"][:, 0]), c)
    ax.set_xlabel("east y (m)")
    ax.set_ylabel("north x (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    _legend_below(fig, ax)
    ax.set_title(title, fontsize=10)
    return fig


def _cube_limits(ax, points: np.ndarray) -> None:
    """Equal ranges on the three axes around the points' centre, and a cubic box: equal scale."""
    finite = points[np.all(np.isfinite(points), axis=1)]
    lo, hi = finite.min(axis=0), finite.max(axis=0)
    centre, half = (lo + hi) / 2.0, max(float(np.max(hi - lo)) / 2.0, 0.05) * 1.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))


def trajectory_3d(runs: Mapping[str, dict], title: str = "Trajectory",
                  ended: Mapping[str, str] | None = None) -> Figure:
    """3-D view (north, east, up = -z) at equal scale on every axis, one flight per controller."""
    import mpl_toolkits.mplot3d  # noqa: F401  (registers the 3-D projection)
    from matplotlib.ticker import MaxNLocator

    ended = ended or {}
    fig = _new((6.2, 5.6))
    ax = fig.add_subplot(projection="3d")
    ref = next(iter(runs.values()))["p_d"]
    ax.plot(ref[:, 0], ref[:, 1], -ref[:, 2], "k--", lw=1.2, label="reference")
    drawn = [ref]
    for i, (label, s) in enumerate(runs.items()):
        c = colour(label, i)
        p = s["p"]
        ax.plot(p[:, 0], p[:, 1], -p[:, 2], color=c, ls=style(label)["ls"], lw=1.0,
                label=label + (f" ({ended[label]}, ×)" if label in ended else ""))
        if label in ended:
            _end_marker(ax, (p[:, 0], p[:, 1], -p[:, 2]), c)
        drawn.append(p)
    pts = np.concatenate(drawn) * np.array([1.0, 1.0, -1.0])
    _cube_limits(ax, pts)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    ax.tick_params(labelsize=7)
    ax.set_xlabel("north x (m)", fontsize=8)
    ax.set_ylabel("east y (m)", fontsize=8)
    ax.set_zlabel("up -z (m)", fontsize=8)
    _legend_below(fig, ax)
    ax.set_title(title + " (equal scale)", fontsize=10)
    return fig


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


def error_band(runs: Mapping[str, Sequence[dict]], title: str = "Position error",
               envelope_from: str | None = "pregme", window: tuple[float, float] | None = None) -> Figure:
    """Position error ``p - p_d`` per axis against time per controller, and ±ρ(t).

    With at least :data:`MIN_BAND_TRIALS` trials a controller is drawn as mean ± SD over trials,
    with fewer as one thin line per trial.

    Parameters
    ----------
    runs : mapping label -> list of series
        Needs ``t`` and ``err`` (n, 3), m; ``rho_p`` (n, 3), m, for the envelope.
    envelope_from : str, optional
        Label whose ``rho_p`` is drawn as ±ρ (the first label with a finite ``rho_p`` if absent).
    window : (float, float), optional
        The scored phase, s: time outside it is shaded grey.
    """
    fig = _new((8.6, 6.4))
    axes = fig.subplots(3, 1, sharex=True)
    envelope = None
    candidates = ([envelope_from] if envelope_from in runs else []) + list(runs)
    for label in candidates:
        trials = [s for s in runs[label] if "rho_p" in s and np.isfinite(s["rho_p"]).any()]
        if trials:
            envelope = on_common_time(trials, "rho_p")
            break
    for i, (label, trials) in enumerate(runs.items()):
        c = colour(label, i)
        t, err = on_common_time(list(trials), "err")
        if len(trials) >= MIN_BAND_TRIALS:
            mean, sd = _nanstats(100.0 * err)
            for k, ax in enumerate(axes):
                ax.plot(t, mean[:, k], color=c, ls=style(label)["ls"], lw=1.0,
                        label=f"{label}: mean ± SD, n={len(trials)}")
                ax.fill_between(t, mean[:, k] - sd[:, k], mean[:, k] + sd[:, k], color=c, alpha=0.2, lw=0)
        else:
            for j, trial in enumerate(trials):
                e = 100.0 * np.asarray(trial["err"], dtype=float)
                for k, ax in enumerate(axes):
                    ax.plot(trial["t"], e[:, k], color=c, ls=style(label)["ls"], lw=0.8, alpha=0.85,
                            label=(f"{label}: {len(trials)} trial{'s' if len(trials) > 1 else ''}"
                                   if j == 0 else None))
    if envelope is not None:
        t_rho, rho = envelope
        rho_cm = 100.0 * _nanstats(rho)[0]
        for k, ax in enumerate(axes):
            ax.plot(t_rho, rho_cm[:, k], "k:", lw=1.0, label=f"±ρ(t) of {candidates[0]}" if k == 0 else None)
            ax.plot(t_rho, -rho_cm[:, k], "k:", lw=1.0)
    t_end = max((float(s["t"][-1]) for tr in runs.values() for s in tr if len(s["t"])), default=0.0)
    for k, ax in enumerate(axes):
        if window is not None:
            ax.axvspan(min(0.0, window[0]), window[0], color="0.88", lw=0, zorder=0,
                       label="not scored" if k == 0 else None)
            if window[1] < t_end:
                ax.axvspan(window[1], t_end, color="0.88", lw=0, zorder=0)
        ax.set_ylabel(f"e_{AXES[k]} (cm)")
        ax.grid(alpha=0.3)
        # Zoom to the errors: the envelope starts at metres and would flatten them.
        spans = [np.nanmax(np.abs(100.0 * np.asarray(s["err"])[:, k])) for tr in runs.values() for s in tr
                 if np.isfinite(np.asarray(s["err"])[:, k]).any()]
        if spans:
            lim = 1.15 * max(spans) + 1e-3
            ax.set_ylim(-lim, lim)
    axes[-1].set_xlabel("time (s)")
    _legend_right(fig, axes[0])
    axes[0].set_title(title, fontsize=10)
    return fig


def moving_joints(series: dict, idle_rad: float = IDLE_JOINT_RAD) -> list[int]:
    """The arm joints (0-based) whose desired angle spans at least ``idle_rad`` in ``series``."""
    ref = np.asarray(series["joint_ref"], dtype=float)
    span = np.nanmax(ref, axis=0) - np.nanmin(ref, axis=0)
    return [j for j in range(ref.shape[1]) if np.isfinite(span[j]) and span[j] >= idle_rad]


def joint_tracking(series: dict, joints: Sequence[int] | None = None,
                   title: str = "Arm joint tracking") -> Figure:
    """Per moving arm joint: the desired angle (left) and the tracking error desired − measured
    (right), in degrees, one flight. Idle joints (:func:`moving_joints`) are left out.

    Needs ``t``, ``joint_pos`` and ``joint_ref`` (n, 6), rad. ``joints`` (0-based) restricts the
    choice further.
    """
    moving = moving_joints(series)
    shown = [j for j in (joints if joints is not None else moving) if j in moving]
    t = np.asarray(series["t"], dtype=float)
    ref = np.degrees(np.asarray(series["joint_ref"], dtype=float))
    pos = np.degrees(np.asarray(series["joint_pos"], dtype=float))
    fig = _new((8.6, 1.6 * max(len(shown), 1) + 0.9))
    if not shown:
        ax = fig.add_subplot()
        ax.text(0.5, 0.5, "no arm joint moves in this flight", ha="center", va="center", transform=ax.transAxes)
        ax.set_axis_off()
        ax.set_title(title, fontsize=10)
        return fig
    axes = np.atleast_2d(fig.subplots(len(shown), 2, sharex=True))
    for row, j in zip(axes, shown):
        row[0].plot(t, ref[:, j], color="k", lw=1.0)
        row[0].set_ylabel(f"joint {j + 1} (°)")
        row[1].plot(t, ref[:, j] - pos[:, j], color="#1f77b4", lw=0.9)
        row[1].axhline(0.0, color="k", lw=0.6)
        row[1].set_ylabel(f"error {j + 1} (°)")
        for ax in row:
            ax.grid(alpha=0.3)
    axes[0, 0].set_title("desired angle", fontsize=9)
    axes[0, 1].set_title("error: desired − measured", fontsize=9)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    idle = [str(j + 1) for j in range(ref.shape[1]) if j not in moving]
    fig.suptitle(title + (f" (idle, not drawn: joint{'s' if len(idle) > 1 else ''} {', '.join(idle)})"
                          if idle else ""), fontsize=10)
    return fig


def _kde(samples: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Gaussian kernel density of ``samples`` on ``grid`` (Silverman's bandwidth)."""
    n = samples.size
    sd = samples.std()
    iqr = np.subtract(*np.percentile(samples, [75, 25]))
    spread = min(sd, iqr / 1.34) if iqr > 0 else sd
    h = 0.9 * (spread if spread > 0 else 1.0) * n ** (-0.2)
    u = (grid[:, None] - samples[None, :]) / h
    return np.exp(-0.5 * u**2).sum(axis=1) / (n * h * np.sqrt(2 * np.pi))


def raincloud(samples: Mapping[str, np.ndarray], rng: np.random.Generator,
              title: str = "Position error distribution", xlabel: str = "position error ‖e‖ (cm)",
              max_points: int = 1500) -> Figure:
    """Raincloud plot per controller: half violin (density), box (quartiles, 1.5 IQR whiskers)
    and jittered points; each row is named on the y axis (no legend).

    Parameters
    ----------
    samples : mapping label -> 1-D array
        Error samples (e.g. ‖e‖ in cm over all trials).
    rng : numpy.random.Generator
        For the jitter and the subsample of drawn points (the statistics use every sample).
    """
    labels = [k for k, v in samples.items() if np.isfinite(np.asarray(v, dtype=float)).any()]
    fig = _new((7.6, 0.75 * max(len(labels), 1) + 1.3))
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
    ax.set_yticks(range(len(labels)), [f"{lbl}  (mean {np.nanmean(samples[lbl]):.2f})" for lbl in labels][::-1],
                  fontsize=8)
    ax.set_ylim(-0.5, len(labels) - 0.4)
    ax.set_xlabel(xlabel)
    ax.grid(alpha=0.3, axis="x")
    ax.set_title(f"{title}\n(diamond: mean; bar: median; box: quartiles; whiskers: 1.5 IQR)", fontsize=10)
    return fig


def _box(q1: float, q3: float, y: float, c: str):
    from matplotlib.patches import Rectangle

    return Rectangle((q1, y - 0.06), q3 - q1, 0.12, facecolor="white", edgecolor="k", lw=0.8, zorder=3)


def eso_estimates(series: dict, title: str = "ESO estimates against ground truth") -> Figure:
    """The observers' estimates Δ̂_v, Δ̂_ω against the simulator's true Δ_v, Δ_ω, per axis: a
    2 × 3 grid sized for the full page width, one legend above it.

    Needs ``t``, ``delta_v``, ``delta_hat_v`` (n, 3), m/s², and ``delta_w``, ``delta_hat_w``
    (n, 3), rad/s². Each panel's title gives the RMSE over the samples where both are finite.
    """
    fig = _new((13.0, 5.6))
    axes = fig.subplots(2, 3, sharex=True)
    rows = (("delta_v", "delta_hat_v", "Δ_v", "m/s²"), ("delta_w", "delta_hat_w", "Δ_ω", "rad/s²"))
    for r, (true_key, hat_key, sym, unit) in enumerate(rows):
        truth = np.asarray(series[true_key], dtype=float)
        est = np.asarray(series[hat_key], dtype=float)
        for k in range(3):
            ax = axes[r, k]
            ax.plot(series["t"], truth[:, k], color="k", lw=0.8, label="truth (simulator)")
            ax.plot(series["t"], est[:, k], color="#1f77b4", lw=1.0, label="estimate (observer)")
            both = np.isfinite(truth[:, k]) & np.isfinite(est[:, k])
            rmse = np.sqrt(np.mean((truth[both, k] - est[both, k]) ** 2)) if both.any() else np.nan
            ax.set_title(f"{sym},{AXES[k]}   RMSE {rmse:.3g} {unit}", fontsize=11)
            ax.set_ylabel(f"{sym},{AXES[k]} ({unit})", fontsize=10)
            ax.tick_params(labelsize=9)
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)", fontsize=10)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside upper right", ncol=2, fontsize=10)
    fig.suptitle(title, fontsize=12)
    return fig


# ----------------------------------------------------------------------------------------------
# What each part buys (ablation) and model error (mismatch): drawn from their table rows


def ablation_effects(cells: Sequence[Mapping], overall: Sequence[Mapping] = (), full: str = "pregme",
                     title: str = "What each part buys") -> Figure:
    """Ratio of each variant's mean error to the full controller's, per scenario (log x axis, 1 =
    no change, right of 1: worse without the part). Filled marker: Holm-adjusted p < 0.05; hollow:
    not significant; ``×`` at the right edge: a variant that lost flights there (count beside it).
    The bottom row is the pooled median ratio over every scenario and seed (``overall``).

    ``cells``: rows of :func:`pregme.experiments.ablation.ablation_rows` (``scenario``, ``label``,
    ``mean_cm``, ``failed``, ``significant``); ``overall``: its overall rows (``median_change_pct``)."""
    scenarios = list(dict.fromkeys(c["scenario"] for c in cells))
    labels = [lbl for lbl in dict.fromkeys(c["label"] for c in cells) if lbl != full]
    means = {(c["scenario"], c["label"]): c for c in cells}
    rows = scenarios + (["overall (median)"] if overall else [])
    fig = _new((9.0, 0.42 * len(rows) + 1.6))
    ax = fig.add_subplot()
    ratios = []
    offsets = np.linspace(-0.28, 0.28, max(len(labels), 1))
    for j, label in enumerate(labels):
        c = colour(label, j)
        ys, xs, filled, fails = [], [], [], []
        for i, sc in enumerate(scenarios):
            cell, ref = means.get((sc, label)), means.get((sc, full))
            if cell is None or ref is None:
                continue
            y = len(rows) - 1 - i + offsets[j]
            m, m0 = cell["mean_cm"], ref["mean_cm"]
            if m is not None and m0 is not None and math.isfinite(m) and math.isfinite(m0) and m0 > 0 and m > 0:
                ys.append(y), xs.append(m / m0), filled.append(bool(cell.get("significant")))
            if cell.get("failed"):
                fails.append((y, int(cell["failed"])))
        for r in overall:
            if r["label"] == label and r.get("median_change_pct") is not None:
                ys.append(offsets[j]), xs.append(1.0 + r["median_change_pct"] / 100.0)
                filled.append(bool(r.get("significant")))
        ratios += xs
        xs_a, ys_a, f_a = np.asarray(xs), np.asarray(ys), np.asarray(filled, dtype=bool)
        # one legend entry per variant (its colour); the fill is explained in the title
        ax.scatter(xs_a[f_a], ys_a[f_a], s=36, color=c, zorder=4, label=label if f_a.any() else None)
        ax.scatter(xs_a[~f_a], ys_a[~f_a], s=36, facecolors="white", edgecolors=c, linewidths=1.5, zorder=4,
                   label=None if f_a.any() else label)
        for y, n in fails:
            ax.annotate(f"× {n} failed", (1.0, y), xycoords=("axes fraction", "data"), xytext=(3, 0),
                        textcoords="offset points", color=c, fontsize=7, va="center", annotation_clip=False)
    finite = [r for r in ratios if math.isfinite(r) and r > 0]
    lo, hi = (min(finite + [1.0]), max(finite + [1.0])) if finite else (0.5, 2.0)
    ax.set_xscale("log")
    x0, x1 = min(lo, 0.9) / 1.15, max(hi, 1.1) * 1.15
    ax.set_xlim(x0, x1)
    ticks = [t for t in (0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0, 20.0) if x0 <= t <= x1]
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.set_xticks([], minor=True)
    ax.axvline(1.0, color="k", lw=0.8)
    ax.set_yticks(range(len(rows)), rows[::-1], fontsize=8)
    ax.set_ylim(-0.6, len(rows) - 0.4)
    ax.set_xlabel(f"mean error of the variant / mean error of {full} (log scale; > 1: worse without the part)")
    ax.grid(alpha=0.3, axis="x")
    ax.set_title(f"{title}\n(filled: Holm-adjusted p < 0.05 against {full}; hollow: not significant)", fontsize=10)
    _legend_right(fig, ax)
    return fig


def mismatch_curves(rows: Sequence[Mapping], scenario: str, title: str = "Model error") -> Figure:
    """Mean error (cm, with its 95 % interval) against the size of each mismatch, one panel per
    setting, one line per controller; a level where a controller lost flights is marked ``×`` with
    the count. ``rows``: :func:`pregme.experiments.mismatch.mismatch_rows` of one scenario or more
    (only ``scenario`` is drawn)."""
    rows = [r for r in rows if r["scenario"] == scenario]
    settings = list(dict.fromkeys(r["setting"] for r in rows))
    every = list(dict.fromkeys(r["controller"] for r in rows))
    groups = [every[i:i + MAX_SERIES] for i in range(0, len(every), MAX_SERIES)] or [[]]
    fig = _new((2.7 * max(len(settings), 1) + 2.4, 2.9 * len(groups) + 0.4))
    grid = fig.subplots(len(groups), max(len(settings), 1), squeeze=False, sharey=True)
    for axes, labels in zip(grid, groups):
        _mismatch_row(axes, rows, settings, labels, scenario)
    fig.suptitle(f"{title} ({scenario}; × n/m: failed flights of m at that size; at most {MAX_SERIES} "
                 "controllers per panel)", fontsize=10)
    return fig


def _mismatch_row(axes, rows, settings, labels, scenario) -> None:
    """One row of :func:`mismatch_curves`: a panel per setting, the controllers ``labels``, a legend on the right."""
    for ax, setting in zip(axes, settings):
        mine = [r for r in rows if r["setting"] == setting]
        for j, label in enumerate(labels):
            pts = sorted((r["level"], r) for r in mine if r["controller"] == label)
            if not pts:
                continue
            c = colour(label, j)
            x = np.array([p[0] for p in pts], dtype=float)
            y = np.array([p[1]["mean_cm"] if p[1]["mean_cm"] is not None else np.nan for p in pts], dtype=float)
            lo = np.array([p[1]["ci_low_cm"] if p[1]["ci_low_cm"] is not None else np.nan for p in pts], float)
            hi = np.array([p[1]["ci_high_cm"] if p[1]["ci_high_cm"] is not None else np.nan for p in pts], float)
            ax.plot(x, y, marker="o", color=c, ls=style(label)["ls"], ms=3.5, lw=1.2, label=label)
            enough = np.array([p[1]["n"] - p[1]["failed"] >= MIN_BAND_TRIALS for p in pts])
            band = np.isfinite(lo) & np.isfinite(hi) & enough  # an interval only where the tables print one
            if band.any():
                ax.fill_between(x[band], lo[band], hi[band], color=c, alpha=0.2, lw=0)
            for xi, p in zip(x, pts):
                if p[1]["failed"]:
                    yi = np.nanmax(y) if np.isfinite(y).any() else 1.0
                    ax.plot([xi], [yi], "x", color=c, ms=8, mew=2)
                    ax.annotate(f"{p[1]['failed']}/{p[1]['n']}", (xi, yi), xytext=(3, 3),
                                textcoords="offset points", color=c, fontsize=7)
        unit = mine[0]["unit"] if mine else ""
        ax.set_xlabel(f"{setting} ({'× nominal' if unit == 'x' else unit})", fontsize=9)
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=8)
    axes[0].set_ylabel(f"{scenario}: mean error (cm, log)", fontsize=9)
    handles, names = axes[0].get_legend_handles_labels()
    if handles:
        axes[-1].legend(handles, names, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7, frameon=False)

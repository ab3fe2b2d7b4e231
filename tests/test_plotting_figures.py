"""Every figure function writes a real PNG from a tiny result; the helpers compute what they say."""

from __future__ import annotations

import numpy as np
import pytest

from pregme.experiments.synthetic import synthetic_series
from pregme.plotting import figures

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def runs():
    return {label: [synthetic_series(label, seed, 1.0) for seed in (0, 1)] for label in ("pregme", "px4")}


def _is_png(path):
    data = path.read_bytes()
    return len(data) > 2000 and data.startswith(PNG_SIGNATURE)


def _first(runs):
    return {k: v[0] for k, v in runs.items()}


def _figure_kinds(runs):
    """Every kind of figure the report draws, from the tiny result."""
    rng = np.random.default_rng(0)
    samples = {k: np.concatenate([100 * np.linalg.norm(s["err"], axis=1) for s in v]) for k, v in runs.items()}
    return {
        "top": figures.trajectory_top(_first(runs), ended={"px4": "DIVERGED at 0.9 s, seed 0"}),
        "3d": figures.trajectory_3d(_first(runs)),
        "error": figures.error_band(runs, window=(0.3, 1.0)),
        "joints": figures.joint_tracking(runs["pregme"][0]),
        "raincloud": figures.raincloud(samples, rng),
        "eso": figures.eso_estimates(runs["pregme"][0]),
    }


@pytest.mark.slow
def test_every_figure_kind_saves_a_png(tmp_path, runs):
    for kind, fig in _figure_kinds(runs).items():
        assert _is_png(figures.save(fig, tmp_path / "sub" / f"{kind}.png")), kind


def _overlap_px2(a, b) -> float:
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return max(w, 0.0) * max(h, 0.0)


def test_saving_keeps_every_controller_colour_exact(tmp_path):
    from PIL import Image

    fig = figures._new((4.0, 3.0))
    ax = fig.add_subplot()
    for i, c in enumerate(figures.COLOURS.values()):
        ax.plot([0, 1], [i, i], color=c, lw=4)
    with Image.open(figures.save(fig, tmp_path / "c.png")) as im:
        seen = {tuple(int(v) for v in px) for px in np.asarray(im.convert("RGB")).reshape(-1, 3)}
    for c in figures.COLOURS.values():
        assert tuple(int(c[i:i + 2], 16) for i in (1, 3, 5)) in seen, c
    assert (255, 255, 255) in seen  # the page stays white


@pytest.mark.slow
def test_every_legend_sits_outside_every_axes_data_area(runs):
    with_legend = set()
    for kind, fig in _figure_kinds(runs).items():
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
        for legend in legends:
            box = legend.get_window_extent(renderer)
            for ax in fig.axes:
                assert _overlap_px2(box, ax.get_window_extent(renderer)) == 0.0, f"{kind}: legend over an axes"
            with_legend.add(kind)
    assert with_legend == {"top", "3d", "error", "eso"}  # raincloud and joints name their rows and panels


def test_paths_are_drawn_at_equal_scale(runs):
    kinds = _figure_kinds(runs)
    top = kinds["top"]
    top.canvas.draw()
    ax = top.axes[0]
    (x0, y0), (x1, y1) = ax.transData.transform([(0.0, 0.0), (1.0, 1.0)])
    assert (x1 - x0) == pytest.approx(y1 - y0, rel=0.01)  # a metre is as long east as north (to a pixel)
    ax3 = kinds["3d"].axes[0]
    spans = [np.ptp(lim) for lim in (ax3.get_xlim(), ax3.get_ylim(), ax3.get_zlim())]
    assert spans == pytest.approx([spans[0]] * 3)
    assert np.asarray(ax3.get_box_aspect()) == pytest.approx(np.ones(3) * ax3.get_box_aspect()[0])


def test_a_flat_path_stays_flat_in_3d():
    t = np.linspace(0, 2 * np.pi, 200)
    p = np.stack([1.5 * np.cos(t), 1.5 * np.sin(t), -1.5 + 0.008 * np.sin(3 * t)], axis=1)  # 16 mm z span
    ax = figures.trajectory_3d({"pregme": {"p": p, "p_d": p}}).axes[0]
    assert np.ptp(ax.get_zlim()) == pytest.approx(np.ptp(ax.get_xlim()))  # not stretched to a ribbon


def test_a_failed_flight_is_marked_where_it_ended_and_named_in_the_legend(runs):
    fig = figures.trajectory_top(_first(runs), ended={"px4": "DIVERGED at 0.9 s, seed 0"})
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any("px4" in t and "DIVERGED at 0.9 s" in t and "×" in t for t in texts), texts
    end = runs["px4"][0]["p"][-1]
    marks = [ln for ln in fig.axes[0].lines if ln.get_marker() == "x"]
    assert len(marks) == 1 and marks[0].get_xydata()[0] == pytest.approx([end[1], end[0]])


def test_bands_only_where_there_are_enough_trials():
    few = {"pregme": [synthetic_series("pregme", s, 1.0) for s in range(2)]}
    many = {"pregme": [synthetic_series("pregme", s, 1.0) for s in range(figures.MIN_BAND_TRIALS)]}
    few_ax = figures.error_band(few).axes[0]
    many_ax = figures.error_band(many).axes[0]
    drawn = [ln for ln in few_ax.lines if ln.get_color() == figures.colour("pregme")]
    assert len(few_ax.collections) == 0 and len(drawn) == 2  # one line per trial, no band
    assert len(many_ax.collections) == 1


def test_joint_plots_show_error_and_leave_idle_joints_out(runs):
    s = dict(runs["pregme"][0])
    s["joint_ref"] = s["joint_ref"].copy()
    s["joint_ref"][:, 1] = 0.3 + 1e-5 * np.sin(s["t"])  # idle: a 1e-5 rad wobble
    s["joint_pos"] = s["joint_ref"] - 0.01 * np.arange(1, 7)  # measured lags by 0.01 j rad
    assert figures.moving_joints(s) == [0, 2, 3, 4, 5]
    fig = figures.joint_tracking(s, joints=(0, 1, 5))
    panels = [ax for ax in fig.axes if ax.get_ylabel().startswith("error")]
    assert [ax.get_ylabel() for ax in panels] == ["error 1 (°)", "error 6 (°)"]  # joint 2 is idle
    err = panels[1].lines[0].get_ydata()
    assert err == pytest.approx(np.full(err.size, np.degrees(0.06)))  # desired − measured, not the reverse
    assert "idle" in fig.get_suptitle() and "2" in fig.get_suptitle()


def test_eso_estimates_survive_a_controller_without_observer(tmp_path, runs):
    s = dict(runs["px4"][0])
    s["delta_hat_v"] = np.full_like(s["delta_v"], np.nan)
    s["delta_hat_w"] = np.full_like(s["delta_w"], np.nan)
    assert _is_png(figures.save(figures.eso_estimates(s), tmp_path / "eso-nan.png"))


def test_common_time_grid_pads_short_trials_with_nan():
    long = {"t": np.arange(0, 1.0, 0.1), "err": np.arange(10.0)[:, None] * np.ones(3)}
    short = {"t": np.arange(0, 0.5, 0.1), "err": np.ones((5, 3))}
    t, v = figures.on_common_time([long, short], "err")
    assert t.size == 10 and v.shape == (2, 10, 3)
    assert np.isnan(v[1, 5:]).all() and (v[1, :5] == 1).all()
    mean, sd = figures._nanstats(v)
    assert mean[2, 0] == pytest.approx(1.5) and sd[2, 0] == pytest.approx(0.5)
    assert mean[7, 0] == pytest.approx(7.0) and sd[7, 0] == 0.0


def test_kernel_density_integrates_to_one_and_peaks_at_the_mode():
    rng = np.random.default_rng(3)
    x = rng.normal(2.0, 0.5, 4000)
    grid = np.linspace(-2, 6, 801)
    dens = figures._kde(x, grid)
    assert np.trapezoid(dens, grid) == pytest.approx(1.0, abs=1e-3)
    assert grid[np.argmax(dens)] == pytest.approx(2.0, abs=0.15)
    # the peak of a normal density is 1/(sd*sqrt(2*pi)); smoothing lowers it a little
    assert 0.7 < dens.max() * 0.5 * np.sqrt(2 * np.pi) < 1.0


def test_one_colour_per_controller_in_every_figure_and_tuned_rows_share_its_hue():
    from pregme.plotting.figures import COLOURS, VARIANT_COLOURS, error_band, style, trajectory_top

    def _series():
        return synthetic_series("x", 0, 1.0)

    names = list(COLOURS)
    assert len(set(COLOURS.values()) | set(VARIANT_COLOURS.values())) == len(COLOURS) + len(VARIANT_COLOURS)
    for name in names:
        assert style(f"{name} (tuned)")["color"] == style(name)["color"]  # same hue ...
        assert style(f"{name} (tuned)")["ls"] != style(name)["ls"]  # ... another line style
    assert style("pregme-checked-shipped")["color"] == COLOURS["pregme-checked"]
    # ablation variants differ from each other and from their base
    variants = [style(f"pregme (tuned)~{v}")["color"] for v in VARIANT_COLOURS]
    assert len(set(variants)) == len(variants) and COLOURS["pregme"] not in variants
    # the colour is the name's, never the place in a figure: two figures with other orders agree
    top = trajectory_top({"indi (tuned)": _series(), "px4": _series(), "gme-linear (tuned)": _series()}, "a")
    err = error_band({"gme-linear (tuned)": [_series()], "indi (tuned)": [_series()], "px4": [_series()]},
                     "b", envelope_from="px4")

    def drawn(fig):
        out = {}
        for ax in fig.axes:
            for line in ax.get_lines():
                label = line.get_label().split(":")[0]
                if not label.startswith("_"):
                    out[label] = line.get_color()
        return out

    a, b = drawn(top), drawn(err)
    common = set(a) & set(b)
    assert {"px4", "indi (tuned)", "gme-linear (tuned)"} <= common
    assert all(a[k] == b[k] for k in common)
    assert len({a[k] for k in common}) == len(common)  # no two controllers alike (olive thrice before)

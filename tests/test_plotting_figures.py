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


def test_trajectory_figures(tmp_path, runs):
    first = {k: v[0] for k, v in runs.items()}
    assert _is_png(figures.trajectory_top(first, tmp_path / "top.png"))
    assert _is_png(figures.trajectory_3d(first, tmp_path / "sub" / "3d.png"))


def test_error_band_with_envelope(tmp_path, runs):
    assert _is_png(figures.error_band(runs, tmp_path / "band.png"))


def test_joint_tracking(tmp_path, runs):
    assert _is_png(figures.joint_tracking(runs["pregme"][0], tmp_path / "joints.png"))


def test_raincloud(tmp_path, runs):
    samples = {k: np.concatenate([100 * np.linalg.norm(s["err"], axis=1) for s in v]) for k, v in runs.items()}
    assert _is_png(figures.raincloud(samples, tmp_path / "rain.png", np.random.default_rng(0)))


def test_eso_estimates(tmp_path, runs):
    assert _is_png(figures.eso_estimates(runs["pregme"][0], tmp_path / "eso.png"))


def test_eso_estimates_survive_a_controller_without_observer(tmp_path, runs):
    s = dict(runs["px4"][0])
    s["delta_hat_v"] = np.full_like(s["delta_v"], np.nan)
    s["delta_hat_w"] = np.full_like(s["delta_w"], np.nan)
    assert _is_png(figures.eso_estimates(s, tmp_path / "eso-nan.png"))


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

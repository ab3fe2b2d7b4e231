"""Offscreen video of a stored flight (needs an OpenGL backend: EGL or OSMesa)."""

from __future__ import annotations

import pytest

from pregme.errors import ConfigError
from pregme.experiments.synthetic import synthetic_series
from pregme.experiments.video import gl_backend, render_video


class _Flight:
    scenario = "staff"

    def __init__(self):
        self.series = synthetic_series("pregme", 0, 1.0)


def test_bad_video_options_name_the_parameter(tmp_path):
    with pytest.raises(ConfigError, match="--video='.*out.avi'"):
        render_video(_Flight(), tmp_path / "out.avi")
    with pytest.raises(ConfigError, match="width=100"):
        render_video(_Flight(), tmp_path / "out.mp4", width=100)
    with pytest.raises(ConfigError, match="no series.npz"):
        render_video(tmp_path, tmp_path / "out.mp4")


def test_video_of_a_flight_is_an_mp4_with_one_frame_per_tick(tmp_path):
    pytest.importorskip("imageio_ffmpeg")
    if gl_backend() is None:
        pytest.skip("no OpenGL backend here (EGL or OSMesa): install libosmesa6 or run on a GPU machine")
    out = render_video(_Flight(), tmp_path / "flight.mp4", fps=10, width=160, height=128)
    data = out.read_bytes()
    assert len(data) > 1000 and data[4:8] == b"ftyp"
    import imageio_ffmpeg

    n_frames, _ = imageio_ffmpeg.count_frames_and_secs(str(out))
    assert n_frames == 10  # 1 s of flight at 10 frames/s
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    first = next(reader)
    reader.close()
    assert tuple(meta["size"]) == (160, 128)
    assert len(first) == 160 * 128 * 3 and len(set(first[::97])) > 5  # not a blank image

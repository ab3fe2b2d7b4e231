"""Configuration: the paper preset is exactly DESIGN.md's, the tuned one differs only in its observers."""

from __future__ import annotations

import dataclasses

import pytest

from pregme.control import PRESETS, get_preset, load_config
from pregme.errors import ConfigError


def test_paper_preset_is_exactly_the_papers_parameters():
    p = get_preset("paper")
    three = lambda x: (float(x),) * 3  # noqa: E731
    assert p.position.rho0 == three(3) and p.position.rho_inf == three(0.05)
    assert p.position.l == three(1) and p.position.c == three(5)
    assert p.position.alpha == three(0.1) and p.position.eps == three(0.5)
    assert p.position.K == three(3) and p.position.Lambda == three(3)
    assert p.attitude.rho0 == three(0.4) and p.attitude.rho_inf == three(0.06)
    assert p.attitude.l == three(1) and p.attitude.c == three(5)
    assert p.attitude.alpha == three(1) and p.attitude.eps == three(0.25)
    assert p.attitude.K == (12.0, 12.0, 10.0) and p.attitude.Lambda == (14.0, 14.0, 10.0)
    assert (p.w, p.d, p.observer_gain) == (0.5, 5.0, "variable")
    assert p.eso_compensation and p.preset_trajectory


def test_tuned_preset_changes_only_the_observers_and_is_named_apart():
    paper, tuned = get_preset("paper"), get_preset("tuned")
    assert tuned.name == "tuned" != paper.name
    for loop in ("position", "attitude"):
        a, b = getattr(paper, loop), getattr(tuned, loop)
        diff = {f.name for f in dataclasses.fields(a) if getattr(a, f.name) != getattr(b, f.name)}
        assert diff <= {"alpha", "eps"} and "eps" in diff, (loop, diff)
    assert dataclasses.replace(tuned, name="paper", position=paper.position, attitude=paper.attitude) == paper


def test_unknown_names_are_rejected(tmp_path):
    with pytest.raises(ConfigError, match="preset='fast'"):
        get_preset("fast")
    f = tmp_path / "x.toml"
    f.write_text("gains = 3\n")
    with pytest.raises(ConfigError, match="gains"):
        load_config(f)
    f.write_text("[position]\nkp = 3\n")
    with pytest.raises(ConfigError, match="kp"):
        load_config(f)
    with pytest.raises(ConfigError, match="config="):
        load_config(tmp_path / "missing.toml")
    assert set(PRESETS) == {"paper", "tuned"}

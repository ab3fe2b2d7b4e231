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


def test_tuned_preset_keeps_the_papers_envelopes_and_is_named_apart():
    """tuned re-derives gains, observers, the ω_d filter and the preset's share of the thrust headroom
    (config.py); the envelopes, the preset rate c, the gain function's shape and every switch stay
    the paper's."""
    paper, tuned = get_preset("paper"), get_preset("tuned")
    assert tuned.name == "tuned" != paper.name
    for loop in ("position", "attitude"):
        a, b = getattr(paper, loop), getattr(tuned, loop)
        diff = {f.name for f in dataclasses.fields(a) if getattr(a, f.name) != getattr(b, f.name)}
        assert diff <= {"alpha", "eps", "K", "Lambda"} and "eps" in diff, (loop, diff)
    assert tuned.omega_d_filter_s == 0.07 != paper.omega_d_filter_s
    assert tuned.preset_accel_share == 0.4 != paper.preset_accel_share
    assert dataclasses.replace(tuned, name="paper", position=paper.position, attitude=paper.attitude,
                               omega_d_filter_s=paper.omega_d_filter_s,
                               preset_accel_share=paper.preset_accel_share) == paper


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


def test_every_preset_defaults_to_the_saturation_aware_reading_and_keeps_the_literal_one_as_switches():
    for name in ("paper", "tuned"):
        p = get_preset(name)
        assert p.motor_model and p.saturation_limits and p.feasible_preset and p.restart_attitude_envelope
        assert p.tilt_max_rad == pytest.approx(0.7853981633974483)
        literal = p.replace(motor_model=False, feasible_preset=False, saturation_limits=False,
                            restart_attitude_envelope=False)
        assert not (literal.motor_model or literal.feasible_preset or literal.saturation_limits)


def test_the_new_options_reach_the_core():
    from pregme.control.core import core_params
    from reference_pregme import paper_like_vehicle

    cfg = get_preset("tuned").replace(tilt_max_rad=0.5, thrust_max_share=0.8, thrust_min_share=0.1,
                                      preset_accel_share=0.4, preset_attitude_share=0.3, preset_lag_rate=0.2,
                                      preset_envelope_margin=0.25, motor_model=False)
    p = core_params(cfg, paper_like_vehicle())
    assert (p.tilt_max, p.thrust_max_share, p.thrust_min_share) == (0.5, 0.8, 0.1)
    assert (p.preset_accel_share, p.preset_attitude_share, p.preset_lag_rate) == (0.4, 0.3, 0.2)
    assert p.preset_envelope_margin == 0.25 and not p.eso_motor_model
    assert p.motor_time_constant == 0.03  # the vehicle's lag still informs the preset rate

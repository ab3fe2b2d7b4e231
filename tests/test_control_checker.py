"""The parameter checker (conditions of Theorems 1 and 2) and ``pregme check-params``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pregme.cli import main
from pregme.control import check_conditions, get_preset, load_config


def test_margins_are_the_conditions_evaluated_by_hand():
    from issue11_configs import tuned_before_coupling
    cfg = tuned_before_coupling()
    r = check_conditions(cfg, initial_error=(0.8, 0.0, -0.5), initial_error_rate=(0.2, 0, 0),
                         delta_f=(0.3, 2.0), delta_b=(2.0, 20.0), t_f=(0.5, 0.1))
    ax = r.axes[0]  # position x: Λ_xx = 1.5, λmin(K_p) = 2.7
    assert cfg.position.Lambda[0] == 1.5 and min(cfg.position.K) == 2.7
    kf, kb = 0.3 / (1.5 * 2.7), 2.0 / (1.5 * 2.7)
    assert ax.margin_a == pytest.approx(min(0.05, 3 - 0.8) - kf)
    assert ax.c_min == pytest.approx(abs(1.0 * 0.8 + 0.2) / (3 - 0.8 - kf))
    assert ax.margin_b == pytest.approx(5 - ax.c_min)
    assert ax.margin_c == pytest.approx(3 - ((0.8 + kb - 0.05) * math.exp(0.5) + 0.05))
    att_z = r.axes[5]
    assert att_z.kappa_f == pytest.approx(2.0 / (4 * 14.5))  # Λ_zz = 4, λmin(K_q) = 14.5


def test_proposed_c_and_rho0_make_a_failing_axis_pass():
    cfg = get_preset("tuned")
    kw = dict(initial_error=(2.5, 0.0, 0.0), delta_f=(0.2, 2.0), delta_b=(6.0, 20.0), t_f=(1.0, 0.1))
    r = check_conditions(cfg, **kw)
    x = r.axes[0]
    assert not x.ok
    fixed = cfg.replace(position={"rho0": (x.rho0_min * 1.001, 3.0, 3.0), "c": (max(x.c_min * 1.001, 5.0), 5.0, 5.0)})
    r2 = check_conditions(fixed, **kw)
    assert r2.axes[0].ok, r2.table()


def test_cli_exit_codes_and_table(capsys):
    assert main(["check-params", "--preset", "paper"]) == 1
    out = capsys.readouterr().out
    assert "position[x] condition (c) fails" in out and "rho0_min" in out
    assert main(["check-params", "--preset", "tuned", "--checks", "theorems"]) == 0
    assert "certified: every check holds (theorems)" in capsys.readouterr().out


def test_cli_reads_a_toml_config_and_reports_bad_input_in_one_line(tmp_path, capsys):
    f = tmp_path / "mine.toml"
    f.write_text('preset = "paper"\n[position]\neps = 0.02\nalpha = 1.0\n[attitude]\neps = 0.01\n')
    cfg = load_config(f)
    assert cfg.position.eps == (0.02,) * 3 and cfg.attitude.alpha == (1.0,) * 3
    assert main(["check-params", "--config", str(f), "--checks", "theorems"]) == 0
    bad = tmp_path / "bad.toml"
    bad.write_text("[attitude]\neps = 1.5\n")
    assert main(["check-params", "--config", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "attitude.eps" in err[0] and "(0, 1)" in err[0]
    assert main(["check-params", "--delta-f", "0", "1"]) == 2
    assert "delta_f" in capsys.readouterr().err


def test_checker_rejects_non_finite_bounds():
    from pregme.errors import ConfigError

    with pytest.raises(ConfigError, match="initial_error"):
        check_conditions(get_preset("paper"), initial_error=(np.nan, 0, 0))
    with pytest.raises(ConfigError, match="delta_b"):
        check_conditions(get_preset("paper"), delta_b=(-1.0, 1.0))

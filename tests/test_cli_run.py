"""`pregme run` writes series.npz and summary.json with the documented schema; `pregme list` lists."""

import json

import numpy as np

from pregme.cli import main

HOVER = "hover_controller:make_hover_controller"
METRIC_KEYS = {"mean_err_cm", "sd_err_cm", "max_err_cm", "steady_mean_err_cm", "mean_abs_err_cm",
               "envelope_violation_frac", "eso_rmse_v", "eso_rmse_w"}


def test_run_writes_summary_with_the_schema(tmp_path, capsys):
    out = tmp_path / "trial"
    code = main(["run", "setpoint", "--controller", HOVER, "--seed", "5", "--duration", "2.5",
                 "--out", str(out)])
    assert code == 0
    line = capsys.readouterr().out.strip()
    assert line.count("\n") == 0 and "setpoint" in line and "OK" in line
    s = json.loads((out / "summary.json").read_text())
    assert {"scenario", "controller", "seed", "status", "sim_time_s", "wall_time_s", "metrics"} <= set(s)
    assert (s["scenario"], s["controller"], s["seed"], s["status"]) == ("setpoint", "test-hover", 5, "OK")
    assert s["sim_time_s"] == 2.5 and s["wall_time_s"] > 0
    m = s["metrics"]
    assert METRIC_KEYS <= set(m)
    assert len(m["mean_abs_err_cm"]) == 3
    assert m["eso_rmse_v"] is None and m["eso_rmse_w"] is None   # the hover controller has no observer
    assert m["window_s"] == [2.0, 2.5]
    with np.load(out / "series.npz") as z:
        assert z["t"].shape == (251,) and z["err"].shape == (251, 3) and z["rotor_thrust"].shape == (251, 4)
        assert z["delta_v"].shape == (251, 3) and np.isfinite(z["delta_v"]).all()


def test_bad_input_is_one_line_and_exit_code_2(capsys):
    assert main(["run", "setpoint", "--controller", HOVER, "--duration", "-1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--duration=-1.0" in err
    assert main(["run", "moon", "--controller", HOVER]) == 2
    assert "scenario='moon'" in capsys.readouterr().err


def test_list_prints_controllers_and_scenarios(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("pregme", "px4", "baseline-2", "setpoint", "mixology", "cart"):
        assert name in out
    assert "PX4 v1.13" in out  # a description, not only names
    # Vehicles with their numbers, and the variants a name may carry.
    assert "paper  7.929 kg" in out and "(thrust-to-weight 2.12)" in out
    assert "q940   7.757 kg" in out and "(thrust-to-weight 1.47), ESC curve" in out
    assert "variant :no-arm-gravity" in out

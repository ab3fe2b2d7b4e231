"""Bad input at every door: each invalid flag or TOML value gives exit code 2 and one stderr line
naming the key, the value and what is valid; never a traceback.

Each case runs ``pregme.cli.main(argv)`` in-process. ``{tmp}`` in an argument is replaced by a
per-test directory; ``files`` writes TOML files there first.
"""

from __future__ import annotations

import pytest

from pregme.cli import main

SCENARIO_OK = """
name = "bad"
duration_s = 2.0
start_p_W = [0.0, 0.0, -2.0]
[[segments]]
kind = "hold"
duration_s = 2.0
"""


def scenario(top: str = "", tail: str = "") -> str:
    """A valid scenario with extra top-level lines ``top`` (before the tables) and tables ``tail``."""
    head, seg = SCENARIO_OK.split("[[segments]]")
    return head + top + "[[segments]]" + seg + tail

# (id, argv, {file name: text}, substrings the one error line must contain)
CASES = [
    # ---- flags: wrong type, out of range, unknown name
    ("run-seed-type", ["run", "setpoint", "--controller", "pregme", "--seed", "abc"], {}, ["--seed", "'abc'"]),
    ("run-seed-negative", ["run", "setpoint", "--controller", "pregme", "--seed", "-1"], {}, ["--seed", "-1", ">= 0"]),
    ("run-duration-zero", ["run", "setpoint", "--controller", "pregme", "--duration", "0"], {}, ["--duration", "0", "(0, 3600]"]),
    ("run-duration-nan", ["run", "setpoint", "--controller", "pregme", "--duration", "nan"], {}, ["--duration", "nan", "(0, 3600]"]),
    ("run-duration-long", ["run", "setpoint", "--controller", "pregme", "--duration", "1e9"], {}, ["--duration", "(0, 3600]"]),
    ("run-controller", ["run", "setpoint", "--controller", "nope"], {}, ["controller", "'nope'", "pregme-checked"]),
    ("run-scenario", ["run", "nope", "--controller", "pregme"], {}, ["scenario", "'nope'", "setpoint"]),
    ("run-scenario-file", ["run", "{tmp}/missing.toml", "--controller", "pregme"], {}, ["missing.toml", "no such file"]),
    ("run-vehicle", ["run", "setpoint", "--controller", "pregme", "--vehicle", "nope"], {}, ["vehicle", "'nope'", "paper"]),
    ("run-vehicle-file", ["run", "setpoint", "--controller", "pregme", "--vehicle", "{tmp}/v.toml"],
     {"v.toml": "[rotors]\nspin = [1, 1, -1, -1]\n"}, ["v.toml", "base is missing"]),
    ("vehicle-samples", ["vehicle", "paper", "--samples", "-5"], {}, ["--samples=-5", "[0, 1000000]"]),
    ("vehicle-file", ["vehicle", "{tmp}/nowhere.toml"], {}, ["nowhere.toml", "no such file"]),
    ("run-video", ["run", "setpoint", "--controller", "pregme", "--video", "x.avi"], {}, ["--video", "x.avi", ".mp4"]),
    ("run-controller-module", ["run", "setpoint", "--controller", "no.such:thing"], {}, ["controller", "no.such:thing"]),
    ("run-missing-flag", ["run", "setpoint"], {}, ["--controller", "required"]),
    ("unknown-command", ["fly"], {}, ["'fly'", "check-params"]),
    ("unknown-flag", ["list", "--colour"], {}, ["--colour"]),
    # ---- plant profiles (pregme.scenarios.plant_effects), calibrate, real-flights
    ("run-plant", ["run", "setpoint", "--controller", "pregme", "--plant", "moon"], {}, ["plant", "'moon'", "ideal, lab"]),
    ("run-plant-range", ["run", "setpoint", "--controller", "pregme", "--plant", "{tmp}/p.toml"],
     {"p.toml": "[effects]\nservo_lag_s = 1.0\n"}, ["servo_lag_s=1.0", "[0, 0.08]"]),
    ("table-plant", ["table", "--plant", "moon", "--out", "{tmp}/t"], {}, ["plant", "'moon'"]),
    ("faults-plant", ["faults", "--plant", "moon", "--out", "{tmp}/f"], {}, ["plant", "'moon'"]),
    ("calibrate-budget", ["calibrate", "--budget", "0", "--out", "{tmp}/c"], {}, ["--budget=0", "[1, 500]"]),
    ("calibrate-seeds", ["calibrate", "--seeds", "3", "--out", "{tmp}/c"], {}, ["--seeds=[3]", "evaluation seeds"]),
    ("real-flights-plant", ["real-flights", "--plant", "moon", "--out", "{tmp}/r.json"], {}, ["plant", "'moon'"]),
    ("real-flights-trials", ["real-flights", "--trials", "0"], {}, ["--trials=0", "[1, 100]"]),
    # ---- --fault specs
    ("fault-kind", ["run", "setpoint", "--controller", "pregme", "--fault", "bogus"], {}, ["kind", "'bogus'", "mocap_dropout"]),
    ("fault-start-type", ["run", "setpoint", "--controller", "pregme", "--fault", "motor_loss:abc"], {}, ["t_s", "'abc'", "number"]),
    ("fault-start-range", ["run", "setpoint", "--controller", "pregme", "--fault", "motor_loss:99"], {}, ["t_s", "99", "[0, 20]"]),
    ("fault-magnitude", ["run", "setpoint", "--controller", "pregme", "--fault", "motor_loss:1::2"], {}, ["magnitude", "2", "(0, 1]"]),
    ("fault-target", ["run", "setpoint", "--controller", "pregme", "--fault", "joint_stuck:1:::9"], {}, ["target", "9", "[0, 7]"]),
    ("fault-target-vehicle", ["run", "setpoint", "--controller", "pregme", "--fault", "joint_stuck:1:::6"], {},
     ["target=6", "[0, 5]"]),
    ("fault-rotor-vehicle", ["run", "setpoint", "--controller", "pregme", "--fault", "motor_loss:1::0.5:5"], {},
     ["target=5", "[1, 4]"]),
    ("fault-duration-negative", ["run", "setpoint", "--controller", "pregme", "--fault", "imu_noise:1:-1"], {}, ["duration_s", "-1", "inf"]),
    ("fault-instant-duration", ["run", "setpoint", "--controller", "pregme", "--fault", "payload_grab:1:2"], {}, ["duration_s", "instantaneous"]),
    ("fault-no-magnitude", ["run", "setpoint", "--controller", "pregme", "--fault", "mocap_dropout:1:0.5:3"], {}, ["magnitude", "3", "no magnitude"]),
    ("fault-too-many-fields", ["run", "setpoint", "--controller", "pregme", "--fault", "motor_loss:1:1:0.3:1:7"], {}, ["6 fields", "KIND"]),
    ("fault-combination", ["run", "setpoint", "--controller", "pregme", "--fault", "payload_grab:1", "--fault", "payload_release:2"], {},
     ["payload_grab", "payload_release", "at most one"]),
    ("fault-grab-with-payload", ["run", "staff", "--controller", "pregme", "--fault", "payload_grab:1"], {}, ["payload_grab", "'staff'", "payload = 'none'"]),
    ("px4-sim-instance", ["px4-sim", "setpoint", "--instance", "-1"], {}, ["--instance", "-1", "[0, 999]"]),
    # ---- check-params
    ("check-preset", ["check-params", "--preset", "nope"], {}, ["--preset", "'nope'", "paper"]),
    ("check-config-missing", ["check-params", "--config", "{tmp}/none.toml"], {}, ["config", "none.toml"]),
    ("check-config-toml", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": "w = = 1"}, ["config", "c.toml"]),
    ("check-config-unknown", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": "wobble = 1\n"}, ["'wobble'", "valid", "q0_min"]),
    ("check-config-type", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": 'w = "wide"\n'}, ["w=", "'wide'", "number"]),
    ("check-config-bool-number", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": "w = true\n"}, ["w=", "True", "number"]),
    ("check-config-string-number", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": '[position]\nrho0 = "3"\n'}, ["rho0", "'3'", "number"]),
    ("check-config-range", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": "q0_min = 2.0\n"}, ["q0_min", "2.0"]),
    ("check-config-bool", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": 'eso_compensation = "yes"\n'}, ["eso_compensation", "'yes'", "true or false"]),
    ("check-config-loop-key", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": "[position]\ngain = 3\n"}, ["position", "gain", "valid"]),
    ("check-config-loop-value", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": "[position]\neps = 1.5\n"}, ["eps", "1.5"]),
    ("check-config-inconsistent", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": "[position]\nrho0 = 0.01\n"}, ["rho0", "rho_inf"]),
    ("check-config-age", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": "max_position_age_s = -1\n"}, ["max_position_age_s", "-1"]),
    # ---- the saturation-aware options (issue 11): one line naming the option, its value and range
    ("check-config-tilt", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": "tilt_max_rad = 2.0\n"}, ["tilt_max_rad", "2.0", "(0, 1.5708]"]),
    ("check-config-thrust-share", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": "thrust_max_share = 1.5\n"}, ["thrust_max_share", "1.5"]),
    ("check-config-thrust-min", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": "thrust_min_share = 0.95\n"}, ["thrust_min_share", "0.95", "0.9"]),
    ("check-config-accel-share", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": "preset_accel_share = 0\n"}, ["preset_accel_share", "0"]),
    ("check-config-att-share", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": "preset_attitude_share = 1.0\n"}, ["preset_attitude_share", "1.0"]),
    ("check-config-lag-rate", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": "preset_lag_rate = -0.1\n"}, ["preset_lag_rate", "-0.1"]),
    ("check-config-margin", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": "preset_envelope_margin = nan\n"}, ["preset_envelope_margin", "nan"]),
    ("check-config-feasible", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": 'feasible_preset = "on"\n'}, ["feasible_preset", "'on'", "true or false"]),
    ("check-config-motor", ["check-params", "--config", "{tmp}/c.toml"], {"c.toml": "motor_model = 1\n"}, ["motor_model", "1", "true or false"]),
    ("check-initial-error-type", ["check-params", "--initial-error", "a", "0", "0"], {}, ["--initial-error", "'a'"]),
    # ---- table / reproduce / tune / faults / compare-flight
    ("table-trials", ["table", "--trials", "0"], {}, ["--trials", "0", "> 0"]),
    ("table-workers", ["table", "--workers", "-2"], {}, ["--workers", "-2"]),
    ("table-backend", ["table", "--backend", "gpu"], {}, ["--backend", "'gpu'", "process"]),
    ("table-duration", ["table", "--duration", "-5"], {}, ["--duration", "-5"]),
    ("reproduce-scenario", ["reproduce", "--scenarios", "moon"], {}, ["--scenarios", "'moon'", "setpoint"]),
    ("reproduce-trials", ["reproduce", "--trials", "0"], {}, ["--trials", "0"]),
    ("tune-iterations", ["tune", "--iterations", "0"], {}, ["--iterations", "0"]),
    ("tune-sigma", ["tune", "--sigma", "-1"], {}, ["--sigma", "-1"]),
    ("tune-repair-margin", ["tune", "--repair-margin", "2", "--out", "{tmp}/t"], {}, ["repair_margin=2.0", "(0, 0.5]"]),
    ("tune-confirm-seeds", ["tune", "--confirm-seeds", "-3", "--out", "{tmp}/t"], {}, ["confirm_seeds=-3", ">= 0"]),
    ("faults-trials", ["faults", "--trials", "0"], {}, ["--trials", "0", "[1, 1000]"]),
    ("faults-kind", ["faults", "--kinds", "meteor"], {}, ["--kinds", "'meteor'", "motor_loss"]),
    ("faults-controller", ["faults", "--controllers", "nope"], {}, ["--controllers", "'nope'", "pregme"]),
    ("faults-at", ["faults", "--at", "30"], {}, ["--at", "30", "[0, --duration=20)"]),
    ("faults-duration", ["faults", "--duration", "nan"], {}, ["--duration", "nan", "(0, 3600]"]),
    ("faults-scenario", ["faults", "--scenario", "nope", "--trials", "1"], {}, ["scenario", "'nope'"]),
    ("compare-flight-trials", ["compare-flight", "--trials", "0", "--out", "{tmp}/cf"], {}, ["trials=0", "[1, "]),
    # ---- replay (a PX4 log in) and --ulog (a log out)
    ("replay-missing", ["replay", "{tmp}/none.ulg"], {}, ["LOG=", "none.ulg", "no such file"]),
    ("replay-not-ulog", ["replay", "{tmp}/x.ulg"], {"x.ulg": "not a log"}, ["x.ulg", "not a readable ULog"]),
    ("replay-controller", ["replay", "{tmp}/x.ulg", "--controller", "indi"], {"x.ulg": "x"}, ["--controller", "'indi'", "px4"]),
    ("run-ulog", ["run", "setpoint", "--controller", "pregme", "--ulog", "x.csv"], {}, ["--ulog", "x.csv", ".ulg"]),
    # ---- the fair benchmark: parameter spaces, model error, tuning any controller, the mismatch sweep
    ("run-param-range", ["run", "setpoint", "--controller", "px4", "--param", "MPC_XY_P=5"], {},
     ["MPC_XY_P=5.0", "[0.2, 2]"]),
    ("run-param-name", ["run", "setpoint", "--controller", "indi", "--param", "k_foo=1"], {}, ["'k_foo'", "k_att_xy"]),
    ("run-model-error", ["run", "setpoint", "--controller", "pregme", "--vehicle", "paper:payload=3"], {},
     ["payload='3'", "[0, 2] kg"]),
    ("tune-controller", ["tune", "--controller", "nope", "--out", "{tmp}/t"], {}, ["'nope'", "no parameter space"]),
    ("mismatch-setting", ["mismatch", "--settings", "mass", "--out", "{tmp}/m"], {}, ["'mass'", "payload"]),
    ("mismatch-trials", ["mismatch", "--trials", "0", "--out", "{tmp}/m"], {}, ["--trials=0", "[1, 1000]"]),
    # ---- scenario TOML: unknown key, wrong type, out of range, inconsistent combination
    ("toml-invalid", ["run", "{tmp}/s.toml", "--controller", "pregme"], {"s.toml": "name = "}, ["s.toml", "not valid TOML"]),
    ("toml-unknown-key", ["run", "{tmp}/s.toml", "--controller", "pregme"], {"s.toml": scenario("colour = 1\n")},
     ["colour", "not a known key", "duration_s"]),
    ("toml-type", ["run", "{tmp}/s.toml", "--controller", "pregme"],
     {"s.toml": SCENARIO_OK.replace("duration_s = 2.0\nstart", 'duration_s = "long"\nstart')}, ["duration_s", "'long'", "(0.0, 3600.0]"]),
    ("toml-range", ["run", "{tmp}/s.toml", "--controller", "pregme"], {"s.toml": scenario("physics_dt_s = 0.5\n")},
     ["physics_dt_s", "0.5", "[0.0001, 0.001]"]),
    ("toml-start-offset", ["run", "{tmp}/s.toml", "--controller", "pregme"],
     {"s.toml": scenario("start_offset_m = [0.0, 5.0, 0.0]\n")}, ["start_offset_m[1]", "5.0", "[-1.0, 1.0]"]),
    ("toml-vector", ["run", "{tmp}/s.toml", "--controller", "pregme"],
     {"s.toml": SCENARIO_OK.replace("[0.0, 0.0, -2.0]", "[0.0, -2.0]")}, ["start_p_W", "3 numbers"]),
    ("toml-inconsistent", ["run", "{tmp}/s.toml", "--controller", "pregme"],
     {"s.toml": scenario("payload_start_p_W = [0.5, 0.0, -0.1]\n")}, ["payload_start_p_W", "payload", "'none'"]),
    ("toml-segments-short", ["run", "{tmp}/s.toml", "--controller", "pregme"],
     {"s.toml": SCENARIO_OK.replace("duration_s = 2.0\nstart", "duration_s = 5.0\nstart").replace(
         'kind = "hold"\nduration_s = 2.0', 'kind = "circle"\nradius_m = 1.0\nperiod_s = 8.0\nduration_s = 2.0')},
     ["segments", "duration_s=5.0"]),
    ("toml-sensor-key", ["run", "{tmp}/s.toml", "--controller", "pregme"], {"s.toml": SCENARIO_OK + "[sensors]\nlaser = 1\n"},
     ["sensors.laser", "valid", "mocap_rate_hz"]),
    ("toml-sensor-range", ["run", "{tmp}/s.toml", "--controller", "pregme"],
     {"s.toml": SCENARIO_OK + "[sensors]\nmocap_drop_prob = 1.5\n"}, ["mocap_drop_prob", "1.5", "0.99"]),
    ("toml-arm-profile", ["run", "{tmp}/s.toml", "--controller", "pregme"],
     {"s.toml": SCENARIO_OK + '[[arm]]\nt_s = 0.0\nprofile = "tango"\n'}, ["arm[0].profile", "'tango'", "fast_swing"]),
    ("toml-limits-type", ["run", "{tmp}/s.toml", "--controller", "pregme"],
     {"s.toml": SCENARIO_OK + "[limits]\nmax_tilt_deg = true\n"}, ["limits.max_tilt_deg", "True"]),
    ("toml-fault-key", ["run", "{tmp}/s.toml", "--controller", "pregme"],
     {"s.toml": SCENARIO_OK + '[[faults]]\nkind = "motor_loss"\nt_s = 1.0\nrotor = 2\n'}, ["faults[0].rotor", "valid", "target"]),
    ("toml-fault-missing", ["run", "{tmp}/s.toml", "--controller", "pregme"],
     {"s.toml": SCENARIO_OK + '[[faults]]\nkind = "motor_loss"\n'}, ["faults[0].t_s", "missing"]),
    ("toml-fault-start", ["run", "{tmp}/s.toml", "--controller", "pregme"],
     {"s.toml": SCENARIO_OK + '[[faults]]\nkind = "mocap_dropout"\nt_s = 9.0\n'}, ["faults[0].t_s", "9.0", "[0, 2]"]),
    ("toml-fault-type", ["run", "{tmp}/s.toml", "--controller", "pregme"],
     {"s.toml": SCENARIO_OK + '[[faults]]\nkind = "motor_loss"\nt_s = 1.0\nmagnitude = "big"\n'}, ["faults[0].magnitude", "'big'", "(0, 1]"]),
    ("toml-fault-target-type", ["run", "{tmp}/s.toml", "--controller", "pregme"],
     {"s.toml": SCENARIO_OK + '[[faults]]\nkind = "motor_loss"\nt_s = 1.0\ntarget = 1.5\n'}, ["faults[0].target", "1.5", "[1, 8]"]),
    ("toml-fault-table", ["run", "{tmp}/s.toml", "--controller", "pregme"], {"s.toml": scenario("faults = 3\n")},
     ["faults=3", "[[faults]]"]),
]


@pytest.mark.parametrize("argv, files, needles", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_gives_one_line_and_exit_code_2(argv, files, needles, tmp_path, capsys):
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, err
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], f"{needle!r} not in {lines[0]!r}"


def test_every_subcommand_is_covered():
    from pregme.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    covered = {c[1][0] for c in CASES}
    assert set(sub.choices) - {"list"} <= covered, set(sub.choices) - covered

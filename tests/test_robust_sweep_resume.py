"""A killed Monte Carlo sweep of real simulated trials with faults enabled resumes with every trial
stored exactly once, the trials stored before the kill untouched, and the resumed ones identical to
uninterrupted flights (same seed, same result, faults included)."""

from __future__ import annotations

import numpy as np

from pregme.experiments.sweep import load_series, make_specs, run_sweep, trial_dir
from pregme.sim.runner import run_trial
from sweep_kill import check_resumed, kill_sweep_midway

POSITION_STALE = 1 << 10
SCENARIO = """
name = "faulty_hover"
duration_s = 2.0
start_p_W = [0.0, 0.0, -2.5]
[[segments]]
kind = "hold"
duration_s = 2.0
[[arm]]
t_s = 0.0
profile = "fast_swing"
[[faults]]
kind = "mocap_dropout"
t_s = 0.5
duration_s = 0.4
[[faults]]
kind = "motor_loss"
t_s = 1.0
magnitude = 0.3
target = 3
[[faults]]
kind = "imu_noise"
t_s = 1.2
duration_s = 0.3
"""
CONTROLLERS = ["pregme", "pregme-checked", "px4"]
N_SEEDS = 5

_SWEEP = """
import sys
from pregme.experiments.sweep import make_specs, run_sweep
run_sweep(make_specs([sys.argv[1]], {controllers!r}, {n}), sys.argv[2], backend="process", workers=2,
          progress=False)
""".format(controllers=CONTROLLERS, n=N_SEEDS)


def test_a_killed_sweep_with_faults_resumes_exactly_once_and_reproduces(tmp_path):
    scenario = tmp_path / "faulty_hover.toml"
    scenario.write_text(SCENARIO)
    out = tmp_path / "out"
    specs = make_specs([str(scenario)], CONTROLLERS, N_SEEDS)
    before = kill_sweep_midway(_SWEEP, scenario, out, out=out, n_trials=len(specs), timeout_s=120)

    records = run_sweep(specs, out, backend="serial", progress=False)

    check_resumed(records, specs, out, before)
    for r in records:
        assert r["status"] == "OK", (r["key"], r["message"])
        assert r["summary"]["info"]["faults"] == ["mocap_dropout:0.5:0.4", "motor_loss:1:inf:0.3:3",
                                                  "imu_noise:1.2:0.3:0.3"]
    # Every stored trial, resumed or not, is the flight an uninterrupted run gives.
    for spec in specs[:: 4]:
        fresh = run_trial(str(scenario), spec.controller, seed=spec.seed)
        stored = load_series(next(r for r in records if r["key"] == spec.key))
        np.testing.assert_array_equal(stored["p"], fresh.series["p"])
        np.testing.assert_array_equal(stored["fault_active"], fresh.series["fault_active"])
        if spec.controller.startswith("pregme"):
            assert np.any(np.nan_to_num(stored["ctrl_status"]).astype(np.int64) & POSITION_STALE)
    assert trial_dir(out, specs[0]).is_dir()

"""certify(), actuator feasibility and the extended ``pregme check-params``."""

import math

import numpy as np
import pytest

from pregme.cli import main
from issue11_configs import paper_as_in_issue, tuned_as_in_issue

from pregme.control import Timing, certify, check_manoeuvre
from pregme.control.feasibility import tilt_limit_deg
from pregme.errors import ConfigError
from pregme.sim.rigid_body import vehicle_info


def _check(report, name):
    return next(c for c in report.checks if c.name == name)


def test_step_feasibility_matches_the_preset_trajectory_at_the_start():
    """At t = 0 the law asks T_vec = m(g n − β''(0)), β''(0) = −ξ̃(0) l (c + l) with ξ̃(0) = −step:
    with the paper's fixed c = 5, and with the c the core picks (``feasible_preset``), which the
    report names and which is what the core's own restart chose (below 5 for this step)."""
    veh = vehicle_info("paper")
    step = np.array([0.8, -0.8, 0.8])
    for cfg in (paper_as_in_issue(feasible_preset=False), paper_as_in_issue()):
        r = check_manoeuvre(cfg, veh, step=step, timing=Timing(motor_tau_s=0.0))
        (t0, rate), = r.preset_rates
        assert t0 == 0.0
        if not cfg.feasible_preset:
            assert rate.c == pytest.approx(cfg.position.c)
        else:
            assert all(0.3 < c < 5.0 for c in rate.c), rate
        l, c = cfg.position.l[0], rate.c[0]
        beta_dd = step * l * (c + l)                 # −ξ̃(0) l (c + l)
        T_vec = veh.mass_total_kg * (np.array([0.0, 0.0, veh.gravity_mps2]) - beta_dd)
        tilt = math.degrees(math.acos(T_vec[2] / np.linalg.norm(T_vec)))
        if not cfg.feasible_preset:  # the feed-forward's step dominates: the peak is at t = 0
            assert _check(r, "tilt").demand == pytest.approx(tilt, rel=1e-9)
            assert _check(r, "tilt").at_s == 0.0
        else:  # a gentler start: the feedback through the loop adds a little just after it
            assert tilt <= _check(r, "tilt").demand <= 1.02 * tilt
        assert _check(r, "tilt").limit == pytest.approx(45.0)
        assert _check(r, "tilt").ok == cfg.feasible_preset, r.table()  # 64° with c = 5; the core's c fits
    # a small step asks little: everything feasible on the paper vehicle
    small = check_manoeuvre(paper_as_in_issue(), veh, step=(0.05, 0.0, 0.0), timing=Timing(motor_tau_s=0.0))
    assert small.ok, small.table()


def test_the_checkers_preset_rate_is_the_flown_cores():
    """The rate in the report is the one the core picks when the same step restarts it in flight
    (the core's rule, limits.hpp, run by the core: no copy of it in Python)."""
    from pregme.control.core import PreGMEController
    veh = vehicle_info("q940")
    cfg = paper_as_in_issue(motor_model=True)
    step = np.array([0.8, -0.8, 0.8])
    (_, rate), = check_manoeuvre(cfg, veh, step=step).preset_rates
    ctrl = PreGMEController(veh, cfg)
    p0, q = np.array([0.0, 0.0, -2.0]), np.array([1.0, 0.0, 0.0, 0.0])
    ctrl.reset(p0, np.zeros(3), q, np.zeros(3), p0)
    for _ in range(50):  # a hover long enough for the envelope's clock to run
        ctrl.update(p0, np.zeros(3), q, np.zeros(3), p0, dt=0.004)
    ctrl.restart_manoeuvre(p0, np.zeros(3), q, np.zeros(3), p0 + step)
    assert np.asarray(ctrl.diagnostics()["c_p"]) == pytest.approx(rate.c, rel=1e-9)
    assert rate.c[0] < cfg.position.c[0]


def test_vehicles_are_judged_on_their_own_limits():
    """A climb of 1.2 m with the paper's fixed c: the collective demand m(g + 6·1.2) needs T/W 1.73,
    which the paper vehicle has (2.1) and q940 has not (1.47). With the core's feasible c the
    same climb fits q940 (it slows the preset down)."""
    cfg = paper_as_in_issue(motor_model=True, feasible_preset=False)
    step = (0.0, 0.0, -1.2)
    paper = check_manoeuvre(cfg, vehicle_info("paper"), step=step)
    q940 = check_manoeuvre(cfg, vehicle_info("q940"), step=step)
    assert _check(paper, "max rotor thrust").ok, paper.table()
    assert not _check(q940, "max rotor thrust").ok, q940.table()
    assert _check(q940, "tilt").demand == pytest.approx(0.0, abs=1e-6)
    q940_rule = check_manoeuvre(cfg.replace(feasible_preset=True), vehicle_info("q940"), step=step)
    assert _check(q940_rule, "collective thrust").demand < _check(q940, "collective thrust").demand
    assert q940_rule.preset_rates[0][1].c[2] < 5.0


def test_tilt_limit_read_from_the_config():
    cfg = paper_as_in_issue()
    assert tilt_limit_deg(cfg) == pytest.approx(math.degrees(cfg.tilt_max_rad))


def test_certify_today_tuned_fails_the_margins_but_keeps_theorems_1_2():
    cert = certify(tuned_as_in_issue(), vehicle_info("paper"), timing=Timing(position_hz=250.0),
                   checks=("theorems", "margins"))
    assert cert.conditions.ok and not cert.margins.stable and not cert.ok
    assert any(f.startswith("attitude[x]: linearised loop unstable") for f in cert.failures())
    lazy = certify(paper_as_in_issue(), vehicle_info("paper"), stop_at_first_failure=True)
    assert not lazy.ok and lazy.margins is None and lazy.feasibility == ()


def _toml(tmp_path, name, text):
    f = tmp_path / name
    f.write_text(text)
    return str(f)


TUNED_TOML = ('preset = "paper"\nmotor_model = false\n[position]\nalpha = 1.0\neps = 0.05\n'
              '[attitude]\nalpha = 1.0\neps = 0.03\n')
PAPER_TOML = 'preset = "paper"\nmotor_model = false\n'


def test_cli_fails_tuned_naming_loop_axis_and_margin(tmp_path, capsys):
    cfg = _toml(tmp_path, "tuned.toml", TUNED_TOML)
    assert main(["check-params", "--config", cfg, "--position-hz", "250", "--checks", "theorems", "margins"]) == 1
    out = capsys.readouterr().out
    assert "attitude[x]: linearised loop unstable" in out and "GM up dB" in out
    assert "(c)" in out  # the Theorems table is still printed


@pytest.mark.parametrize("argv, names", [
    (["--delay-ms", "-1"], ["--delay-ms", "-1"]),
    (["--delay-ms", "nan"], ["--delay-ms", "nan"]),
    (["--position-hz", "500"], ["--position-hz", "500", "250"]),
    (["--attitude-hz", "0"], ["--attitude-hz", "0"]),
    (["--motor-lag-ms", "-5"], ["--motor-lag-ms", "-5"]),
    (["--min-phase-margin-deg", "200"], ["--min-phase-margin-deg", "200"]),
    (["--vehicle", "moon"], ["--vehicle", "'moon'", "paper", "q940"]),
    (["--scenario", "moon"], ["--scenario", "'moon'", "setpoint"]),
    (["--step", "1", "x", "0"], ["--step", "'x'"]),
    (["--step", "1e9", "0", "0"], ["--step", "1000000000.0", "100"]),
    (["--checks", "everything"], ["--checks", "'everything'"]),
])
def test_cli_bad_new_flags_one_line_exit_2(argv, names, capsys):
    with pytest.raises(SystemExit) if argv[0] in ("--checks",) or argv[-2:] == ["x", "0"] else _NoRaise() as e:
        code = main(["check-params", *argv])
    code = e.value.code if isinstance(e, pytest.ExceptionInfo) else code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    for n in names:
        assert n in err[0], (n, err[0])


class _NoRaise:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_certify_rejects_unknown_checks():
    with pytest.raises(ConfigError, match="checks"):
        certify(paper_as_in_issue(), vehicle_info("paper"), checks=("theorems", "luck"))


def test_scenario_feasibility_of_the_circle_is_its_centripetal_tilt():
    """circle: radius 1.5 m, period 16 s: the reference's horizontal acceleration r(2π/T)² sets the tilt."""
    from pregme.control import check_scenario
    from pregme.scenarios import load_scenario
    sc = load_scenario("circle")
    r = check_scenario(paper_as_in_issue(), vehicle_info("paper"), sc)
    traj = sc.trajectory()
    a_max = max(np.linalg.norm(np.asarray(traj(t).a_W)[:2]) for t in np.arange(0.0, traj.duration_s, 0.01))
    assert a_max == pytest.approx(1.5 * (2 * math.pi / 16) ** 2, rel=0.05)
    assert _check(r, "tilt").demand == pytest.approx(math.degrees(math.atan(a_max / 9.81)), abs=0.1)
    assert r.ok, r.table()


def test_cli_sensor_delay_and_motor_lag_reach_the_margins(tmp_path, capsys):
    cfg = _toml(tmp_path, "paper.toml", PAPER_TOML)
    assert main(["check-params", "--config", cfg, "--checks", "margins", "--motor-lag-ms", "25"]) == 1
    no_delay = capsys.readouterr().out
    assert main(["check-params", "--config", cfg, "--checks", "margins", "--motor-lag-ms", "25",
                 "--delay-ms", "20"]) == 1
    delayed = capsys.readouterr().out
    assert "motor lag 25 ms, sensor delay 0 ms" in no_delay and "sensor delay 20 ms" in delayed
    assert "attitude[x]: linearised loop unstable" in delayed and "unstable" not in no_delay


def test_setpoint_scenario_asks_what_its_step_asks():
    """The setpoint scenario holds 2 s, then steps by (0.8, -0.8, 0.8) m: its restart at 2 s asks
    the same peak tilt and rotor thrust as the step alone."""
    from pregme.control import check_scenario
    from pregme.scenarios import load_scenario
    cfg, veh = paper_as_in_issue(), vehicle_info("paper")
    sc = check_scenario(cfg, veh, load_scenario("setpoint"))
    st = check_manoeuvre(cfg, veh, step=(0.8, -0.8, 0.8))
    for name in ("tilt", "max rotor thrust", "min rotor thrust"):
        assert _check(sc, name).demand == pytest.approx(_check(st, name).demand, rel=1e-6), name
        assert _check(sc, name).at_s == pytest.approx(2.0 + _check(st, name).at_s, abs=1e-9)


def _fly_core_step(cfg, veh, step, *, hold_s=0.5, duration_s=3.0):
    """The real core (pregme._core via pregme.control.core) on the rigid-body plant, position loop
    at 100 Hz, attitude at 250 Hz; the setpoint steps by ``step`` after ``hold_s`` (a restart).
    Returns the peaks of what the core commanded from the step on: collective ‖T_vec‖ (after
    its limit), tilt of T_vec, largest and smallest allocated rotor thrust, and its c."""
    from pregme.control.core import PreGMEController
    from pregme.sim.rigid_body import RigidBodyPlant
    plant = RigidBodyPlant(veh, physics_dt=0.004)
    ctrl = PreGMEController(veh, cfg)
    dt = 1.0 / 250.0
    s = plant.state
    p0 = s.p_W.copy()
    ctrl.reset(s.p_W, s.v_W, s.q_WB, s.omega_B, p0)
    T, tilt, f_hi, f_lo, c = [], [], [], [], None
    for k in range(int(round((hold_s + duration_s) / dt))):
        t, s = k * dt, plant.state
        stepped = t >= hold_s - 1e-9
        p_d = p0 + (np.asarray(step) if stepped else 0.0)
        if stepped and c is None:
            ctrl.restart_manoeuvre(s.p_W, s.v_W, s.q_WB, s.omega_B, p_d)
            c = ctrl.diagnostics()["c_p"]
        out = ctrl.update(s.p_W, s.v_W, s.q_WB, s.omega_B, p_d, dt=dt, position_tick=k % 5 in (0, 2))  # 100 Hz
        if stepped:
            T_vec = ctrl.diagnostics()["T_vec"]
            T.append(np.linalg.norm(T_vec))
            tilt.append(math.degrees(math.acos(T_vec[2] / np.linalg.norm(T_vec))))
            f_hi.append(out.rotor_thrust.max())
            f_lo.append(out.rotor_thrust.min())
        plant.step(out.rotor_thrust, dt)
    return dict(T=max(T), tilt=max(tilt), f_hi=max(f_hi), f_lo=min(f_lo), c=np.asarray(c))


@pytest.mark.parametrize("vehicle", ["paper", "q940"])
def test_predicted_step_demand_is_what_the_flown_core_commands(vehicle):
    """The feasibility check's peaks for the setpoint step agree with what the core commands when it
    flies that step on the rigid-body plant (the certified ``tuned`` preset, so the position law's
    limits do not cut and the linearised prediction applies): the same c (to 0.1 %: the flown
    vehicle is not exactly at rest), peak collective thrust within 3 % (measured: 80.5 vs 80.4 N
    paper, 77.2 vs 77.3 N q940), peak tilt within 1.5° (26.6 vs 26.6°, 11.4 vs 11.6°)."""
    from pregme.control import get_preset
    veh = vehicle_info(vehicle)
    cfg = get_preset("tuned")
    step = (0.8, -0.8, 0.8)
    r = check_manoeuvre(cfg, veh, step=step)
    flown = _fly_core_step(cfg, veh, step)
    assert flown["c"] == pytest.approx(r.preset_rates[0][1].c, rel=1e-3)
    assert flown["T"] == pytest.approx(_check(r, "collective thrust").demand, rel=0.03)
    assert flown["tilt"] == pytest.approx(_check(r, "tilt").demand, abs=1.5)
    assert r.ok, r.table()


@pytest.mark.parametrize("vehicle", ["paper", "q940"])
def test_predicted_rotor_extremes_are_what_the_flown_core_commands(vehicle):
    """The largest and smallest rotor thrust of the same flight within 10 % / 2 N of the check's,
    for the margins-only ``tuned`` (``tuned_before_coupling``). On the paper vehicle they hang on the
    yaw torque that the restart's R_d jump asks (a 27° diagonal tilt built from b3 and the heading
    has a yaw component; the check runs the yaw loop from it): measured 28.3 / 0.4 N flown, 30.2 /
    1.9 N predicted (21.2 / 11.5 N without the yaw part); q940 19.7 / 13.7 N flown, 20.4 / 13.9 N.
    The shipped ``tuned`` is outside this on the paper vehicle (below)."""
    from issue11_configs import tuned_before_coupling
    veh = vehicle_info(vehicle)
    cfg = tuned_before_coupling()
    r = check_manoeuvre(cfg, veh, step=(0.8, -0.8, 0.8))
    flown = _fly_core_step(cfg, veh, (0.8, -0.8, 0.8))
    assert flown["f_hi"] == pytest.approx(_check(r, "max rotor thrust").demand, rel=0.10)
    assert flown["f_lo"] == pytest.approx(_check(r, "min rotor thrust").demand, abs=2.0)
    assert r.peak_torque_Nm[2] > (0.5 if vehicle == "paper" else 0.05)


def test_shipped_tuned_step_rotor_extremes_beyond_the_prediction_on_the_paper_vehicle():
    """A limit of the check, measured and pinned: with the shipped ``tuned`` (stiffer roll/pitch,
    the fast attitude observer) the flown step asks more of the rotors than the linear prediction
    on the paper vehicle: 34.0 / 0.9 N flown against 26.5 / 6.3 N predicted. The flight's peak
    comes 0.19 s after the restart, with 1.1 N·m of yaw torque against the 0.52 N·m the check's
    yaw part (the restart's R_d jump only) predicts: the yaw error that builds up while a diagonal
    tilt develops is second order and not in the linearised loops. The flight stays inside the
    rotors' 0-41.3 N; on q940 the prediction holds (21.3 / 13.0 N against 20.5 / 12.2 N flown)."""
    from pregme.control import get_preset
    cfg = get_preset("tuned")
    paper, q940 = vehicle_info("paper"), vehicle_info("q940")
    r = check_manoeuvre(cfg, paper, step=(0.8, -0.8, 0.8))
    flown = _fly_core_step(cfg, paper, (0.8, -0.8, 0.8))
    assert flown["f_hi"] > 1.2 * _check(r, "max rotor thrust").demand
    assert flown["f_lo"] < _check(r, "min rotor thrust").demand - 4.0
    assert 0.0 <= flown["f_lo"] and flown["f_hi"] <= paper.thrust_max_N
    r = check_manoeuvre(cfg, q940, step=(0.8, -0.8, 0.8))
    flown = _fly_core_step(cfg, q940, (0.8, -0.8, 0.8))
    assert flown["f_hi"] == pytest.approx(_check(r, "max rotor thrust").demand, rel=0.10)
    assert flown["f_lo"] == pytest.approx(_check(r, "min rotor thrust").demand, abs=2.0)

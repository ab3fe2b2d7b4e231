"""The linearised discrete-time loop model and its margins (pregme.control.margins)."""

import math

import numpy as np
import pytest

from issue11_configs import paper_as_in_issue, tuned_as_in_issue
from pregme.control.margins import (AxisModel, Timing, analyse_margins, axis_models, expm, is_stable,
                                    loop_margins, spectral_radius, zoh)
from pregme.errors import ConfigError
from pregme.sim.rigid_body import fly, vehicle_info

TAU_LAG = 0.05
STEP = 0.004


def test_expm_and_zoh_match_closed_forms():
    A = np.array([[0.0, 1.0], [-4.0, 0.0]])  # harmonic oscillator, ω = 2
    t = 0.7
    assert np.allclose(expm(A * t), [[math.cos(2 * t), math.sin(2 * t) / 2], [-2 * math.sin(2 * t), math.cos(2 * t)]],
                       atol=1e-12)
    Phi, Gam = zoh(np.array([[-1.0 / TAU_LAG]]), np.array([[1.0 / TAU_LAG]]), STEP)  # first-order lag
    assert Phi[0, 0] == pytest.approx(math.exp(-STEP / TAU_LAG), rel=1e-12)
    assert Gam[0, 0] == pytest.approx(1.0 - math.exp(-STEP / TAU_LAG), rel=1e-12)


def _integrator_loop(KT: float, delay_steps_fixed: int = 0):
    """x+ = x + T u, u = −K x delayed: monodromy(gain, extra) of the loop broken at u."""
    def monodromy(gain, extra):
        nd = delay_steps_fixed + extra
        n = 1 + nd
        M = np.zeros((n, n), dtype=complex if isinstance(gain, complex) else float)
        # state: x, then the buffer of past x (newest first)
        M[0, 0] = 1.0
        src = nd  # index of x delayed by nd steps (0: x itself)
        M[0, src] += -gain * KT
        for i in range(1, n):
            M[i, i - 1] = 1.0
        return M
    return monodromy


def test_margins_of_a_discrete_integrator_loop_match_the_analytic_answer():
    # L(z) = KT/(z − 1): pole 1 − k KT, unstable for k > 2/KT; |L| = 1 at ω_c = 2 asin(KT/2),
    # arg L = −(π/2 + ω_c/2) so PM = π/2 − ω_c/2; an extra delay of N steps is stable iff N ω_c < PM.
    KT = 0.5
    m = loop_margins(_integrator_loop(KT), base_step_s=STEP)
    wc = 2 * math.asin(KT / 2)
    pm = math.pi / 2 - wc / 2
    assert m.stable
    assert m.gain_up_db == pytest.approx(20 * math.log10(2 / KT), abs=0.01)
    assert m.gain_down_db == -math.inf
    assert m.phase_deg == pytest.approx(math.degrees(pm), abs=0.05)
    assert m.delay_s == pytest.approx(math.floor(pm / wc) * STEP)
    # the delay verdict against the characteristic polynomial z^N (z − 1) + KT = 0
    for N in range(0, 6):
        roots = np.roots(np.concatenate([[1.0, -1.0], np.zeros(N)]) + np.concatenate([np.zeros(N + 1), [KT]]))
        assert (np.max(np.abs(roots)) < 1) == (N * STEP <= m.delay_s)


def test_an_unstable_loop_has_zero_margins():
    m = loop_margins(_integrator_loop(2.5), base_step_s=STEP)
    assert not m.stable and m.spectral_radius == pytest.approx(1.5) and m.phase_deg == 0 and m.delay_s == 0


def test_pure_attitude_loop_phase_margin_near_the_continuous_estimate():
    # yaw: a_c = −(Λ+K) ω − ΛK θ through a lag τ, no ESO compensation: continuous-time phase margin
    # at |L(jω)| = 1 of L = ((Λ+K)s + ΛK)/(s²(τs + 1)), minus the hold's ω T/2 (250 Hz).
    K, Lam, tau = 10.0, 10.0, 0.02
    m = AxisModel("yaw", Kq=K, Lq=Lam, Lw=1.0, eso_compensation=False, motor_tau_s=tau).margins("attitude")
    w = np.linspace(1, 200, 200001)
    L = ((Lam + K) * 1j * w + Lam * K) / ((1j * w) ** 2 * (tau * 1j * w + 1))
    wc = w[np.argmin(np.abs(np.abs(L) - 1))]
    pm = 180 + math.degrees(np.angle(L[np.argmin(np.abs(np.abs(L) - 1))])) - math.degrees(wc * STEP / 2)
    assert m.phase_deg == pytest.approx(pm, abs=1.0)


def test_schedule_of_100_hz_position_in_250_hz_attitude():
    # samples at 0, 10, 20 ms reach the attitude ticks at 0, 12, 20 ms: intervals of 12 and 8 ms
    assert AxisModel("horizontal", position_hz=100.0).schedule() == [True, False, False, True, False]
    assert AxisModel("horizontal", position_hz=250.0).schedule() == [True]
    with pytest.raises(ConfigError, match="position_hz"):
        AxisModel("horizontal", position_hz=300.0).schedule()


def test_model_follows_the_nonlinear_core_on_the_rigid_body_at_small_amplitude():
    """Roll torque step of 1e-3 N·m; tuned with the motor model (stable), 250/100 Hz, 50 ms lag:
    the lateral position of the linear model and of the core flying the rigid body agree."""
    veh = vehicle_info("paper")
    cfg = tuned_as_in_issue(motor_model=True)
    tau = 1e-3
    f = fly("pregme-checked", veh, config=cfg, duration_s=3.0, position_hz=100, torque_step_B=(tau, 0.0, 0.0))
    m = axis_models(cfg, veh, Timing())["horizontal_y"]
    # generic tilt θ = −roll (v_y' = g·roll = −g θ), so a roll torque is −τ/I_xx on θ''
    _, X = m.simulate(3.0, "angular", -tau / veh.inertia_base_B[0, 0])
    y_lin = X[::m.substeps, m.state_index("p")][:len(f.t)]
    y_sim = f.p_err[:, 1]
    assert np.max(np.abs(y_sim)) > 1e-6
    assert np.max(np.abs(y_lin - y_sim)) < 0.01 * np.max(np.abs(y_sim))


@pytest.mark.parametrize("model, force, torque, compare", [
    ("horizontal_x", (0.5, 0.0, 0.0), (0.0, 0.0, 0.0), "x"),      # a forward push: position x + pitch
    ("vertical", (0.0, 0.0, 0.5), (0.0, 0.0, 0.0), "z"),          # a downward push: thrust loop
    ("yaw", (0.0, 0.0, 0.0), (0.0, 0.0, 1e-3), "yaw"),            # a yaw torque: q̃_v,z ≈ ψ/2
])
def test_model_follows_the_core_on_every_axis(model, force, torque, compare):
    veh = vehicle_info("paper")
    cfg = tuned_as_in_issue(motor_model=True)
    f = fly("pregme-checked", veh, config=cfg, duration_s=2.0, force_step_W=force, torque_step_B=torque)
    m = axis_models(cfg, veh, Timing())[model]
    if compare == "yaw":
        _, X = m.simulate(2.0, "angular", torque[2] / veh.inertia_base_B[2, 2])
        lin = 0.5 * X[::m.substeps, m.state_index("th")][:len(f.t)]
        sim = f.q_err_v[:, 2]
    else:
        i = "xyz".index(compare)
        _, X = m.simulate(2.0, "accel", force[i] / veh.mass_total_kg)
        lin = X[::m.substeps, m.state_index("p")][:len(f.t)]
        sim = f.p_err[:, i]
    assert np.max(np.abs(sim)) > 1e-6
    assert np.max(np.abs(lin - sim)) < 0.02 * np.max(np.abs(sim)), np.max(np.abs(lin - sim)) / np.max(np.abs(sim))


def test_growth_rate_of_an_unstable_case_matches_the_simulation():
    """tuned, allocated ESO input, 50 ms lag, position every tick: the spectral radius per tick
    predicts how fast the rigid body's oscillation grows before it saturates."""
    veh = vehicle_info("paper")
    cfg = tuned_as_in_issue()
    timing = Timing(position_hz=250.0)
    rho = spectral_radius(axis_models(cfg, veh, timing)["horizontal_y"].monodromy())
    rate = math.log(rho) * 250.0  # 1/s
    f = fly("pregme-checked", veh, config=cfg, duration_s=3.0, position_hz=250, torque_step_B=(1e-3, 0.0, 0.0))
    grown = math.log(f.peak(f.q_err_v, 2.0, 3.0) / f.peak(f.q_err_v, 1.0, 2.0))
    assert rate > 0
    assert grown == pytest.approx(rate, rel=0.25)


@pytest.mark.parametrize("change, stable", [
    ({}, False),                                   # the issue's case
    ({"motor_model": True}, True),
    ({"omega_d_feedforward": False}, True),
    ({"omega_d_filter_s": 0.1}, True),
])
def test_issue_facts_tuned_at_50_ms_lag_position_every_tick(change, stable):
    veh = vehicle_info("paper")
    cfg = tuned_as_in_issue(**change)
    assert is_stable(cfg, veh, Timing(position_hz=250.0)) == stable


@pytest.mark.parametrize("lag, stable", [(0.03, True), (0.035, True), (0.05, False)])
def test_issue_facts_tuned_lag_threshold(lag, stable):
    cfg = tuned_as_in_issue()
    assert is_stable(cfg, vehicle_info("paper"), Timing(position_hz=250.0, motor_tau_s=lag)) == stable


def test_paper_attitude_gains_lose_stability_to_sensor_delay():
    """The delay margin of the paper's attitude loop (roll, 25 ms motor lag, motor model) is the
    delay at which the loop goes unstable."""
    veh = vehicle_info("paper")
    cfg = paper_as_in_issue(motor_model=True)
    dm = axis_models(cfg, veh, Timing(motor_tau_s=0.025))["horizontal_y"].margins("attitude").delay_s
    assert 0.005 < dm < 0.03
    assert is_stable(cfg, veh, Timing(motor_tau_s=0.025, delay_s=dm - 0.002))
    assert not is_stable(cfg, veh, Timing(motor_tau_s=0.025, delay_s=dm + 0.004))


def test_report_names_loop_axis_and_margin():
    r = analyse_margins(tuned_as_in_issue(motor_model=True), vehicle_info("paper"), Timing(position_hz=250.0))
    assert r.stable and not r.ok
    text = "\n".join(r.failures())
    assert "attitude[x]: phase margin" in text and "deg < 30 deg" in text
    assert "PM deg" in r.table() and "ESO input: motor model 50 ms" in r.table()


@pytest.mark.parametrize("kw, name", [({"position_hz": 0.0}, "position_hz"), ({"delay_s": -1e-3}, "delay_s"),
                                      ({"attitude_hz": math.nan}, "attitude_hz"),
                                      ({"motor_tau_s": -0.01}, "motor_tau_s")])
def test_bad_timing_names_the_parameter(kw, name):
    with pytest.raises(ConfigError, match=name):
        analyse_margins(paper_as_in_issue(), vehicle_info("paper"), Timing(**kw))

"""Every registered controller hovers, takes the setpoint step without arm motion, and stays
stable with the fast-swinging arm (MuJoCo plant through ``pregme.sim.runner.run_trial``).

The scenario is the shipped ``setpoint`` one (its 1.39 m step, arm profile and sensors),
shortened: 1 s of hover before the step, and the arm held still (``hold``) or swinging
(``fast_swing``, the scenario's own).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pregme.controllers.registry import CONTROLLERS

pytest.importorskip("pregme._core")
pytest.importorskip("mujoco")
from pregme.scenarios import load_scenario  # noqa: E402
from pregme.sim.runner import ExitStatus, run_trial  # noqa: E402

HOVER_S, STEP_S = 3.0, 7.0
SEED = 1


def _scenario(kind: str):
    sc = load_scenario("setpoint")
    hold, step = sc.segments
    if kind == "hover":
        segments = (dataclasses.replace(hold, duration_s=HOVER_S + 1.0),)
    else:  # the step after 1 s of hover
        segments = (dataclasses.replace(hold, duration_s=1.0), step)
    profile = "fast_swing" if kind == "swing" else "hold"
    return dataclasses.replace(sc, segments=segments,
                               arm=tuple(dataclasses.replace(a, profile=profile) for a in sc.arm))


def _tilt_deg(q: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1.0, 1.0)))


def _fly(name: str, kind: str, duration: float):
    r = run_trial(_scenario(kind), name, seed=SEED, duration_s=duration)
    assert r.status is ExitStatus.OK, f"{name} {kind}: {r.status.value} {r.message}"
    s = r.series
    e = np.linalg.norm(s["err"], axis=1)
    assert np.all(np.isfinite(s["rotor_cmd"][1:])), "a command was not finite"
    return s["t"], e, _tilt_deg(s["q"])


@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_hovers_in_place(name):
    t, e, tilt = _fly(name, "hover", HOVER_S)
    # From a 1 cm initial perturbation at rest: stays within 10 cm, nearly level.
    assert np.nanmax(e) < 0.10
    assert np.nanmax(tilt) < 10.0


#: Measured, kept visible: Baseline III (β ≡ 0) asks for the whole step at once, meets the 45° tilt
#: cap of the position law and diverges at t = 1.88 s here (seed 1). Strict: a fix shows.
_STEP_KNOWN = {"baseline-3": "Baseline III's whole-step demand meets the tilt cap and diverges (issue 11)"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=_STEP_KNOWN[n]))
                                  if n in _STEP_KNOWN else n for n in sorted(CONTROLLERS)])
def test_takes_the_setpoint_step_without_arm_motion(name):
    t, e, tilt = _fly(name, "step", STEP_S)
    assert np.nanmax(e) > 1.3                  # the step happened (1.39 m)
    last = t >= STEP_S - 1.0                   # 5–6 s after the step
    assert np.nanmean(e[last]) < 0.10
    assert np.nanmax(tilt) < 70.0


#: Measured, kept visible: Baseline III (β ≡ 0) with the observers' input through the motor lag (the
#: default of every PreGME-family controller since issue 11) lets the gripper touch the floor at
#: t = 3.18 s here (seed 1); with the commanded input (motor_model=False) it flies. Strict: a fix shows.
_SWING_KNOWN = {"baseline-3": "Baseline III with the lagged ESO input crashes after this step (issue 11)"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=_SWING_KNOWN[n]))
                                  if n in _SWING_KNOWN else n for n in sorted(CONTROLLERS)])
def test_stays_stable_with_the_fast_swinging_arm(name):
    t, e, tilt = _fly(name, "swing", STEP_S)
    last = t >= STEP_S - 1.0
    assert np.nanmean(e[last]) < 0.10
    assert np.nanmax(e[last]) < 0.15
    assert np.nanmax(tilt[t >= 3.0]) < 30.0    # no growing attitude oscillation after the step

"""One verdict on a configuration for a vehicle: Theorems 1-2, discrete-time margins, feasibility.

``certify(config, vehicle)`` runs the three checks that ``pregme check-params`` prints:

1. the conditions of Theorems 1-2 (:func:`pregme.control.conditions.check_conditions`:
   continuous time, no lag, no delay, no saturation);
2. the linearised discrete-time margins of every loop and axis at the given rates, motor lag
   and sensor delay (:func:`pregme.control.margins.analyse_margins`);
3. the actuator feasibility of each manoeuvre (:mod:`pregme.control.feasibility`).

A configuration is *certified* for that vehicle, timing and manoeuvre set only when all three
pass (DESIGN.md, "Certified means certified on the real loop").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pregme.control.conditions import DEFAULT_INITIAL_ERROR, ConditionReport, check_conditions
from pregme.control.config import PreGMEConfig
from pregme.control.feasibility import Coupling, FeasibilityReport, check_manoeuvre, check_scenario
from pregme.control.margins import DEFAULT_THRESHOLDS, MarginReport, Timing, analyse_margins
from pregme.errors import ConfigError

CHECKS = ("theorems", "margins", "feasibility")


@dataclass(frozen=True)
class Certificate:
    """The three reports (a check not run is None) and the verdict."""

    config_name: str
    vehicle_name: str
    conditions: ConditionReport | None
    margins: MarginReport | None
    feasibility: tuple[FeasibilityReport, ...]

    @property
    def ok(self) -> bool:
        return ((self.conditions is None or self.conditions.ok) and (self.margins is None or self.margins.ok)
                and all(f.ok for f in self.feasibility))

    def failures(self) -> list[str]:
        out = []
        if self.conditions is not None:
            out += self.conditions.failures()
        if self.margins is not None:
            out += self.margins.failures()
        for f in self.feasibility:
            out += f.failures()
        return out

    def table(self) -> str:
        parts = [f"config {self.config_name!r} on vehicle {self.vehicle_name!r}"]
        if self.conditions is not None:
            parts.append(self.conditions.table())
        if self.margins is not None:
            parts.append(self.margins.table())
        parts += [f.table() for f in self.feasibility]
        return "\n\n".join(parts)


def certify(config: PreGMEConfig, vehicle, *, vehicle_name: str = "", timing: Timing = Timing(),
            steps=None, scenarios=(), thresholds=DEFAULT_THRESHOLDS, checks=CHECKS,
            initial_error=DEFAULT_INITIAL_ERROR, stop_at_first_failure: bool = False,
            couplings: dict[str, Coupling] | None = None, **condition_options) -> Certificate:
    """Check ``config`` on ``vehicle`` (a ``VehicleInfo``).

    Parameters
    ----------
    timing : Timing
        Loop rates, the plant's motor lag (default: the vehicle's), sensor delay.
    steps : sequence of (3,) or None
        Setpoint steps (m, NED) for the feasibility check; default: one step of
        ``−initial_error`` (the setpoint scenario's (0.8, −0.8, 0.8) m). ``()``: none.
    scenarios : sequence of Scenario
        Scenarios (``pregme.scenarios.load_scenario``) whose references are checked too.
    couplings : dict of scenario name -> Coupling, optional
        Each scenario's coupling on the base, for its feasibility check
        (:func:`pregme.sim.coupling.scenario_couplings` measures them); a scenario without one is
        checked without coupling, and its report says so.
    thresholds : (gain dB, phase deg, delay s)
        Pass thresholds of the margins.
    checks : subset of :data:`CHECKS`
        Which checks to run.
    initial_error, condition_options
        Passed to :func:`~pregme.control.conditions.check_conditions`.
    stop_at_first_failure : bool
        Skip the remaining checks once one fails (cheap rejection, e.g. in a tuner; the verdict is
        the same, the report has only what was run).

    Raises
    ------
    ConfigError
        On any invalid argument (the message names it).
    """
    unknown = set(checks) - set(CHECKS)
    if unknown or not checks:
        raise ConfigError(f"checks={list(checks)!r}: valid: a non-empty subset of {list(CHECKS)}")
    cfg = config.validated()
    cond = marg = None
    feas: list[FeasibilityReport] = []

    def done() -> bool:
        return stop_at_first_failure and not Certificate(cfg.name, vehicle_name, cond, marg, tuple(feas)).ok

    if "theorems" in checks:
        cond = check_conditions(cfg, initial_error=initial_error, **condition_options)
    if "margins" in checks and not done():
        marg = analyse_margins(cfg, vehicle, timing, thresholds=thresholds,
                               stop_at_first_failure=stop_at_first_failure)
    if "feasibility" in checks and not done():
        if steps is None:
            steps = [tuple(-np.asarray(initial_error, dtype=float))]
        for s in steps:
            if not done():
                feas.append(check_manoeuvre(cfg, vehicle, step=s, timing=timing))
        for sc in scenarios:
            if not done():
                feas.append(check_scenario(cfg, vehicle, sc, timing=timing,
                                           coupling=(couplings or {}).get(sc.name)))
    return Certificate(cfg.name, vehicle_name, cond, marg, tuple(feas))

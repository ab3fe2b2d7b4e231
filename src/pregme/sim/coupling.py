"""The coupling a scenario puts on the base, measured in the simulator, for the feasibility check.

The checker (:mod:`pregme.control.feasibility`) drives its linearised loops with the scenario's
coupling Δ_v, Δ_ω (DESIGN.md, "Ground truth of the coupling"). This module measures it: one
reference flight of the scenario on the vehicle, with the paper's controller (``pregme``, the
paper preset), noiseless sensors, no initial perturbation, seed 0; the flight's ground-truth Δ at
the recording rate is the profile. Δ is what the arm, the payload and the cart do to the base, so
it depends on the controller only through the path flown (the cart's pull on how the vehicle
moves, the arm's reaction on the base's attitude): a reference flight, not the candidate's own,
keeps the check independent of what it judges. Measured (scratch, issue 11): the predicted peak
position error of ``tuned`` on q940's mixology, 6.7 cm against 5.7 cm flown (seed 0).
"""

from __future__ import annotations

import numpy as np

from pregme.control.feasibility import Coupling

REFERENCE_CONTROLLER = "pregme"


def record_coupling(scenario, vehicle: str = "paper") -> Coupling:
    """The coupling profile of ``scenario`` (a name or a :class:`~pregme.scenarios.Scenario`) on
    ``vehicle`` from its reference flight (module docstring).

    Raises
    ------
    ConfigError
        An unknown scenario or vehicle; a reference flight that does not end OK (the message says
        how it ended: its Δ would be that of a crash, not of the scenario).
    """
    from pregme.errors import ConfigError
    from pregme.scenarios.sensors import SensorConfig
    from pregme.sim.runner import ExitStatus, run_trial

    r = run_trial(scenario, REFERENCE_CONTROLLER, seed=0, vehicle=vehicle, sensors=SensorConfig.noiseless(),
                  perturb=False)
    if r.status is not ExitStatus.OK:
        raise ConfigError(f"coupling of scenario {r.scenario!r} on vehicle {vehicle!r}: the reference flight "
                          f"({REFERENCE_CONTROLLER}, noiseless) ended {r.status.name} ({r.message}); no profile")
    s = r.series
    return Coupling(np.asarray(s["t"]), np.asarray(s["delta_v"]), np.asarray(s["delta_w"]),
                    source=f"ground-truth Delta of a reference flight ({REFERENCE_CONTROLLER}, paper preset, "
                           f"noiseless, seed 0) of {r.scenario} on {vehicle}").validated()


def scenario_couplings(scenarios, vehicle: str = "paper") -> dict[str, Coupling]:
    """``{scenario.name: record_coupling(scenario, vehicle)}`` for each scenario object."""
    return {sc.name: record_coupling(sc, vehicle) for sc in scenarios}

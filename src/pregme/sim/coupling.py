"""The coupling a scenario puts on the base, measured in the simulator, for the feasibility check.

The checker (:mod:`pregme.control.feasibility`) drives its linearised loops with the scenario's
coupling Δ_v, Δ_ω (DESIGN.md, "Ground truth of the coupling"). This module measures it in the
*nominal flight*: the scenario flown on the vehicle by the configuration under check (``pregme``
with that config), noiseless sensors, no initial perturbation; the flight's ground-truth Δ at
the recording rate is the profile. It is seed-free (measured: seeds 0 and 5 fly it bit for bit
alike), so no evaluation seed enters a check or a tuner gate that uses it.

Why the configuration's own flight: Δ is what the arm, the payload and the cart do to the base,
and part of it answers the base's own motion (the arm's reaction to the base's angular
acceleration, the cart's pull to its path). Measured on ``tuned`` (envelope use max |e|/ρ predicted
with the coupling of the paper preset's flight, of its own, and flown noiseless): q940 mixology
position 1.35 / 1.06 / 1.04 and attitude 1.50 / 0.98 / 0.90; paper mixology position 1.47 / 0.96 /
0.90; q940 cart 1.15 / 1.13 / 1.12. Another controller's flight over-states it by a third.

The prediction is the nominal flight's: the scenario's sensor noise and perturbations add to the
envelope use (measured over seeds 0-4 against the nominal flight, ``tuned`` and the paper preset:
up to +0.23 of ρ_p and +0.28 of ρ_q, mostly where the nominal use is small).
"""

from __future__ import annotations

import numpy as np

from pregme.control.feasibility import Coupling


class NominalFlightFailed(RuntimeError):
    """The nominal flight did not end OK: the configuration does not fly the scenario at all."""


def record_coupling(scenario, vehicle: str = "paper", config=None) -> Coupling:
    """The coupling profile of ``scenario`` (a name or a :class:`~pregme.scenarios.Scenario`) on
    ``vehicle`` from the nominal flight of ``config`` (a :class:`~pregme.control.PreGMEConfig`;
    None: the paper preset). See the module docstring.

    Raises
    ------
    ConfigError
        An unknown scenario or vehicle, an invalid config.
    NominalFlightFailed
        The nominal flight did not end OK (the message says how it ended: its Δ would be that
        of a crash, not of the scenario).
    """
    from pregme.control.config import get_preset
    from pregme.scenarios.sensors import SensorConfig
    from pregme.sim.runner import ExitStatus, run_trial

    cfg = (config if config is not None else get_preset("paper")).validated()
    r = run_trial(scenario, "pregme", seed=0, vehicle=vehicle, sensors=SensorConfig.noiseless(), perturb=False,
                  controller_options={"config": cfg})
    if r.status is not ExitStatus.OK:
        raise NominalFlightFailed(f"scenario {r.scenario}: the nominal flight of config {cfg.name!r} on {vehicle} "
                                  f"ended {r.status.name} at t = {r.sim_time_s:.2f} s ({r.message})")
    s = r.series
    return Coupling(np.asarray(s["t"]), np.asarray(s["delta_v"]), np.asarray(s["delta_w"]),
                    source=f"ground-truth Delta of the nominal flight (config {cfg.name!r}, noiseless, "
                           f"unperturbed, seed 0) of {r.scenario} on {vehicle}").validated()


def scenario_couplings(scenarios, vehicle: str = "paper", config=None) -> tuple[dict[str, Coupling], list[str]]:
    """:func:`record_coupling` of each scenario: ``({name: Coupling}, [why each nominal flight
    that failed failed])``."""
    couplings, unflown = {}, []
    for sc in scenarios:
        try:
            couplings[sc.name] = record_coupling(sc, vehicle, config)
        except NominalFlightFailed as err:
            unflown.append(str(err))
    return couplings, unflown

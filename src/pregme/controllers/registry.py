"""One place that names every controller.

Each entry points at a factory ``factory(vehicle: VehicleInfo, **options) -> Controller``,
imported only when the controller is made, so listing controllers needs no MuJoCo or build.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from pregme.controllers.base import Controller
from pregme.vehicle import VehicleInfo


@dataclass(frozen=True)
class ControllerSpec:
    name: str
    factory: str  # "module:function"
    description: str
    reference: str


CONTROLLERS: dict[str, ControllerSpec] = {
    spec.name: spec
    for spec in [
        ControllerSpec("pregme", "pregme.controllers.pregme:make_pregme",
                       "PreGME with the paper's parameters (variable-gain ESOs, envelope, preset trajectory)",
                       "PreGME paper, Sections II-III"),
        ControllerSpec("pregme-tuned", "pregme.controllers.pregme:make_pregme_tuned",
                       "PreGME with faster observers that pass the Theorem 1-2 checker (not the paper's values)",
                       "PreGME paper, Sections II-III; preset 'tuned' in pregme.control.config"),
        ControllerSpec("baseline-2", "pregme.controllers.pregme:make_baseline_2",
                       "PreGME without ESO compensation (paper's Baseline II)",
                       "PreGME paper, Section IV"),
        ControllerSpec("baseline-3", "pregme.controllers.pregme:make_baseline_3",
                       "PreGME without the preset error trajectory, beta = 0 (paper's Baseline III)",
                       "PreGME paper, Section IV"),
        ControllerSpec("gme-linear", "pregme.controllers.pregme:make_gme_linear",
                       "PreGME architecture with fixed-gain linear ESOs",
                       "Han, 'From PID to ADRC', IEEE TIE 2009; Gao, ACC 2003"),
        ControllerSpec("pregme-flight", "pregme.controllers.flight:make_flight",
                       "PreGME as the public PX4 code flies it, its v1.13 port's parameters (cascade ESO on position)",
                       "reference/pregme-public-flight-code.md (PX4 v1.13 port, parameter dump)"),
        ControllerSpec("pregme-flight-latest", "pregme.controllers.flight:make_flight_latest",
                       "PreGME as the public PX4 code flies it, the module's newest defaults (preset trajectory off)",
                       "reference/pregme-public-flight-code.md (module defaults at HEAD)"),
        ControllerSpec("px4", "pregme.controllers.px4:make_px4",
                       "PX4 v1.13 multicopter cascade (paper's Baseline I)",
                       "PX4-Autopilot v1.13 mc_pos_control / mc_att_control / mc_rate_control"),
        ControllerSpec("indi", "pregme.controllers.indi:make_indi",
                       "Incremental nonlinear dynamic inversion (attitude and position)",
                       "Smeur, Chu, de Croon, JGCD 2016; Tal, Karaman, IEEE TCST 2021"),
    ]
}


def make_controller(name: str, vehicle: VehicleInfo, **options) -> Controller:
    """Build the controller registered as ``name`` for ``vehicle``.

    Raises
    ------
    ValueError
        If ``name`` is not registered (the message lists the valid names).
    """
    try:
        spec = CONTROLLERS[name]
    except KeyError:
        raise ValueError(
            f"controller={name!r} is not known; valid: {', '.join(sorted(CONTROLLERS))}") from None
    module_name, func_name = spec.factory.split(":")
    factory = getattr(importlib.import_module(module_name), func_name)
    return factory(vehicle, **options)

"""One place that names every controller.

Each entry points at a factory ``factory(vehicle: VehicleInfo, **options) -> Controller``,
imported only when the controller is made, so listing controllers needs no MuJoCo or build, and,
for the controllers a tuner may tune, at its parameter space (``"module:NAME"``, a
:class:`~pregme.controllers.space.ParameterSpace` declared next to the controller's defaults).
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
    space: str | None = None  # "module:NAME" of its ParameterSpace, if it can be tuned


CONTROLLERS: dict[str, ControllerSpec] = {
    spec.name: spec
    for spec in [
        ControllerSpec("pregme", "pregme.controllers.pregme:make_pregme",
                       "PreGME with the paper's parameters (variable-gain ESOs, envelope, preset trajectory)",
                       "PreGME paper, Sections II-III", "pregme.controllers.pregme:PREGME_SPACE"),
        ControllerSpec("pregme-checked", "pregme.controllers.pregme:make_pregme_checked",
                       "PreGME with the hand-derived preset 'tuned' (formerly `pregme-tuned`): gains, observers and "
                       "ω_d filter chosen by hand so that the extended checker (`pregme check-params`: Theorems 1-2, "
                       "margins, feasibility) passes on both vehicles; not the paper's values, and not the tuner's "
                       "`pregme (tuned)`",
                       "PreGME paper, Sections II-III; preset 'tuned' in pregme.control.config"),
        ControllerSpec("baseline-2", "pregme.controllers.pregme:make_baseline_2",
                       "PreGME without ESO compensation (paper's Baseline II)",
                       "PreGME paper, Section IV", "pregme.controllers.pregme:BASELINE_2_SPACE"),
        ControllerSpec("baseline-3", "pregme.controllers.pregme:make_baseline_3",
                       "PreGME without the preset error trajectory, beta = 0 (paper's Baseline III)",
                       "PreGME paper, Section IV", "pregme.controllers.pregme:BASELINE_3_SPACE"),
        ControllerSpec("gme-linear", "pregme.controllers.pregme:make_gme_linear",
                       "PreGME architecture with fixed-gain linear ESOs",
                       "Han, 'From PID to ADRC', IEEE TIE 2009; Gao, ACC 2003",
                       "pregme.controllers.pregme:GME_LINEAR_SPACE"),
        ControllerSpec("pregme-flight", "pregme.controllers.flight:make_flight",
                       "PreGME as the public PX4 code flies it, its v1.13 port's parameters (cascade ESO on position)",
                       "reference/pregme-public-flight-code.md (PX4 v1.13 port, parameter dump)",
                       "pregme.controllers.flight:FLIGHT_SPACE"),
        ControllerSpec("pregme-flight-latest", "pregme.controllers.flight:make_flight_latest",
                       "PreGME as the public PX4 code flies it, the module's newest defaults (preset trajectory off)",
                       "reference/pregme-public-flight-code.md (module defaults at HEAD)"),
        ControllerSpec("px4", "pregme.controllers.px4:make_px4",
                       "PX4 v1.13 multicopter cascade (paper's Baseline I)",
                       "PX4-Autopilot v1.13 mc_pos_control / mc_att_control / mc_rate_control",
                       "pregme.controllers.px4:PX4_SPACE"),
        ControllerSpec("indi", "pregme.controllers.indi:make_indi",
                       "Incremental nonlinear dynamic inversion (attitude and position)",
                       "Smeur, Chu, de Croon, JGCD 2016; Tal, Karaman, IEEE TCST 2021",
                       "pregme.controllers.indi:INDI_SPACE"),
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


def tunable_controllers() -> list[str]:
    """Names of the controllers that declare a parameter space."""
    return [name for name, spec in CONTROLLERS.items() if spec.space is not None]


def parameter_space(name: str):
    """The :class:`~pregme.controllers.space.ParameterSpace` of controller ``name``.

    Raises
    ------
    ConfigError
        If ``name`` is not registered or declares no space (the message lists those that do).
    """
    from pregme.errors import ConfigError

    spec = CONTROLLERS.get(name)
    if spec is None or spec.space is None:
        raise ConfigError(f"controller={name!r} has no parameter space; valid: {', '.join(tunable_controllers())}")
    module_name, attr = spec.space.split(":")
    return getattr(importlib.import_module(module_name), attr)

"""The PreGME controller library: thin numpy wrappers over the C++ core, configuration,
presets and the parameter checker.

Conventions: world NED, body FRD, quaternions Hamilton scalar-first ``(w, x, y, z)``, SI units.
"""

from pregme.control.certify import Certificate, certify
from pregme.control.conditions import AxisCheck, ConditionReport, check_conditions
from pregme.control.config import PRESETS, LoopConfig, PreGMEConfig, get_preset, load_config
from pregme.control.feasibility import FeasibilityReport, check_manoeuvre, check_scenario
from pregme.control.margins import MarginReport, Timing, analyse_margins, is_stable
from pregme.control.core import (
    STATUS_FLAGS,
    ControlOutput,
    PerformanceEnvelope,
    PreGMEController,
    PresetTrajectory,
    VariableGainESO,
    desired_attitude,
    status_names,
)

__all__ = [
    "PRESETS",
    "STATUS_FLAGS",
    "AxisCheck",
    "Certificate",
    "ConditionReport",
    "ControlOutput",
    "FeasibilityReport",
    "LoopConfig",
    "MarginReport",
    "PerformanceEnvelope",
    "PreGMEConfig",
    "PreGMEController",
    "PresetTrajectory",
    "Timing",
    "VariableGainESO",
    "analyse_margins",
    "certify",
    "check_conditions",
    "check_manoeuvre",
    "check_scenario",
    "desired_attitude",
    "get_preset",
    "is_stable",
    "load_config",
    "status_names",
]

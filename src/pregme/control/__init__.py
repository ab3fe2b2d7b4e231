"""The PreGME controller library: thin numpy wrappers over the C++ core, configuration,
presets and the parameter checker.

Conventions: world NED, body FRD, quaternions Hamilton scalar-first ``(w, x, y, z)``, SI units.
"""

from pregme.control.conditions import AxisCheck, ConditionReport, check_conditions
from pregme.control.config import PRESETS, LoopConfig, PreGMEConfig, get_preset, load_config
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
    "ConditionReport",
    "ControlOutput",
    "LoopConfig",
    "PerformanceEnvelope",
    "PreGMEConfig",
    "PreGMEController",
    "PresetTrajectory",
    "VariableGainESO",
    "check_conditions",
    "desired_attitude",
    "get_preset",
    "load_config",
    "status_names",
]

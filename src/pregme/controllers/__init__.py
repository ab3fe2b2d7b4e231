"""Controllers: one :class:`~pregme.controllers.base.Controller` protocol, a registry by name."""

from pregme.controllers.base import Command, Controller, Reference, SensorData
from pregme.vehicle import VehicleInfo
from pregme.controllers.registry import CONTROLLERS, ControllerSpec, make_controller

__all__ = [
    "CONTROLLERS",
    "Command",
    "Controller",
    "ControllerSpec",
    "Reference",
    "SensorData",
    "VehicleInfo",
    "make_controller",
]

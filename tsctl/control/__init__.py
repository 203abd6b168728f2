"""Controllers: classical computed torque (9)-(10) and online time-scaling (15)-(26)."""

from .computed_torque import ComputedTorque
from .controller import Controller, Diagnostics
from .gains import ScalingGains, TrackingGains
from .model import EstimatedModel
from .scaling_bounds import joint_scaling_bounds, scaling_bounds, select_scaling_acceleration
from .time_scaling import TimeScalingController
from .toppra_tracking import ToppraTracking  # toppra itself is imported only when planning

CONTROLLERS: dict[str, type[Controller]] = {
    "classical": ComputedTorque,
    "time-scaling": TimeScalingController,
    "toppra": ToppraTracking,
}

__all__ = [
    "CONTROLLERS",
    "ComputedTorque",
    "Controller",
    "Diagnostics",
    "EstimatedModel",
    "ScalingGains",
    "TimeScalingController",
    "ToppraTracking",
    "TrackingGains",
    "joint_scaling_bounds",
    "scaling_bounds",
    "select_scaling_acceleration",
]

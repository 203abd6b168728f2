"""Controllers: classical computed torque (9)-(10), online time-scaling (15)-(26), look-ahead."""

from .computed_torque import ComputedTorque
from .controller import Controller, Diagnostics
from .gains import ScalingGains, TrackingGains
from .lookahead import LookaheadController
from .model import EstimatedModel
from .scaling_bounds import joint_scaling_bounds, scaling_bounds, select_scaling_acceleration
from .time_scaling import TimeScalingController
from .toppra_tracking import ToppraTracking  # toppra itself is imported only when planning

CONTROLLERS: dict[str, type[Controller]] = {
    "classical": ComputedTorque,
    "lookahead": LookaheadController,
    "time-scaling": TimeScalingController,
    "toppra": ToppraTracking,
}

__all__ = [
    "CONTROLLERS",
    "ComputedTorque",
    "Controller",
    "Diagnostics",
    "EstimatedModel",
    "LookaheadController",
    "ScalingGains",
    "TimeScalingController",
    "ToppraTracking",
    "TrackingGains",
    "joint_scaling_bounds",
    "scaling_bounds",
    "select_scaling_acceleration",
]

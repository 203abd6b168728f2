"""tsctl: motion control of torque-constrained arms by online time-scaling of references."""

from . import numba_cache  # noqa: F401  (first: sets NUMBA_CACHE_DIR before numba compiles)
from ._version import __version__
from .control import (
    CONTROLLERS,
    ComputedTorque,
    Controller,
    LookaheadController,
    ScalingGains,
    TimeScalingController,
    ToppraTracking,
    TrackingGains,
)
from .exceptions import TsctlError
from .model_error import ModelError, estimate_and_plant, make_plant
from .reference import Reference
from .result import Metrics, Result
from .robot import Robot, load_robot
from .robot.friction import Friction
from .simulate import simulate

__all__ = [
    "CONTROLLERS",
    "ComputedTorque",
    "Controller",
    "Friction",
    "LookaheadController",
    "Metrics",
    "ModelError",
    "Reference",
    "Result",
    "Robot",
    "ScalingGains",
    "TimeScalingController",
    "ToppraTracking",
    "TrackingGains",
    "TsctlError",
    "__version__",
    "estimate_and_plant",
    "load_robot",
    "make_plant",
    "simulate",
]

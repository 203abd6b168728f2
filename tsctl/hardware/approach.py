r"""The approach move: from where the arm rests to the path's start, slowly (``--approach``).

A straight joint-space segment (:class:`tsctl.paths.PointToPoint`) with the quintic
rest-to-rest law (:class:`tsctl.timing.RestToRest`), tracked by computed torque
(:class:`tsctl.ComputedTorque`) with critically damped gains, run through the same loop,
checks and stop as the task. Its duration makes the fastest joint reach
``APPROACH_SPEED`` of its speed limit at the middle of the move (the quintic's peak
speed is :math:`1.875\,\Delta q / T`), and is at least ``MIN_TIME``.
"""

from __future__ import annotations

import numpy as np

from ..control import ComputedTorque, Controller, TrackingGains
from ..paths import PointToPoint
from ..reference import Reference
from ..robot import Robot
from ..timing import RestToRest
from .limits import ArmLimits

APPROACH_SPEED = 0.1  # [-] peak joint speed of the approach, as a fraction of the arm's limit
MIN_TIME = 2.0  # [s] shortest approach
APPROACH_GAINS = TrackingGains(kp=400.0, kv=40.0)  # [1/s²], [1/s]: ω = 20 rad/s, ζ = 1


def approach_time(q_from: np.ndarray, q_to: np.ndarray, arm: ArmLimits) -> float:
    """Duration [s] of the approach from ``q_from`` to ``q_to`` (module docstring)."""
    peak = 1.875 * np.abs(np.asarray(q_to) - np.asarray(q_from))
    return float(max(MIN_TIME, np.max(peak / (APPROACH_SPEED * np.asarray(arm.velocity)))))


def approach_controller(robot: Robot, q_from: np.ndarray, q_to: np.ndarray, arm: ArmLimits,
                        rate: float = 1000.0) -> Controller:
    """The controller of the approach from ``q_from`` to ``q_to`` [rad] on ``robot``'s model.

    Parameters
    ----------
    robot:
        The estimated model (the task's).
    q_from, q_to:
        The measured configuration and the path's start [rad].
    arm:
        The arm's limits (its speed limits set the duration).
    rate:
        Control rate [Hz].
    """
    path = PointToPoint(q_from, q_to, 1.0, 2.0)
    timing = RestToRest(1.0, 2.0, approach_time(q_from, q_to, arm))
    controller = ComputedTorque(robot, Reference(path, timing), APPROACH_GAINS, rate)
    controller.name = "approach"
    return controller

r"""The approach move: from where the arm rests to the path's start, slowly (``--approach``).

A straight joint-space segment (:class:`tsctl.paths.PointToPoint`) with the quintic
rest-to-rest law (:class:`tsctl.timing.RestToRest`), tracked by computed torque
(:class:`tsctl.ComputedTorque`), run through the same loop, checks and stop as the task.
Its duration makes the fastest joint reach ``APPROACH_SPEED`` of its speed limit at the
middle of the move (the quintic's peak speed is :math:`1.875\,\Delta q / T`), and is at
least ``MIN_TIME``.

Gains. Computed torque with :math:`K_p` gives joint :math:`i` the stiffness
:math:`\hat M_{ii} K_{p,i}` about its reference, and static friction :math:`f_i` holds it
up to :math:`f_i / (\hat M_{ii} K_{p,i})` away from it. The approach gives each joint at
least the stiffness the arm's own joint impedance has (:attr:`ArmLimits.stiffness`),
:math:`K_{p,i} = K_i / \hat M_{ii}(q_0)`, with :math:`\omega_i = \sqrt{K_{p,i}}` kept
within ``OMEGA`` (20 to 100 rad/s: :math:`\omega\Delta t \le 0.1` at 1 kHz) and
:math:`K_v = 2\sqrt{K_p}` (critically damped).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..control import ComputedTorque, Controller, TrackingGains
from ..paths import PointToPoint
from ..reference import Reference
from ..robot import Robot
from ..timing import RestToRest
from .limits import ArmLimits

APPROACH_SPEED = 0.1  # [-] peak joint speed of the approach, as a fraction of the arm's limit
MIN_TIME = 2.0  # [s] shortest approach
OMEGA = (20.0, 100.0)  # [rad/s] bandwidth range of the approach's joints


def approach_gains(robot: Robot, q: np.ndarray, arm: ArmLimits) -> TrackingGains:
    """Per-joint :math:`K_p, K_v` of the approach at ``q`` (module docstring)."""
    inertia = np.diag(pin.crba(robot.model, robot.model.createData(), robot.pin_q(q)))
    kp = np.clip(np.asarray(arm.stiffness) / inertia, OMEGA[0] ** 2, OMEGA[1] ** 2)
    return TrackingGains(tuple(float(x) for x in kp), tuple(float(x) for x in 2 * np.sqrt(kp)))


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
    path = PointToPoint(list(q_from), list(q_to), 1.0, 2.0)
    timing = RestToRest(1.0, 2.0, approach_time(q_from, q_to, arm))
    gains = approach_gains(robot, np.asarray(q_from, dtype=float), arm)
    controller = ComputedTorque(robot, Reference(path, timing), gains, rate)
    controller.name = "approach"
    return controller

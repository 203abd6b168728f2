"""Driving a real arm: any tsctl controller in the 1 kHz torque loop of libfranka.

Needs the extra ``tsctl[franka]`` (pylibfranka), imported only when an arm is connected
(:class:`~tsctl.exceptions.MissingExtra` names the extra if it is missing). The modules:

- :mod:`~tsctl.hardware.franka`: the arm through pylibfranka (:func:`connect`);
- :mod:`~tsctl.hardware.limits`: the arms' limits and the checks before the first command;
- :mod:`~tsctl.hardware.kernels`: the command within the torque and torque-rate limits;
- :mod:`~tsctl.hardware.record`: the rows recorded, the result and the loop statistics;
- :mod:`~tsctl.hardware.loop`: :func:`run_on_robot`, the loop and its stop.

See ``docs/hardware.md`` for what a user must do on a real arm.
"""

from .franka import REALTIME, FrankaArm, connect
from .limits import (
    ARMS,
    ArmLimits,
    arm_limits,
    check_in_limits,
    check_ready,
    check_scenario,
    check_start,
)
from .loop import GRAVITY_SOURCES, LoopOptions, adaptation_worker, run_on_robot
from .record import loop_statistics

__all__ = [
    "ARMS",
    "ArmLimits",
    "FrankaArm",
    "GRAVITY_SOURCES",
    "LoopOptions",
    "REALTIME",
    "adaptation_worker",
    "arm_limits",
    "check_in_limits",
    "check_ready",
    "check_scenario",
    "check_start",
    "connect",
    "loop_statistics",
    "run_on_robot",
]

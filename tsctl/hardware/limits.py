"""The arms tsctl drives and the checks made before the first command.

:data:`ARMS` holds each arm's datasheet limits (Franka's "Robot and interface
specifications"). :func:`check_scenario` compares a controller's model and reference with
them without touching the robot; :func:`check_start` compares the measured state of the
robot with the path's start. Every failure is a :class:`~tsctl.exceptions.StartRefused`
that names the joint, the value and the way out; nothing has moved then.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..control import Controller
from ..exceptions import StartRefused
from ..planning import path_period
from ..reference import Reference
from ..robot import Robot

START_TOLERANCE = 0.02  # [rad] largest |q - q_d(s0)| at which a run starts
START_SPEED = 0.02  # [rad/s] largest |qdot| at which a run starts (the arm at rest)
_SAMPLES = 2001  # configurations of the path checked against the joint ranges


@dataclass(frozen=True)
class ArmLimits:
    """An arm's limits per joint: range [rad], speed [rad/s], torque [N·m], rate [N·m/s].

    ``stiffness`` [N·m/rad] is the joint stiffness libfranka's own examples hold the arm
    with (``joint_impedance_control``), the floor of the approach move's
    (:mod:`tsctl.hardware.approach`).
    """

    name: str
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    velocity: tuple[float, ...]
    torque: tuple[float, ...]
    torque_rate: tuple[float, ...]
    stiffness: tuple[float, ...] = (600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0)


_FRANKA_TORQUE = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
ARMS: dict[str, ArmLimits] = {
    "fr3": ArmLimits(
        "fr3", (-2.7437, -1.7837, -2.9007, -3.0421, -2.8065, 0.5445, -3.0159),
        (2.7437, 1.7837, 2.9007, -0.1518, 2.8065, 4.5169, 3.0159),
        (2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26), _FRANKA_TORQUE, (1000.0,) * 7),
    "panda": ArmLimits(
        "panda", (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973),
        (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973),
        (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61), _FRANKA_TORQUE, (1000.0,) * 7),
}
"""Franka Research 3 and Franka Emika Panda (libfranka's "Limits for Panda / FR3")."""


def arm_limits(name: str | None, robot: Robot) -> ArmLimits:
    """The limits of arm ``name``, or of the arm ``robot`` is a model of (its preset's name)."""
    key = name or robot.name
    if key not in ARMS:
        raise StartRefused(f"tsctl drives a Franka arm ({', '.join(ARMS)}); the scenario's "
                           f"robot '{robot.name}' is not one: choose --robot fr3 or panda, or "
                           "name the arm your model describes with --arm")
    arm = ARMS[key]
    if robot.dof != len(arm.torque):
        raise StartRefused(f"the {arm.name} has {len(arm.torque)} joints; the scenario's robot "
                           f"controls {robot.dof} ({', '.join(robot.joint_names)}): control "
                           "all seven")
    return arm


def check_scenario(controller: Controller, arm: ArmLimits) -> list[str]:
    """Check the model's limits and the reference against ``arm``; return notes.

    Refused (:class:`~tsctl.exceptions.StartRefused`): a torque, speed or torque-rate
    limit of the model above the arm's; a configuration of the path outside the arm's
    joint range; for a controller that keeps no speed limit (``classical``), a nominal
    joint speed above the arm's. Noted: what the controllers keep themselves.
    """
    robot, reference = controller.estimate.robot, controller.reference
    names = robot.joint_names
    _at_most("torque limit", robot.torque_limit, arm.torque, names, "N·m", "--torque-limit")
    _at_most("velocity limit", _given(robot.velocity_limit), arm.velocity, names, "rad/s",
             "--velocity-limit")
    rate = robot.torque_rate_limit
    if rate is None:
        raise StartRefused(f"the scenario's robot has no torque-rate limit; the {arm.name} "
                           f"needs one: --torque-rate-limit {arm.torque_rate[0]:g}")
    _at_most("torque-rate limit", rate, arm.torque_rate, names, "N·m/s", "--torque-rate-limit")
    _path_in_range(reference, arm, names)
    notes = []
    speed = nominal_speed(reference)
    over = speed / np.asarray(arm.velocity)
    i = int(np.argmax(over))
    if over[i] > 1.0:
        if controller.velocity_limit is None:
            raise StartRefused(f"the {controller.name} controller keeps no speed limit and "
                               f"its reference moves joint '{names[i]}' at {speed[i]:.3g} rad/s,"
                               f" above the {arm.name}'s {arm.velocity[i]:g}: slow the timing "
                               "law down (--move-time, --path-speed) or use a controller that "
                               "keeps the speed limits (time-scaling, lookahead)")
        notes.append(f"the nominal reference would move joint '{names[i]}' at "
                     f"{speed[i]:.3g} rad/s, above the {arm.name}'s {arm.velocity[i]:g}: the "
                     f"{controller.name} controller slows it down to its speed limits")
    return notes


def _given(limit: np.ndarray) -> np.ndarray:
    """Velocity limits with the URDF's "not given" (0) as unlimited."""
    return np.where(limit > 0, limit, np.inf)


def _at_most(what: str, model: np.ndarray, arm: tuple[float, ...], names: tuple[str, ...],
             unit: str, flag: str) -> None:
    over = np.flatnonzero(np.asarray(model) > np.asarray(arm) * (1.0 + 1e-9))
    if over.size:
        i = int(over[0])
        raise StartRefused(f"the scenario's {what} of joint '{names[i]}' is {model[i]:.4g} "
                           f"{unit}, above the arm's {arm[i]:g}: lower it ({flag} "
                           f"{names[i]}=VALUE) or leave the robot's own")


def _path_in_range(reference: Reference, arm: ArmLimits, names: tuple[str, ...]) -> None:
    """Refuse a path with a configuration outside the arm's joint range."""
    path, timing = reference.path, reference.timing
    end = reference.s_end if reference.finite else timing.s_start + path_period(path)
    s = np.linspace(timing.s_start, end, _SAMPLES)
    q = np.array([path.evaluate(float(x))[0] for x in s])
    lower, upper = np.asarray(arm.lower), np.asarray(arm.upper)
    excess = np.maximum(lower - q, q - upper)
    k, i = np.unravel_index(int(np.argmax(excess)), excess.shape)
    if excess[k, i] > 0:
        raise StartRefused(f"the path takes joint '{names[i]}' to {q[k, i]:.4g} rad at s = "
                           f"{s[k]:.4g}, outside the {arm.name}'s range [{lower[i]:g}, "
                           f"{upper[i]:g}]: move the path inside it")


def nominal_speed(reference: Reference, samples: int = _SAMPLES) -> np.ndarray:
    """Per joint, the largest :math:`|q_d'(s(t))\\dot s(t)|` of the nominal reference [rad/s]."""
    timing, path = reference.timing, reference.path
    t_end = timing.t_end if np.isfinite(timing.t_end) else 20.0
    peak = np.zeros(path.dim)
    for t in np.linspace(0.0, t_end, samples):
        s, s_dot, _ = timing.evaluate(float(t))
        peak = np.maximum(peak, np.abs(path.evaluate(s)[1] * s_dot))
    return peak


APPROACH_HINT = "move it there, or pass --approach to move there slowly first"


def check_start(controller: Controller, q: np.ndarray, v: np.ndarray,
                tolerance: float = START_TOLERANCE, speed: float = START_SPEED,
                hint: str = APPROACH_HINT) -> float:
    """Refuse unless the arm rests at the path's start; return the largest distance [rad].

    ``q``, ``v``: the measured state. The message names the joint and the distance and
    ends with ``hint`` (default: points to ``--approach``).
    """
    reference, names = controller.reference, controller.estimate.robot.joint_names
    start = reference.path.evaluate(reference.timing.s_start)[0]
    distance = np.abs(q - start)
    i = int(np.argmax(distance))
    if distance[i] > tolerance:
        raise StartRefused(f"the arm is {distance[i]:.4g} rad from the path's start on joint "
                           f"'{names[i]}' (tolerance {tolerance:g} rad): {hint}")
    moving = np.abs(v)
    j = int(np.argmax(moving))
    if moving[j] > speed:
        raise StartRefused(f"the arm is moving: joint '{names[j]}' at {moving[j]:.3g} rad/s "
                           f"(at most {speed:g} to start); wait until it rests")
    return float(distance[i])


def check_in_limits(q: np.ndarray, arm: ArmLimits, names: tuple[str, ...]) -> None:
    """Refuse a measured configuration outside the arm's joint range (then nothing moves)."""
    excess = np.maximum(np.asarray(arm.lower) - q, q - np.asarray(arm.upper))
    i = int(np.argmax(excess))
    if not excess[i] <= 0:
        raise StartRefused(f"joint '{names[i]}' is at {q[i]:.4g} rad, outside the "
                           f"{arm.name}'s range [{arm.lower[i]:g}, {arm.upper[i]:g}]: move it "
                           "back inside (guiding mode in Desk) first")


def check_ready(state: object) -> None:
    """Refuse unless the robot is idle without errors (its mode and ``current_errors``)."""
    mode = getattr(state, "robot_mode", None)
    name = getattr(mode, "name", str(mode))
    if name != "Idle":
        raise StartRefused(f"the robot is in mode {name}, not Idle: release the user stop, "
                           "unlock the joints and clear its errors in Desk first")
    errors = getattr(state, "current_errors", None)
    if errors:
        raise StartRefused(f"the robot reports errors ({errors}): clear them in Desk first")

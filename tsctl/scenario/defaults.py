r"""Robot-dependent defaults of a scenario: the default circle, and :func:`resolve`.

The default circle for any arm (``docs/cli.md``, "Default path"):

1. **Joints.** The two controlled joints with the largest gravity torque
   :math:`|g_i(q_0)|` at the robot's initial configuration :math:`q_0` (the shoulder and
   elbow of a typical arm), in model order; when no joint carries gravity (a planar arm
   such as ``citedi_2dof``), the first two.
2. **Radius.** :math:`r_0` = 25 % of the smaller half-range of the two joints, at most
   1 rad (the paper's radius); continuous joints count as unlimited.
3. **Centre.** :math:`q_0`, with the two joints moved inside their limits by at least
   :math:`r_0`, so the whole circle is within the joint limits.
4. **Speed.** :math:`v_0` is the smallest value on a grid from 0.25 to 20 rad at which
   the nominal motion at the final path speed needs a peak torque
   :math:`\max_i |\tau_i|/\tau^{max}_i \ge 1.5` (inverse dynamics of the estimate;
   the paper's circle needs 1.6), so the classical controller saturates; 20 if none
   does. :math:`v_0` keeps two significant digits. Joint speeds are not part of the
   rule: where the nominal circle is faster than the URDF velocity limits, the
   controllers that can (time-scaling, look-ahead, TOPP-RA) keep within them
   (``run.velocity_limits``, default on).

A point-to-point default goes from :math:`q_0 - r_0` to :math:`q_0 + r_0` on the same
two joints (on a one-joint arm, on that joint); one that gives both ends needs no
default joints. Timing: the paper's law (39) on a circle, a 2 s rest-to-rest otherwise.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from pathlib import Path
from typing import cast

import numpy as np
import pinocchio as pin

from ..control.gains import TrackingGains
from ..exceptions import ConfigError, DefaultPathWarning, JointError
from ..reference import gravity_torque, static_margin  # noqa: F401  (robots.py reads it here)
from ..robot import Robot
from .build import order_columns, read_waypoints
from .controllers import observer_options
from .spec import GainSpec, PathSpec, Scenario, TimingSpec, check_timing_keys, default_timing

TORQUE_DEMAND = 1.5  # [-] peak |tau_i| / tau_max_i of the default circle
RADIUS_FRACTION = 0.25  # [-] of the smaller half-range
MAX_RADIUS = 1.0  # [rad]
SPEED_GRID = np.geomspace(0.25, 20.0, 60)  # [rad] candidate v0
MOVE_TIME = 2.0  # [s] default rest-to-rest duration
_SAMPLES = 120  # configurations per revolution checked for the torque demand


def default_circle_joints(robot: Robot) -> tuple[int, int]:
    """Choose the indices of the two joints of the default circle (rule 1 above)."""
    if robot.dof < 2:
        raise ConfigError(f"{robot.name} controls {robot.dof} joint; a circle needs two "
                          "(choose --path point-to-point or waypoints)")
    g = np.abs(gravity_torque(robot, robot.q_initial))
    if np.max(g) < 1e-9:
        return 0, 1
    i, j = np.argsort(-g, kind="stable")[:2]
    return (int(i), int(j)) if i < j else (int(j), int(i))


def default_move_joints(robot: Robot) -> tuple[int, ...]:
    """The joints a default point-to-point move turns: the circle's two, or the only one."""
    return (0,) if robot.dof == 1 else default_circle_joints(robot)


def default_radius(robot: Robot, joints: tuple[int, ...]) -> float:
    """:math:`r_0` [rad] (rule 2 above)."""
    lower, upper = robot.position_limits
    half = [(upper[k] - lower[k]) / 2.0 for k in joints]
    half = [h if math.isfinite(h) and h > 0 else math.inf for h in half]
    return float(min(MAX_RADIUS, RADIUS_FRACTION * min(half)))


def default_center(robot: Robot, joints: tuple[int, ...], radius: float
                   ) -> tuple[float, ...]:
    """:math:`q_0` with the circle's joints kept :math:`r_0` inside their limits."""
    lower, upper = robot.position_limits
    center = np.array(robot.q_initial, dtype=float)
    for k in joints:
        center[k] = min(max(center[k], lower[k] + radius), upper[k] - radius)
    return tuple(float(x) for x in center)


def demanding_speed(robot: Robot, joints: tuple[int, int], center: tuple[float, ...],
                    radius: float, path_speed: float) -> float:
    """:math:`v_0` [rad] of rule 4 above, for the final path speed ``path_speed`` [1/s]."""
    model, data = robot.model, robot.model.createData()
    angle = np.linspace(0.0, 2.0 * np.pi, _SAMPLES, endpoint=False)
    i, j = joints
    worst = 0.0
    for v0 in SPEED_GRID:
        w = v0 * path_speed  # [rad/s] angular rate on the circle
        worst = 0.0
        for a in angle:
            q = np.array(center)
            q[i] += radius * math.cos(a)
            q[j] += radius * math.sin(a)
            v, acc = np.zeros(robot.dof), np.zeros(robot.dof)
            v[i], v[j] = -radius * w * math.sin(a), radius * w * math.cos(a)
            acc[i], acc[j] = -radius * w * w * math.cos(a), -radius * w * w * math.sin(a)
            tau = pin.rnea(model, data, robot.pin_q(q), v, acc)
            worst = max(worst, float(np.max(np.abs(tau) / robot.torque_limit)))
        if worst >= TORQUE_DEMAND:
            return float(f"{v0:.2g}")
    warnings.warn(DefaultPathWarning(  # say so: the task will not show the torque limits
        f"the default circle of {robot.name} does not reach its torque limits under the "
        f"nominal timing: at v0 = {SPEED_GRID[-1]:g}, the fastest tried, it needs "
        f"{worst:.2f} of them at most (the rule asks {TORQUE_DEMAND}); the classical "
        "controller may not saturate: give --speed, a heavier --payload-mass or a lower "
        "--torque-limit to see the limits act"), stacklevel=2)
    return float(SPEED_GRID[-1])


def resolve(scenario: Scenario, robot: Robot) -> Scenario:
    """``scenario`` with every robot-dependent value chosen for the loaded ``robot``."""
    path = scenario.path
    timing = resolve_timing(scenario.timing, path.kind)
    for key in ("center", "start", "goal"):
        value = getattr(path, key)
        if value is not None and len(value) != robot.dof:
            raise ConfigError(f"path.{key} has {len(value)} values but {robot.name} controls "
                              f"{robot.dof} joints ({', '.join(robot.joint_names)}); give "
                              "one per joint")
    s_end = path.s_end if path.s_end is not None else timing.s_start + 1.0
    if path.kind == "circle":
        path = _resolve_circle(path, robot, timing.speed or 1.0)
    elif path.kind == "point-to-point":
        path = _resolve_point_to_point(path, robot, s_end)
    else:
        path = _resolve_waypoints(path, robot, s_end)
    gains = resolve_gains(scenario, robot)
    observer: dict[str, float | int] = {}
    if scenario.observer:  # the bandwidth and delay in use, written out like every default
        options = observer_options(scenario)
        observer = {"observer_bandwidth": float(options.bandwidth),
                    "observer_delay": int(options.delay)}
    return scenario.replace(robot=dataclasses.replace(scenario.robot, joints=robot.joint_names),
                            path=path, timing=timing, gains=gains, **observer)


def resolve_gains(scenario: Scenario, robot: Robot) -> GainSpec:
    """The scenario's gains with :math:`K_p, K_v` chosen for ``robot`` where not given.

    Neither given: the robot's own, :meth:`tsctl.control.TrackingGains.for_robot` at the
    scenario's rate; one given: the other for critical damping, :math:`K_v = 2\\sqrt{K_p}`
    (or :math:`K_p = (K_v/2)^2`), per joint.
    """
    g = scenario.gains
    kp: float | tuple[float, ...]
    kv: float | tuple[float, ...]
    if g.kp is not None and g.kv is not None:
        return g
    if g.kp is not None:
        kp_rows = TrackingGains(g.kp, 1.0).arrays(robot.dof)[0]
        kp, kv = g.kp, tuple(float(2.0 * math.sqrt(x)) for x in kp_rows)
    elif g.kv is not None:
        kv_rows = TrackingGains(1.0, g.kv).arrays(robot.dof)[1]
        kp, kv = tuple(float(0.25 * x * x) for x in kv_rows), g.kv
    else:
        rule = TrackingGains.for_robot(robot, scenario.rate)
        kp, kv = rule.kp, rule.kv
    return dataclasses.replace(g, kp=kp, kv=kv)


def resolve_timing(timing: TimingSpec, path_kind: str) -> TimingSpec:
    """The timing law chosen (or the path's default) with its values, the others cleared."""
    check_timing_keys([k for k in ("ramp_time", "speed", "move_time")
                       if getattr(timing, k) is not None], timing.kind, path_kind)
    kind = timing.kind or default_timing(path_kind)
    return dataclasses.replace(
        timing, kind=kind,
        ramp_time=(timing.ramp_time or 1.0) if kind == "paper" else None,
        speed=(timing.speed or 1.0) if kind in ("paper", "constant") else None,
        move_time=(timing.move_time or MOVE_TIME) if kind == "rest-to-rest" else None,
    )


def _resolve_circle(path: PathSpec, robot: Robot, path_speed: float) -> PathSpec:
    """A circle's joints, radius, centre and speed: those given, else rules 1-4 above."""
    names = robot.joint_names
    if path.joints is not None:
        for joint in path.joints:
            if joint not in names:
                raise JointError(joint, f"path.joints: '{joint}' is not a controlled "
                                 f"joint of {robot.name}.", names)
        pair = cast("tuple[int, int]", tuple(names.index(j) for j in path.joints))
    else:
        pair = default_circle_joints(robot)
    r0 = path.radius or default_radius(robot, pair)
    center = path.center or default_center(robot, pair, r0)
    speed = path.speed or demanding_speed(robot, pair, center, r0, path_speed)
    return dataclasses.replace(path, joints=(names[pair[0]], names[pair[1]]),
                               center=center, radius=r0, speed=speed)


def _resolve_point_to_point(path: PathSpec, robot: Robot, s_end: float) -> PathSpec:
    r"""The ends given, else :math:`q_0 \mp r_0` on the default joints."""
    start, goal = path.start, path.goal
    if start is None or goal is None:
        moved = default_move_joints(robot)
        r0 = default_radius(robot, moved)
        middle = np.array(default_center(robot, moved, r0))
        step = np.zeros(robot.dof)
        step[list(moved)] = r0
        start = start or tuple((middle - step).tolist())
        goal = goal or tuple((middle + step).tolist())
    return dataclasses.replace(path, start=start, goal=goal, s_end=s_end)


def _resolve_waypoints(path: PathSpec, robot: Robot, s_end: float) -> PathSpec:
    """The waypoints, from the file or the table, in the robot's joint order."""
    if path.file is not None:
        header, rows = read_waypoints(Path(path.file))
        points = order_columns(rows, header, robot, f"waypoint file {path.file}")
    elif path.points is not None:
        points = order_columns(path.points, None, robot, "path.points")
    else:
        raise ConfigError("path kind 'waypoints' needs path.points or path.file "
                          "(--waypoints FILE)")
    return dataclasses.replace(path, points=points, file=None, s_end=s_end)

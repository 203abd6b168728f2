"""The robot description: the :class:`Robot` record, :func:`load_robot` and their parts."""

from .friction import Friction
from .limits import resolve_velocity_limit
from .load import known_robot_names, load_robot, shipped_robot_dir
from .robot import Robot
from .units import joint_kinds

__all__ = [
    "Friction",
    "Robot",
    "joint_kinds",
    "known_robot_names",
    "load_robot",
    "resolve_velocity_limit",
    "shipped_robot_dir",
]

"""Geometric paths :math:`q_d(s)` in joint space, (4)."""

from __future__ import annotations

from .check import check_derivatives, finite_differences
from .circle import Circle
from .custom import CustomPath
from .path import Path
from .point_to_point import PointToPoint
from .spline import Spline

__all__ = [
    "Circle",
    "CustomPath",
    "Path",
    "PointToPoint",
    "Spline",
    "check_derivatives",
    "finite_differences",
]

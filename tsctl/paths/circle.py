"""The paper's circular path in two joints, section 5.2.1."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..exceptions import PathError
from .kernels import CIRCLE, circle_data
from .path import CompiledPath


class Circle(CompiledPath):
    """A circle of radius :math:`r_0` in joints ``(i, j)``, the other joints held.

    .. math::

        q_{d,i}(s) = c_i + r_0 \\cos(v_0 (s - s_r)), \\qquad
        q_{d,j}(s) = c_j + r_0 \\sin(v_0 (s - s_r))

    With ``center = 0``, ``radius = 1`` rad, ``speed = 7.5`` rad and ``s_ref = 1``
    this is the paper's path. It is periodic: defined for every :math:`s > 0`.

    Parameters
    ----------
    center:
        :math:`c`, shape (n,) [rad]; joints other than ``i, j`` stay at ``center``.
    radius:
        :math:`r_0` [rad].
    speed:
        :math:`v_0`, angle swept per unit of :math:`s` [rad].
    joints:
        Indices ``(i, j)`` of the two joints that trace the circle.
    s_ref:
        Path parameter at which the circle passes through angle 0.
    """

    def __init__(self, center: Sequence[float] | np.ndarray = (0.0, 0.0),
                 radius: float = 1.0, speed: float = 7.5, joints: tuple[int, int] = (0, 1),
                 s_ref: float = 1.0) -> None:
        self.center = np.array(center, dtype=float).reshape(-1)
        self.dim = self.center.size
        i, j = (int(k) for k in joints)
        if not (0 <= i < self.dim and 0 <= j < self.dim and i != j):
            raise PathError(f"circle joints {joints} must be two distinct indices below "
                            f"{self.dim}")
        if not (math.isfinite(radius) and radius > 0 and math.isfinite(speed) and speed > 0):
            raise PathError(f"circle radius and speed must be > 0, got {radius}, {speed}")
        if not np.all(np.isfinite(self.center)):
            raise PathError("circle center must be finite")
        self.radius, self.speed, self.joints, self.s_ref = (float(radius), float(speed),
                                                            (i, j), s_ref)
        self.s_start, self.s_end = 0.0, math.inf
        self._kind = CIRCLE
        self.kernel_data = circle_data(self.radius, self.speed, self.s_ref, (i, j), self.center)

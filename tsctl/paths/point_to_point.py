"""A straight joint-space segment from one configuration to another."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..exceptions import PathError
from .kernels import SEGMENT, segment_data
from .path import CompiledPath


class PointToPoint(CompiledPath):
    """The segment :math:`q_d(s) = q_a + \\frac{s - s_0}{s_f - s_0}(q_b - q_a)`.

    Its speed along the segment comes from the timing law: pair it with
    :class:`tsctl.timing.RestToRest` for a motion that starts and ends at rest.

    Parameters
    ----------
    q_start, q_goal:
        :math:`q_a`, :math:`q_b`, shape (n,) [rad or m]; they must differ.
    s_start, s_end:
        :math:`s_0 > 0` and :math:`s_f > s_0` (6).
    """

    def __init__(self, q_start: Sequence[float], q_goal: Sequence[float],
                 s_start: float = 1.0, s_end: float = 2.0) -> None:
        self.q_start = np.array(q_start, dtype=float).reshape(-1)
        self.q_goal = np.array(q_goal, dtype=float).reshape(-1)
        if self.q_start.shape != self.q_goal.shape:
            raise PathError(f"start has {self.q_start.size} joints, goal {self.q_goal.size}")
        if not (np.all(np.isfinite(self.q_start)) and np.all(np.isfinite(self.q_goal))):
            raise PathError("point-to-point start and goal must be finite")
        if not (math.isfinite(s_start) and math.isfinite(s_end) and s_end > s_start):
            raise PathError(f"need s_end > s_start, got [{s_start}, {s_end}]")
        if np.allclose(self.q_start, self.q_goal, rtol=0, atol=1e-12):
            raise PathError("point-to-point start and goal are the same: dq_d/ds = 0")
        self.dim = self.q_start.size
        self.s_start, self.s_end = float(s_start), float(s_end)
        self._slope = (self.q_goal - self.q_start) / (self.s_end - self.s_start)
        self._kind = SEGMENT
        self.kernel_data = segment_data(self.s_start, self.q_start, self._slope)

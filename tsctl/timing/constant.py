"""Constant path velocity."""

from __future__ import annotations

import math

from ..exceptions import PathError
from .timing_law import TimingLaw


class ConstantSpeed(TimingLaw):
    """:math:`s(t) = s_0 + v t` until :math:`s_f` (if finite), then held.

    The path velocity jumps at both ends; prefer :class:`RestToRest` to start and stop
    at rest.

    Parameters
    ----------
    speed:
        :math:`v > 0`, the path velocity [1/s].
    s_start:
        :math:`s_0 = s(0)`.
    s_end:
        :math:`s_f > s_0`; ``inf``: the law never ends (a periodic path).
    """

    def __init__(self, speed: float = 1.0, s_start: float = 1.0,
                 s_end: float = math.inf) -> None:
        if not (math.isfinite(speed) and speed > 0):
            raise PathError(f"speed must be > 0, got {speed}")
        if not s_end > s_start:
            raise PathError(f"need s_end > s_start, got [{s_start}, {s_end}]")
        self.speed, self.s_start, self.s_end = float(speed), float(s_start), float(s_end)
        self.t_end = (self.s_end - self.s_start) / self.speed

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """Return :math:`(s, \\dot s, \\ddot s)`.

        Parameters
        ----------
        t:
            Time [s].
        """
        if t >= self.t_end:
            return self.s_end, 0.0, 0.0
        return self.s_start + self.speed * t, self.speed, 0.0

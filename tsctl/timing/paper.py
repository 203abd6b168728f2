"""The paper's timing law (39): a quadratic ramp to constant path velocity."""

from __future__ import annotations

import math

from ..exceptions import PathError
from .timing_law import TimingLaw


class PaperTiming(TimingLaw):
    """Timing law (39), generalised to a ramp time :math:`T` and final speed :math:`v`.

    .. math::

        s(t) = \\begin{cases} s_0 + \\tfrac{v}{2T} t^2 & t < T \\\\
                              s_0 + v (t - T/2) & t \\ge T \\end{cases}

    With :math:`s_0 = 1`, :math:`T = 1` s and :math:`v = 1` /s this is (39) exactly.
    It never ends (``t_end = inf``): use it with a periodic path.

    Parameters
    ----------
    s_start:
        :math:`s_0`.
    ramp_time:
        :math:`T > 0` [s].
    speed:
        :math:`v > 0`, the path velocity after the ramp [1/s].
    """

    def __init__(self, s_start: float = 1.0, ramp_time: float = 1.0, speed: float = 1.0) -> None:
        if not (math.isfinite(ramp_time) and ramp_time > 0 and math.isfinite(speed)
                and speed > 0):
            raise PathError(f"ramp_time and speed must be > 0, got {ramp_time}, {speed}")
        self.s_start, self.ramp_time, self.speed = float(s_start), float(ramp_time), float(speed)
        self.s_end = self.t_end = math.inf

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """Return :math:`(s, \\dot s, \\ddot s)` of (39).

        Parameters
        ----------
        t:
            Time [s].
        """
        T, v = self.ramp_time, self.speed
        if t < T:
            return self.s_start + 0.5 * v / T * t * t, v / T * t, v / T
        return self.s_start + v * (t - 0.5 * T), v, 0.0

"""A smooth rest-to-rest timing law (quintic), for finite paths."""

from __future__ import annotations

import math

from ..exceptions import PathError
from .timing_law import TimingLaw


class RestToRest(TimingLaw):
    """Quintic rest-to-rest law from :math:`s_0` to :math:`s_f` in :math:`T` seconds.

    :math:`s(t) = s_0 + (s_f - s_0)(10\\tau^3 - 15\\tau^4 + 6\\tau^5)`, :math:`\\tau = t/T`.

    Path velocity and acceleration are zero at :math:`t = 0` and :math:`t = T`;
    :math:`s` is held at :math:`s_f` afterwards.

    Parameters
    ----------
    s_start:
        :math:`s_0`.
    s_end:
        :math:`s_f`, finite and > :math:`s_0`.
    duration:
        :math:`T > 0` [s].
    """

    def __init__(self, s_start: float = 1.0, s_end: float = 2.0, duration: float = 2.0) -> None:
        if not (math.isfinite(s_end) and s_end > s_start):
            raise PathError(f"need a finite s_end > s_start, got [{s_start}, {s_end}]")
        if not (math.isfinite(duration) and duration > 0):
            raise PathError(f"duration must be > 0, got {duration}")
        square = duration * duration
        peak = 5.78 * (s_end - s_start) / square if square > 0 else math.inf  # max |s_ddot|
        if not math.isfinite(peak):
            raise PathError(f"duration {duration:g} s is too short for a rest-to-rest motion: "
                            "its acceleration is not a finite number; give a longer one")
        self.s_start, self.s_end, self.t_end = float(s_start), float(s_end), float(duration)

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """Return :math:`(s, \\dot s, \\ddot s)`.

        Parameters
        ----------
        t:
            Time [s].
        """
        if t <= 0.0:
            return self.s_start, 0.0, 0.0
        if t >= self.t_end:
            return self.s_end, 0.0, 0.0
        T, delta = self.t_end, self.s_end - self.s_start
        x = t / T
        s = self.s_start + delta * x**3 * (10 - 15 * x + 6 * x * x)
        ds = delta / T * 30 * x * x * (1 - x) ** 2
        dds = delta / (T * T) * 60 * x * (1 - x) * (1 - 2 * x)
        return s, ds, dds

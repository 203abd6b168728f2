"""A timing law given by user callables."""

from __future__ import annotations

import math
from collections.abc import Callable

from ..exceptions import PathError
from .timing_law import TimingLaw


class CustomTiming(TimingLaw):
    """:math:`s(t)`, :math:`\\dot s(t)`, :math:`\\ddot s(t)` from three callables.

    After ``t_end`` (default never) the law holds :math:`s(t_{end})` at rest.

    Parameters
    ----------
    s, ds, dds:
        Callables of the time [s] returning :math:`s`, :math:`\\dot s` [1/s] and
        :math:`\\ddot s` [1/s²]; :math:`s_0` is ``s(0)``.
    t_end:
        Time [s] the law ends; ``inf``: never.
    """

    def __init__(self, s: Callable[[float], float], ds: Callable[[float], float],
                 dds: Callable[[float], float], t_end: float = math.inf) -> None:
        self._f = (s, ds, dds)
        self.t_end = float(t_end)
        try:
            self.s_start = float(s(0.0))
            self.s_end = float(s(t_end)) if math.isfinite(t_end) else math.inf
        except Exception as error:  # user code: any failure is reported
            raise PathError(f"custom timing law fails: {error}") from error

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """Return :math:`(s, \\dot s, \\ddot s)`.

        Parameters
        ----------
        t:
            Time [s].
        """
        if t >= self.t_end:
            return self.s_end, 0.0, 0.0
        s, ds, dds = self._f
        return float(s(t)), float(ds(t)), float(dds(t))

"""The timing-law interface: :math:`s(t)`, :math:`\\dot s(t)`, :math:`\\ddot s(t)`, (5)."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class TimingLaw(ABC):
    """A non-decreasing, piecewise twice-differentiable :math:`s : [0, t_f] \\to [s_0, s_f]`.

    Subclasses set :attr:`s_start` (:math:`s_0 = s(0)`), :attr:`s_end` and
    :attr:`t_end` (``inf`` for a law that never stops) and implement :meth:`evaluate`.
    After ``t_end`` the law holds ``s_end`` with zero velocity.
    """

    s_start: float
    s_end: float
    t_end: float

    @abstractmethod
    def evaluate(self, t: float) -> tuple[float, float, float]:
        """Return :math:`(s, \\dot s, \\ddot s)` at time ``t`` [-, 1/s, 1/s²].

        Parameters
        ----------
        t:
            Time [s].
        """

    def sample(self, t: np.ndarray) -> np.ndarray:
        """:meth:`evaluate` at each time, shape (len(t), 3).

        Parameters
        ----------
        t:
            Times [s], any shape (read flattened).
        """
        return np.array([self.evaluate(float(x)) for x in np.asarray(t).ravel()])

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(s=[{self.s_start:g}, {self.s_end:g}], "
                f"t_end={self.t_end:g})")

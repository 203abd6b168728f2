r"""A timing law given by a planner: path velocity at grid points, constant s̈ between.

TOPP-RA returns :math:`\dot s_k` at grid points :math:`s_k`; between two points it
assumes a constant path acceleration, so :math:`x = \dot s^2` is linear in :math:`s`:

.. math::

    \ddot s_k = \frac{\dot s_{k+1}^2 - \dot s_k^2}{2 (s_{k+1} - s_k)}, \qquad
    \Delta t_k = \frac{2 (s_{k+1} - s_k)}{\dot s_k + \dot s_{k+1}}

:class:`PlannedTiming` evaluates exactly this law, so the trajectory tracked is the
one the planner checked. For a periodic path it can end in a cycle repeated forever.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from ..exceptions import PathError
from ..timing import TimingLaw


class _Profile:
    r"""Constant-acceleration segments through :math:`(s_k, \dot s_k)`, from time 0."""

    def __init__(self, s: np.ndarray, sd: np.ndarray) -> None:
        s = np.asarray(s, dtype=float).reshape(-1)
        sd = np.asarray(sd, dtype=float).reshape(-1)
        if s.size < 2 or s.shape != sd.shape:
            raise PathError("a planned profile needs at least two (s, s_dot) points of "
                            "matching shape")
        ds = np.diff(s)
        if not (np.all(np.isfinite(s)) and np.all(np.isfinite(sd))):
            raise PathError("a planned profile must be finite")
        if np.any(ds <= 0) or np.any(sd < 0):
            raise PathError("a planned profile needs increasing s and s_dot >= 0")
        mean = sd[:-1] + sd[1:]
        if np.any(mean <= 0):
            k = int(np.flatnonzero(mean <= 0)[0])
            raise PathError(f"the planned path speed is zero on [{s[k]:g}, {s[k + 1]:g}]: "
                            "the path cannot be traversed under the limits")
        self.s, self.sd = s, sd
        self.sdd = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)  # s̈_k [1/s²]
        self.t = np.concatenate(([0.0], np.cumsum(2.0 * ds / mean)))  # t_k [s]
        # The same grid as Python lists: evaluate() runs once per control step, and a
        # bisection on a list costs a fraction of numpy's searchsorted on a scalar.
        self._lists = (self.t.tolist(), s.tolist(), sd.tolist(), self.sdd.tolist())

    @property
    def duration(self) -> float:
        """Time [s] from the first grid point to the last."""
        return float(self.t[-1])

    def evaluate(self, t: float) -> tuple[float, float, float]:
        r""":math:`(s, \dot s, \ddot s)` at ``t`` in ``[0, duration]``."""
        times, s, sd, sdd = self._lists
        k = min(max(bisect.bisect_right(times, t) - 1, 0), len(sdd) - 1)
        tau = t - times[k]
        u = sdd[k]
        return s[k] + sd[k] * tau + 0.5 * u * tau * tau, sd[k] + u * tau, u


class PlannedTiming(TimingLaw):
    r"""The timing law of a planned path velocity profile (see the module docstring).

    Parameters
    ----------
    s, s_dot:
        Grid points :math:`s_k` (increasing) and path velocities :math:`\dot s_k \ge 0`
        [1/s] of the traversal from ``s[0]`` to ``s[-1]``.
    cycle:
        Optional ``(s, s_dot)`` of one period of a periodic path, starting at
        ``s[-1]`` above with the same velocity. It is repeated forever after the first
        part, each time shifted by its length; the law then never ends.
        Without it, the law holds ``s[-1]`` at rest once the traversal is done.
    """

    def __init__(self, s: np.ndarray, s_dot: np.ndarray,
                 cycle: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        self.lead = _Profile(s, s_dot)
        self.s_start = float(self.lead.s[0])
        self.cycle: _Profile | None = None
        if cycle is None:
            if self.lead.sd[-1] != 0.0:
                raise PathError("a planned traversal without a cycle must end at rest")
            self.t_end = self.lead.duration
            self.s_end = float(self.lead.s[-1])
            return
        self.cycle = _Profile(*cycle)
        if not math.isclose(self.cycle.s[0], self.lead.s[-1], abs_tol=1e-12):
            raise PathError("the planned cycle must start where the first part ends")
        if not math.isclose(self.cycle.sd[0], self.lead.sd[-1], rel_tol=1e-9, abs_tol=1e-12):
            raise PathError("the planned cycle must start at the first part's final speed")
        self.period = float(self.cycle.s[-1] - self.cycle.s[0])  # path length of one cycle
        self.t_end = self.s_end = math.inf

    @property
    def duration(self) -> float:
        """Traversal time [s]; for a cyclic law, the first part plus one cycle."""
        extra = self.cycle.duration if self.cycle is not None else 0.0
        return self.lead.duration + extra

    @property
    def cycle_time(self) -> float | None:
        """Time [s] of one cycle (``None`` without a cycle)."""
        return self.cycle.duration if self.cycle is not None else None

    @property
    def cycle_mean_speed(self) -> float | None:
        r"""Mean :math:`\dot s` over one cycle, its length over its time [1/s]."""
        if self.cycle is None:
            return None
        return self.period / self.cycle.duration

    def evaluate(self, t: float) -> tuple[float, float, float]:
        r"""Return :math:`(s, \dot s, \ddot s)` at time ``t`` [s]."""
        if t <= 0.0:
            return self.s_start, float(self.lead.sd[0]), float(self.lead.sdd[0])
        if t < self.lead.duration:
            return self.lead.evaluate(t)
        if self.cycle is None:
            return self.s_end, 0.0, 0.0
        tau = t - self.lead.duration
        laps = math.floor(tau / self.cycle.duration)
        s, sd, sdd = self.cycle.evaluate(tau - laps * self.cycle.duration)
        return s + laps * self.period, sd, sdd

    def __repr__(self) -> str:
        kind = f"cycle={self.cycle_time:.4g} s" if self.cycle is not None else \
            f"t_end={self.t_end:.4g} s"
        return f"PlannedTiming(s0={self.s_start:g}, {kind}, points={self.lead.s.size})"

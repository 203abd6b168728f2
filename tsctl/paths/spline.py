"""A smooth path through joint waypoints: a cubic spline in :math:`s`."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit
from scipy.interpolate import CubicSpline

from ..exceptions import PathError
from .path import Path


class Spline(Path):
    """A :math:`C^2` cubic spline (scipy ``CubicSpline``) through waypoints.

    The knots are placed along :math:`[s_0, s_f]` in proportion to the chord length
    between waypoints, so :math:`\\|dq_d/ds\\|` stays near-uniform. Boundary
    conditions are ``"natural"`` (zero second derivative), so :math:`dq_d/ds \\ne 0`
    at the ends and the timing law decides whether the motion starts at rest.

    Parameters
    ----------
    waypoints:
        Shape (m, n), m >= 2 configurations; consecutive ones must differ.
    s_start, s_end:
        :math:`s_0 > 0`, :math:`s_f > s_0`.
    knots:
        Optional explicit increasing knots, shape (m,), from ``s_start`` to ``s_end``.
    """

    def __init__(self, waypoints: Sequence[Sequence[float]] | np.ndarray,
                 s_start: float = 1.0, s_end: float = 2.0,
                 knots: Sequence[float] | None = None) -> None:
        points = np.array(waypoints, dtype=float)
        if points.ndim != 2 or points.shape[0] < 2:
            raise PathError(f"waypoints must be an (m, n) array with m >= 2, got shape "
                            f"{points.shape}")
        if not np.all(np.isfinite(points)):
            raise PathError("waypoints must be finite")
        if not (math.isfinite(s_start) and math.isfinite(s_end) and s_end > s_start):
            raise PathError(f"need s_end > s_start, got [{s_start}, {s_end}]")
        chords = np.linalg.norm(np.diff(points, axis=0), axis=1)
        if np.any(chords < 1e-12):
            k = int(np.flatnonzero(chords < 1e-12)[0])
            raise PathError(f"waypoints {k} and {k + 1} are equal; remove the repeat")
        if knots is None:
            cum = np.concatenate(([0.0], np.cumsum(chords)))
            knots_arr = s_start + (s_end - s_start) * cum / cum[-1]
        else:
            knots_arr = np.array(knots, dtype=float)
            if knots_arr.shape != (points.shape[0],) or np.any(np.diff(knots_arr) <= 0):
                raise PathError("knots must be strictly increasing, one per waypoint")
            s_start, s_end = float(knots_arr[0]), float(knots_arr[-1])
        bc = "natural" if points.shape[0] > 2 else "not-a-knot"
        self.waypoints, self.knots = points, knots_arr
        self.dim = points.shape[1]
        self.s_start, self.s_end = float(s_start), float(s_end)
        self._q = CubicSpline(knots_arr, points, bc_type=bc)
        self._dq = self._q.derivative(1)
        self._ddq = self._q.derivative(2)
        # scipy's piecewise-polynomial coefficients, for the compiled per-step evaluation
        self._breaks = np.ascontiguousarray(self._q.x, dtype=float)
        self._coefficients = np.ascontiguousarray(self._q.c, dtype=float)  # (4, m - 1, n)

    def evaluate(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return :math:`q_d(s)`, :math:`dq_d/ds` and :math:`d^2q_d/ds^2`.

        One compiled call on the coefficients of the scipy spline (a control step calls
        this once; scipy's three calls cost about 10 µs).
        """
        n = self.dim
        q, dq, ddq = np.empty(n), np.empty(n), np.empty(n)
        cubic_at(self._coefficients, self._breaks, float(s), q, dq, ddq)
        return q, dq, ddq

    def derivatives(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised :meth:`evaluate`."""
        s = np.asarray(s, dtype=float).ravel()
        return self._q(s), self._dq(s), self._ddq(s)

    def positions(self, s: np.ndarray) -> np.ndarray:
        """Vectorised :math:`q_d`."""
        return self._q(np.asarray(s, dtype=float).ravel())


@njit(cache=True)
def cubic_at(c: np.ndarray, breaks: np.ndarray, s: float, q: np.ndarray, dq: np.ndarray,
             ddq: np.ndarray) -> None:
    """A piecewise cubic and its first two derivatives at ``s``, written to ``q, dq, ddq``.

    On interval :math:`k` (:math:`x_k \\le s < x_{k+1}`, the first or last one outside
    the breaks, as scipy's ``PPoly`` extrapolates), with :math:`h = s - x_k`:
    :math:`q = c_0 h^3 + c_1 h^2 + c_2 h + c_3`, :math:`q' = 3c_0 h^2 + 2c_1 h + c_2`,
    :math:`q'' = 6c_0 h + 2c_1`, ``c`` of shape (4, intervals, n) as scipy stores it.
    """
    k = int(np.searchsorted(breaks, s, side="right")) - 1
    k = min(max(k, 0), breaks.shape[0] - 2)
    h = s - breaks[k]
    for j in range(q.shape[0]):
        c0, c1, c2, c3 = c[0, k, j], c[1, k, j], c[2, k, j], c[3, k, j]
        q[j] = ((c0 * h + c1) * h + c2) * h + c3
        dq[j] = (3.0 * c0 * h + 2.0 * c1) * h + c2
        ddq[j] = 6.0 * c0 * h + 2.0 * c1

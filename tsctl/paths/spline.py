"""A smooth path through joint waypoints: a cubic spline in :math:`s`."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.interpolate import CubicSpline

from ..exceptions import PathError
from .kernels import CUBIC, cubic_data
from .path import CompiledPath


class Spline(CompiledPath):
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
        # (scipy's three calls cost about 10 µs; the compiled one under 1 µs)
        self._kind = CUBIC
        self.kernel_data = cubic_data(np.asarray(self._q.x, dtype=float),
                                      np.asarray(self._q.c, dtype=float))

    def derivatives(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised :meth:`evaluate`: three arrays of shape (len(s), n).

        Parameters
        ----------
        s:
            Path parameters [-], any shape (read flattened).
        """
        s = np.asarray(s, dtype=float).ravel()
        return self._q(s), self._dq(s), self._ddq(s)

    def positions(self, s: np.ndarray) -> np.ndarray:
        """Vectorised :math:`q_d`, shape (len(s), n).

        Parameters
        ----------
        s:
            Path parameters [-], any shape (read flattened).
        """
        return self._q(np.asarray(s, dtype=float).ravel())


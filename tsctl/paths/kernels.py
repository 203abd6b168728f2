"""Compiled evaluation of the shipped paths (numba), for the control steps.

A control step needs :math:`q_d, q_d', q_d''` at one value of :math:`s`. For the
shipped paths that is a few lines of arithmetic, which from Python would cost more in
allocation and dispatch than in work; the controllers' compiled steps call
:func:`path_at` themselves, and each path's :meth:`~tsctl.paths.Path.evaluate` is the
same call. A path is then described by ``kind`` (an int) and ``data`` (one float64
array), set when the path is built:

:data:`CIRCLE`
    ``[r_0, v_0, s_r, i, j, c_1, ..., c_n]`` (:class:`~tsctl.paths.Circle`).
:data:`SEGMENT`
    ``[s_0, q_{a,1}, ..., q_{a,n}, k_1, ..., k_n]`` with the slope
    :math:`k = (q_b - q_a)/(s_f - s_0)` (:class:`~tsctl.paths.PointToPoint`).
:data:`CUBIC`
    ``[m, x_1, ..., x_m, c...]``: the breaks and scipy's ``PPoly`` coefficients of shape
    ``(4, m - 1, n)``, flattened (:class:`~tsctl.paths.Spline`).
:data:`PYTHON`
    Any other path (:class:`~tsctl.paths.CustomPath`, user subclasses): the caller
    evaluates it in Python and passes the values in; ``data`` is empty.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

PYTHON, CIRCLE, SEGMENT, CUBIC = range(4)
PATH_KINDS = (PYTHON, CIRCLE, SEGMENT, CUBIC)
CIRCLE_HEAD = 5  # r_0, v_0, s_r, i, j; the centre follows


def circle_data(radius: float, speed: float, s_ref: float, joints: tuple[int, int],
                center: np.ndarray) -> np.ndarray:
    """The ``data`` of a :data:`CIRCLE` path."""
    return np.concatenate(([radius, speed, s_ref, float(joints[0]), float(joints[1])],
                           center)).astype(float)


def segment_data(s_start: float, q_start: np.ndarray, slope: np.ndarray) -> np.ndarray:
    """The ``data`` of a :data:`SEGMENT` path."""
    return np.concatenate(([s_start], q_start, slope)).astype(float)


def cubic_data(breaks: np.ndarray, coefficients: np.ndarray) -> np.ndarray:
    """The ``data`` of a :data:`CUBIC` path: breaks (m,), coefficients (4, m - 1, n)."""
    return np.concatenate(([float(breaks.size)], breaks, coefficients.ravel())).astype(float)


@njit(cache=True)
def path_at(kind: int, data: np.ndarray, s: float, q: np.ndarray, dq: np.ndarray,
            ddq: np.ndarray) -> None:
    """:math:`q_d(s), q_d'(s), q_d''(s)` of the path ``(kind, data)``, written to ``q, dq, ddq``.

    Does nothing for :data:`PYTHON` (the caller has filled them); raises ``ValueError``
    for a kind not in :data:`PATH_KINDS`.
    """
    n = q.shape[0]
    if kind == CIRCLE:
        r, v, s_ref = data[0], data[1], data[2]
        i, j = int(data[3]), int(data[4])
        angle = v * (s - s_ref)
        cos, sin = math.cos(angle), math.sin(angle)
        for k in range(n):
            q[k] = data[CIRCLE_HEAD + k]
            dq[k] = 0.0
            ddq[k] = 0.0
        q[i] += r * cos
        q[j] += r * sin
        dq[i] = -r * v * sin
        dq[j] = r * v * cos
        ddq[i] = -r * v * v * cos
        ddq[j] = -r * v * v * sin
    elif kind == SEGMENT:
        h = s - data[0]
        for k in range(n):
            slope = data[1 + n + k]
            q[k] = data[1 + k] + h * slope
            dq[k] = slope
            ddq[k] = 0.0
    elif kind == CUBIC:
        m = int(data[0])
        breaks = data[1:1 + m]
        c = data[1 + m:].reshape((4, m - 1, n))
        cubic_at(c, breaks, s, q, dq, ddq)
    elif kind != PYTHON:
        raise ValueError("unknown path kind")


@njit(cache=True)
def path_on_grid(kind: int, data: np.ndarray, s: np.ndarray, q: np.ndarray, dq: np.ndarray,
                 ddq: np.ndarray) -> None:
    """:func:`path_at` at each value of ``s`` (m,), into the rows of ``q, dq, ddq`` (m, n)."""
    for k in range(s.shape[0]):
        path_at(kind, data, s[k], q[k], dq[k], ddq[k])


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

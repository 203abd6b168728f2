r"""Compiled passes of the viable set (numba): the small LP of a grid point, backward, forward.

On a uniform grid :math:`\sigma_k = \sigma_0 + k\Delta`, with :math:`x = \dot\sigma^2` and
:math:`u_\sigma = \ddot\sigma`, the command of the model on the path is, per joint
:math:`j` and row (upper / lower limit),

.. math::

    a_j u_\sigma + b_j x + c_j + w_j\sqrt{x} \in [-\mu u_j^{max}, \mu u_j^{max}]

with :math:`a, b, c, w` in command space (:math:`K^{-1}` times the torque rows of
:mod:`tsctl.planning.torque_model`; :math:`c` differs between the two rows by the
Coulomb value). Array layout: ``A, B, CU, CL, W`` of shape (N, n), one row per grid point;
``CU`` and ``CL`` are :math:`c` of the upper and lower rows; ``limit`` is
:math:`\mu u^{max}` (n,).

The LP of a grid point (collocation, as TOPP-RA's controllable sets, Pham & Pham 2018):

.. math::

    X_k = \max\{x \ge 0 : \exists u_\sigma,\ \text{rows at } \sigma_k,\
          0 \le x + 2\Delta u_\sigma \le X_{k+1},\ x \le x^{cap}_k\}

solved in closed form: every row bounds :math:`u_\sigma` above or below by an affine
function of :math:`x` (by the sign of :math:`a_j`), and :math:`x` is feasible iff every
lower bound is below every upper bound; each pair gives one linear inequality in
:math:`x`. The viscous term is bounded by its tangent at :math:`\hat x`
(:func:`tsctl.planning.torque_model.viscous_tangent`): in a backward pass at
:math:`\hat x = X_{k+1}`, else (and where that lands far from the answer) first at the
solution without it, then (:data:`VISCOUS_REFINEMENTS` times) at the last solution.
The tangent bounds :math:`\sqrt{x}` from above at any :math:`\hat x`, so each result
is conservative for the exact rows.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .torque_model import TINY_X, viscous_tangent

INFEASIBLE = -1.0  # X_k of a grid point from which no admissible motion exists
WORK_ROWS = 10  # rows of the (WORK_ROWS, n + 1) scratch of the passes
VISCOUS_REFINEMENTS = 1  # tangent bounds of the viscous term per grid point (each conservative)
TANGENT_RETRIES = 20  # lower tangent points tried where one makes the LP infeasible


@njit(cache=True, nogil=True)
def _bound(work: np.ndarray, row: int, m: int, p: float, q: float, w: float) -> None:
    """Store the bound ``p u <= q - w x`` (or ``>=``) as entry ``m`` of rows ``row..row+2``."""
    work[row, m], work[row + 1, m], work[row + 2, m] = p, q, w


@njit(cache=True, nogil=True)
def _lp(a: np.ndarray, work: np.ndarray, x_next: float, delta: float, cap: float) -> float:
    """Largest x of the LP (module docstring) for the rows in ``work`` (see :func:`_rows`).

    Rows 0-3 of ``work`` hold ``bu, hu, bl, hl``: ``a u + bu x <= hu``,
    ``a u + bl x >= hl``; rows 4-9 are scratch (n+1 columns). Each row becomes a bound
    ``p u <= q - w x`` (upper) or ``p u >= q - w x`` (lower) with ``p = |a| > 0``; an
    upper U and a lower L are compatible iff ``(p_L w_U - p_U w_L) x <= p_L q_U - p_U q_L``
    (cross-multiplied, so a small ``|a|`` loses no precision). ``x_next = inf`` leaves
    out the step to the next point (the maximum velocity curve). Returns
    :data:`INFEASIBLE` if no x >= 0 is feasible, or if a row holds a NaN.
    """
    n = a.shape[0]
    x_lo, x_hi = 0.0, cap
    n_up, n_lo = 0, 0  # upper bounds in rows 4-6, lower bounds in rows 7-9
    for j in range(n):
        aj, bu, hu, bl, hl = a[j], work[0, j], work[1, j], work[2, j], work[3, j]
        if math.isnan(aj + bu + hu + bl + hl):  # a NaN row admits nothing
            return INFEASIBLE
        if aj == 0.0:  # rows bound x only: bu x <= hu, bl x >= hl
            if bu > 0.0:
                x_hi = min(x_hi, hu / bu)
            elif bu < 0.0:
                x_lo = max(x_lo, hu / bu)
            elif hu < 0.0:
                return INFEASIBLE
            if bl > 0.0:
                x_lo = max(x_lo, hl / bl)
            elif bl < 0.0:
                x_hi = min(x_hi, hl / bl)
            elif hl > 0.0:
                return INFEASIBLE
            continue
        if aj > 0.0:
            _bound(work, 4, n_up, aj, hu, bu)
            _bound(work, 7, n_lo, aj, hl, bl)
        else:
            _bound(work, 7, n_lo, -aj, -hu, -bu)
            _bound(work, 4, n_up, -aj, -hl, -bl)
        n_up += 1
        n_lo += 1
    if x_next < math.inf:  # 0 <= x + 2Δu <= X_{k+1}
        _bound(work, 4, n_up, 2.0 * delta, x_next, 1.0)
        _bound(work, 7, n_lo, 2.0 * delta, 0.0, 1.0)
        n_up += 1
        n_lo += 1
    for k in range(n_up):
        pu, qu, wu = work[4, k], work[5, k], work[6, k]
        for m in range(n_lo):
            pl, ql, wl = work[7, m], work[8, m], work[9, m]
            coef, rhs = pl * wu - pu * wl, pl * qu - pu * ql  # coef x <= rhs
            if coef > 0.0:
                if rhs < x_hi * coef:
                    x_hi = rhs / coef
            elif coef < 0.0:
                if rhs < x_lo * coef:  # x >= rhs / coef > x_lo
                    x_lo = rhs / coef
            elif rhs < 0.0:
                return INFEASIBLE
    return x_hi if x_hi >= x_lo else INFEASIBLE


@njit(cache=True, nogil=True)
def _rows(k: int, root: float, A: np.ndarray, B: np.ndarray, CU: np.ndarray, CL: np.ndarray,
          W: np.ndarray, limit: np.ndarray, work: np.ndarray) -> None:
    """Rows ``bu, hu, bl, hl`` of grid point ``k`` into ``work[0:4]``, tangent at ``root``.

    ``root <= 0`` leaves the viscous term out; otherwise
    :func:`tsctl.planning.torque_model.viscous_tangent` bounds it.
    """
    n = A.shape[1]
    for j in range(n):
        work[0, j], work[2, j] = B[k, j], B[k, j]
        work[1, j], work[3, j] = CU[k, j], CL[k, j]  # c for now, limits below
    if root > 0.0:
        viscous_tangent(W[k], root, work[0], work[1], work[2], work[3])
    for j in range(n):
        work[1, j] = limit[j] - work[1, j]
        work[3, j] = -limit[j] - work[3, j]


@njit(cache=True, nogil=True)
def _tangent_lp(k: int, root: float, x_next: float, delta: float, cap: float, A: np.ndarray,
                B: np.ndarray, CU: np.ndarray, CL: np.ndarray, W: np.ndarray,
                limit: np.ndarray, work: np.ndarray) -> float:
    """:func:`_lp` of grid point ``k`` with the viscous term's tangent at ``root`` (> 0)."""
    _rows(k, root, A, B, CU, CL, W, limit, work)
    return _lp(A[k], work, x_next, delta, cap)


@njit(cache=True, nogil=True)
def point_max_x(k: int, x_next: float, delta: float, cap: float, A: np.ndarray,
                B: np.ndarray, CU: np.ndarray, CL: np.ndarray, W: np.ndarray,
                limit: np.ndarray, viscous: bool, work: np.ndarray) -> float:
    """:math:`X_k` of grid point ``k`` given :math:`X_{k+1}` = ``x_next`` (module docstring).

    ``viscous``: the point has a viscous term, bounded by its tangent (conservative at
    any tangent point). In a backward pass the tangent is taken at :math:`X_{k+1}`, next
    to the answer on a fine grid: one LP. Where that is far off (the result outside
    :math:`[X_{k+1}/2, 2X_{k+1}]`), or without a next point, the LP is solved without
    the viscous term and then :data:`VISCOUS_REFINEMENTS` times with the tangent at the
    last solution. A tangent point far above the answer can make the bound infeasible
    even where slow motion is admissible: then the tangent point is moved down (÷4,
    :data:`TANGENT_RETRIES` times), and if none is feasible the answer is rest,
    :math:`x = 0`, when rest is admissible exactly (the viscous term vanishes there);
    :data:`INFEASIBLE` only when it is not. ``work`` is a (10, n+1) scratch.
    """
    if viscous and TINY_X < x_next < math.inf:
        x = _tangent_lp(k, math.sqrt(x_next), x_next, delta, cap, A, B, CU, CL, W, limit,
                        work)
        if 0.5 * x_next <= x <= 2.0 * x_next:
            return x
    _rows(k, 0.0, A, B, CU, CL, W, limit, work)
    x = _lp(A[k], work, x_next, delta, cap)  # >= the exact answer; < 0: rest infeasible too
    if not viscous or x < 0.0:
        return x
    root = math.sqrt(max(x, TINY_X))
    for _ in range(VISCOUS_REFINEMENTS):  # each result is conservative
        y = _tangent_lp(k, root, x_next, delta, cap, A, B, CU, CL, W, limit, work)
        if y < 0.0:
            return _lower_tangent(k, root, x_next, delta, cap, A, B, CU, CL, W, limit, work)
        x, root = y, math.sqrt(max(y, TINY_X))
    return x


@njit(cache=True, nogil=True)
def _lower_tangent(k: int, root: float, x_next: float, delta: float, cap: float,
                   A: np.ndarray, B: np.ndarray, CU: np.ndarray, CL: np.ndarray,
                   W: np.ndarray, limit: np.ndarray, work: np.ndarray) -> float:
    """:func:`point_max_x` where the tangent at ``root`` makes the LP infeasible.

    Lower tangent points, then rest exactly (0, or :data:`INFEASIBLE` if not even rest
    is admissible).
    """
    for _ in range(TANGENT_RETRIES):
        root *= 0.5  # x̂ / 4
        x = _tangent_lp(k, root, x_next, delta, cap, A, B, CU, CL, W, limit, work)
        if x >= 0.0:
            return x
    _rows(k, 0.0, A, B, CU, CL, W, limit, work)  # at x = 0 the viscous term is 0: exact
    return _lp(A[k], work, x_next, delta, 0.0)


@njit(cache=True, nogil=True)
def max_velocity_curve(delta: float, cap: np.ndarray, A: np.ndarray, B: np.ndarray,
                       CU: np.ndarray, CL: np.ndarray, W: np.ndarray, limit: np.ndarray,
                       has_viscous: np.ndarray, out: np.ndarray, work: np.ndarray) -> None:
    r"""Largest :math:`x` at each grid point with some admissible :math:`u_\sigma` (the MVC)."""
    for k in range(A.shape[0]):
        out[k] = point_max_x(k, math.inf, delta, cap[k], A, B, CU, CL, W, limit,
                             has_viscous[k], work)


@njit(cache=True, nogil=True)
def backward_pass(x_end: float, delta: float, cap: np.ndarray, A: np.ndarray, B: np.ndarray,
                  CU: np.ndarray, CL: np.ndarray, W: np.ndarray, limit: np.ndarray,
                  has_viscous: np.ndarray, out: np.ndarray, work: np.ndarray) -> bool:
    r"""Controllable sets :math:`[0, X_k]` backwards from :math:`X_{N-1}` = ``x_end``.

    Returns ``False`` if some point has no admissible motion, not even at rest: that
    point gets :data:`INFEASIBLE`, and the one before it is computed without a next set
    (nothing after an infeasible point can be guaranteed; :func:`interpolate` reads
    such a point as "no bound"). ``x_end = 0`` (held at rest at the end) holds only where
    rest is admissible at the last point (:math:`x = 0`, :math:`u_\sigma = 0`); else
    that point is :data:`INFEASIBLE` too.
    """
    N = A.shape[0]
    out[N - 1] = min(x_end, cap[N - 1]) if x_end >= 0.0 else INFEASIBLE
    if x_end == 0.0:  # held at rest at the end: x = 0 and u = 0 admissible (exact rows)
        _rows(N - 1, 0.0, A, B, CU, CL, W, limit, work)
        out[N - 1] = _lp(A[N - 1], work, 0.0, delta, 0.0)
    feasible = out[N - 1] >= 0.0
    for k in range(N - 2, -1, -1):
        x_next = out[k + 1] if out[k + 1] >= 0.0 else math.inf
        out[k] = point_max_x(k, x_next, delta, cap[k], A, B, CU, CL, W, limit,
                             has_viscous[k], work)
        if out[k] < 0.0:
            out[k] = INFEASIBLE
            feasible = False
    return feasible


@njit(cache=True, nogil=True)
def periodic_pass(delta: float, cap: np.ndarray, A: np.ndarray, B: np.ndarray,
                  CU: np.ndarray, CL: np.ndarray, W: np.ndarray, limit: np.ndarray,
                  has_viscous: np.ndarray, out: np.ndarray, work: np.ndarray,
                  tol: float = 1e-12, laps: int = 100) -> bool:
    r"""Periodic controllable sets: the grid is one period, point N-1 is point 0.

    A backward pass from :math:`X_{N-1} = X^{mvc}_0`, then laps around the loop, each
    starting from the last lap's :math:`X_0`, until :math:`X_0` repeats: the fixed
    point. A lap stops early at the first point whose value equals the last lap's (relative
    ``tol``): below it nothing changes. The :math:`X_0` of successive laps do not
    increase, so the laps converge.
    """
    N = A.shape[0]
    x_end = point_max_x(0, math.inf, delta, cap[0], A, B, CU, CL, W, limit, has_viscous[0],
                        work)
    if not backward_pass(x_end if x_end >= 0.0 else math.inf, delta, cap, A, B, CU, CL, W,
                         limit, has_viscous, out, work):
        # an infeasible point cuts the loop: one more lap from the first one's X_0 is
        # the periodic set (points without admissible motion stay INFEASIBLE)
        if not backward_pass(out[0] if out[0] >= 0.0 else math.inf, delta, cap, A, B, CU,
                             CL, W, limit, has_viscous, out, work):
            out[N - 1] = out[0]
            return False
    for _ in range(laps):  # every point is feasible here; a lap keeps them so or stops
        if abs(out[0] - out[N - 1]) <= tol * max(1.0, out[N - 1]):
            break
        out[N - 1] = out[0]
        for k in range(N - 2, -1, -1):
            x = point_max_x(k, out[k + 1], delta, cap[k], A, B, CU, CL, W, limit,
                            has_viscous[k], work)
            if x < 0.0:  # rest at k cannot reach the next set: a cut, as above
                out[k] = INFEASIBLE
                backward_pass(out[0] if out[0] >= 0.0 else math.inf, delta, cap, A, B, CU,
                              CL, W, limit, has_viscous, out, work)
                out[N - 1] = out[0]
                return False
            same = abs(x - out[k]) <= tol * max(1.0, out[k])
            out[k] = x
            if same:
                break
    out[N - 1] = out[0]
    return True


@njit(cache=True, nogil=True)
def max_acceleration(k: int, x: float, A: np.ndarray, B: np.ndarray, CU: np.ndarray,
                     CL: np.ndarray, W: np.ndarray, limit: np.ndarray,
                     work: np.ndarray) -> float:
    r"""Largest admissible :math:`u_\sigma` at grid point ``k`` and :math:`x` (exact viscous)."""
    _rows(k, math.sqrt(max(x, TINY_X)), A, B, CU, CL, W, limit, work)  # tangent exact at x
    best = math.inf
    for j in range(A.shape[1]):
        aj = A[k, j]
        if aj > 0.0:
            best = min(best, (work[1, j] - work[0, j] * x) / aj)
        elif aj < 0.0:
            best = min(best, (work[3, j] - work[2, j] * x) / aj)
    return best


@njit(cache=True, nogil=True)
def forward_pass(x_start: float, delta: float, X: np.ndarray, A: np.ndarray, B: np.ndarray,
                 CU: np.ndarray, CL: np.ndarray, W: np.ndarray, limit: np.ndarray,
                 out: np.ndarray, work: np.ndarray) -> float:
    r"""Time-optimal :math:`x_k` inside the sets ``X`` from ``x_start``; returns the time [s].

    Greedy (TOPP-RA's forward pass): the largest admissible :math:`u_\sigma` at each
    point, cut so that :math:`x_{k+1} \le X_{k+1}`. Time :math:`\sum_k 2\Delta /
    (\sqrt{x_k} + \sqrt{x_{k+1}})`.
    """
    N = X.shape[0]
    out[0] = min(x_start, X[0])
    time = 0.0
    for k in range(N - 1):
        u = max_acceleration(k, out[k], A, B, CU, CL, W, limit, work)
        out[k + 1] = max(0.0, min(X[k + 1], out[k] + 2.0 * delta * u))
        time += 2.0 * delta / (math.sqrt(out[k]) + math.sqrt(out[k + 1]))
    return time


@njit(cache=True, nogil=True)
def interpolate(X: np.ndarray, s0: float, delta: float, periodic: bool,
                sigma: float) -> tuple[float, float]:
    r"""Piecewise-linear :math:`X(\sigma)` and its slope :math:`dX/d\sigma` on the grid.

    Periodic: :math:`\sigma` modulo the period ``(N-1)Δ``. Finite: 0 beyond the end,
    :math:`X_0` before the start. A segment with an :data:`INFEASIBLE` end gives
    ``(inf, 0)``: no bound there.
    """
    segments = X.shape[0] - 1
    xi = (sigma - s0) / delta
    if periodic:
        xi = xi % segments
    elif xi >= segments:
        return 0.0, 0.0
    elif xi < 0.0:
        xi = 0.0
    k = min(int(xi), segments - 1)
    if X[k] < 0.0 or X[k + 1] < 0.0:
        return math.inf, 0.0
    slope = (X[k + 1] - X[k]) / delta
    return X[k] + slope * (xi - k) * delta, slope


@njit(cache=True, nogil=True)
def regressor_rows(Y: np.ndarray, lo: int, hi: int, first: np.ndarray, theta: np.ndarray,
                   inv_gain: np.ndarray, dq: np.ndarray, up_positive: np.ndarray,
                   lo_negative: np.ndarray, friction: np.ndarray, A: np.ndarray,
                   B: np.ndarray, CU: np.ndarray, CL: np.ndarray, W: np.ndarray) -> None:
    r"""The rows ``A, B, CU, CL, W`` (N, n) of grid points ``lo..hi-1``, in place.

    ``Y`` (n, 3, p, N): the slices of :math:`a, b, g` over the inertial parameters
    ``theta`` (p,) in use, joint by joint, grid points last; ``friction`` (3, n):
    :math:`F_v, f_c^+, f_c^-` [torque units]; ``inv_gain`` :math:`K^{-1}`.
    :math:`A = K^{-1} Y_a\theta`, :math:`B = K^{-1} Y_b\theta`,
    :math:`C = K^{-1}(Y_g\theta + f_c)` with the Coulomb value of each row
    (:func:`tsctl.planning.torque_model.coulomb_directions`), :math:`W = K^{-1}F_v q_d'`.
    ``first`` (n,): joint j's slices are zero before column ``first[j]`` (a joint's
    torque does not depend on the bodies before it), which the products skip. Each
    product sums over the columns in order; the grid points, contiguous, are its
    independent lanes (vectorised, the same bits as one point at a time).
    """
    n, p, size = Y.shape[0], Y.shape[2], hi - lo
    a, b, g = np.empty(size), np.empty(size), np.empty(size)
    for j in range(n):
        a[:], b[:], g[:] = 0.0, 0.0, 0.0
        for m in range(first[j], p):
            t = theta[m]
            ya, yb, yg = Y[j, 0, m, lo:hi], Y[j, 1, m, lo:hi], Y[j, 2, m, lo:hi]
            for k in range(size):
                a[k] += ya[k] * t
                b[k] += yb[k] * t
                g[k] += yg[k] * t
        ki = inv_gain[j]
        fp, fm = friction[1, j], friction[2, j]
        for i in range(size):
            k = lo + i
            A[k, j], B[k, j] = a[i] * ki, b[i] * ki
            CU[k, j] = (g[i] + (fp if up_positive[k, j] else -fm)) * ki
            CL[k, j] = (g[i] + (-fm if lo_negative[k, j] else fp)) * ki
            W[k, j] = friction[0, j] * dq[k, j] * ki

r"""Compiled arithmetic of the identifier (numba, ``nogil``): no BLAS, no LAPACK.

The identifier's small linear algebra (the information update, the Cholesky factor and
its solves, the posterior's predictions, the filters and fits) runs here, and the
physical mode's interior point method in :mod:`.mode_kernels`, in plain loops:

- **No thread pools.** numpy's and scipy's calls go to OpenBLAS, which spreads even a
  91 × 91 solve over every core and then waits for the slowest; on a shared machine
  that wait is the tail of the control loop. These loops run on the calling thread.
- **The same numbers on every machine.** OpenBLAS picks its kernels by CPU (Haswell,
  SkylakeX, ...), and each rounds the last bits differently; an adaptive closed loop
  turns such bits into another sequence of models. Plain loops in a fixed order, with
  no fused multiply-add (numba's default, without ``fastmath``), give bit-identical
  results on any x86-64 CPU (``tests/test_identification_kernels.py`` runs an adaptive
  case under several OpenBLAS kernels and numpy dispatch levels and compares).
- **Beside the control loop.** Every kernel releases the GIL (``nogil=True``), so the
  model update runs on a worker thread in parallel with a real-time loop
  (:mod:`tsctl.identification.updater`).

Matrices are C-contiguous float64. A Cholesky factor ``L`` is lower triangular, with
:math:`A = LL^T`; only the lower triangle of a symmetric matrix is read.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

BODY = 10  # dynamic parameters per body (Pinocchio's order)


@njit(cache=True, nogil=True)
def row_dot(X: np.ndarray, i: int, Y: np.ndarray, j: int, m: int) -> float:
    """:math:`\\sum_{k<m} X_{ik}Y_{jk}`, in four interleaved partial sums (a fixed order).

    Four independent chains of additions instead of one: the same bits on every CPU
    (no reassociation by the compiler), about three times faster than one chain.
    """
    s0 = s1 = s2 = s3 = 0.0
    k = 0
    while k + 4 <= m:
        s0 += X[i, k] * Y[j, k]
        s1 += X[i, k + 1] * Y[j, k + 1]
        s2 += X[i, k + 2] * Y[j, k + 2]
        s3 += X[i, k + 3] * Y[j, k + 3]
        k += 4
    while k < m:
        s0 += X[i, k] * Y[j, k]
        k += 1
    return (s0 + s1) + (s2 + s3)


@njit(cache=True, nogil=True)
def cholesky(A: np.ndarray, L: np.ndarray) -> bool:
    """Factor the symmetric ``A`` (its lower triangle) into ``L`` (lower); False if not PD.

    The Cholesky-Banachiewicz order, row by row; ``L``'s upper triangle is zeroed.
    """
    p = A.shape[0]
    for i in range(p):
        for j in range(i + 1):
            s = A[i, j] - row_dot(L, i, L, j, j)
            if i == j:
                if not s > 0.0:  # NaN too
                    return False
                L[i, i] = math.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
        for j in range(i + 1, p):
            L[i, j] = 0.0
    return True


@njit(cache=True, nogil=True)
def cholesky_columns(A: np.ndarray, L: np.ndarray, U: np.ndarray) -> bool:
    r""":func:`cholesky` of a large ``A`` (its lower triangle), column by column; False if not PD.

    Column j of the factor is :math:`A_{\cdot j}` less :math:`L_{jk}` times each column
    k < j before it, built in row j of the scratch ``U`` (p, p), which holds
    :math:`L^T`: each update is a contiguous multiply-subtract over the rows below j,
    one independent chain per entry in the order k = 0, 1, ..., which the compiler
    vectorises without reassociating anything (the same bits on every CPU, at several
    entries per instruction). ``L`` gets the factor, its upper triangle zeroed.
    """
    p = A.shape[0]
    for j in range(p):
        row, m = U[j, j:], p - j  # slices indexed from 0: no wrap-around test per entry
        for i in range(m):
            row[i] = A[j + i, j]
        k = 0
        while k + 4 <= j:  # four columns per pass over the row, each subtracted in turn
            f0, f1, f2, f3 = U[k, j], U[k + 1, j], U[k + 2, j], U[k + 3, j]
            d0, d1, d2, d3 = U[k, j:], U[k + 1, j:], U[k + 2, j:], U[k + 3, j:]
            for i in range(m):
                row[i] = (((row[i] - f0 * d0[i]) - f1 * d1[i]) - f2 * d2[i]) - f3 * d3[i]
            k += 4
        while k < j:
            f, done = U[k, j], U[k, j:]
            for i in range(m):
                row[i] -= f * done[i]
            k += 1
        d = row[0]
        if not d > 0.0:  # NaN too
            return False
        d = math.sqrt(d)
        row[0] = d
        for i in range(1, m):
            row[i] /= d
    for i in range(p):
        for j in range(i + 1):
            L[i, j] = U[j, i]
        for j in range(i + 1, p):
            L[i, j] = 0.0
    return True


@njit(cache=True, nogil=True)
def forward(L: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``out`` = :math:`L^{-1} b` (``out`` may be ``b``)."""
    p = L.shape[0]
    for i in range(p):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * out[k]
        out[i] = s / L[i, i]


@njit(cache=True, nogil=True)
def backward(L: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``out`` = :math:`L^{-T} b` (``out`` may be ``b``)."""
    p = L.shape[0]
    for i in range(p - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, p):
            s -= L[k, i] * out[k]
        out[i] = s / L[i, i]


@njit(cache=True, nogil=True)
def cho_solve(L: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``out`` = :math:`(LL^T)^{-1} b`."""
    forward(L, b, out)
    backward(L, out, out)


@njit(cache=True, nogil=True)
def add_rows(info: np.ndarray, eta: np.ndarray, phi: np.ndarray, y: np.ndarray,
             rows: np.ndarray, scale: np.ndarray, noise: np.ndarray, x0: np.ndarray,
             forgetting: float, work: np.ndarray) -> int:
    r"""Accumulate the rows ``rows`` (bool, n) of :math:`(\Phi, y)` into :math:`\Lambda_d, \eta`.

    :math:`\tilde\Phi = \Phi\,\mathrm{diag}(s)/\sigma`, :math:`\tilde y = (y - \Phi x_0)/\sigma`;
    :math:`\Lambda_d \leftarrow \rho\Lambda_d + \tilde\Phi^T\tilde\Phi` (lower triangle) and
    :math:`\eta \leftarrow \rho\eta + \tilde\Phi^T\tilde y`, skipping the zero entries of
    each row (a joint's torque does not depend on the bodies before it). ``work``: a (p,)
    scratch. Returns the number of rows added (0: nothing changed, not even by ρ).
    """
    n, p = phi.shape
    count = 0
    for i in range(n):
        if rows[i]:
            count += 1
    if count == 0:
        return 0
    if forgetting < 1.0:
        for a in range(p):
            eta[a] *= forgetting
            for b in range(a + 1):
                info[a, b] *= forgetting
    index = np.empty(p, dtype=np.int64)
    for i in range(n):
        if not rows[i]:
            continue
        sigma = noise[i]
        r = y[i]
        nnz = 0
        for a in range(p):
            r -= phi[i, a] * x0[a]
            v = phi[i, a] * scale[a] / sigma
            work[a] = v
            if v != 0.0:
                index[nnz] = a
                nnz += 1
        r /= sigma
        for u in range(nnz):
            a = index[u]
            wa = work[a]
            eta[a] += wa * r
            for w in range(u + 1):
                b = index[w]
                info[a, b] += wa * work[b]
    return count


@njit(cache=True, nogil=True)
def posterior_mean(info: np.ndarray, eta: np.ndarray, L: np.ndarray, z: np.ndarray) -> bool:
    r""":math:`\hat z = \Lambda^{-1}\eta`, :math:`\Lambda = I + \Lambda_d`; its factor in ``L``.

    Returns False (``L``, ``z`` undefined) if :math:`\Lambda` is not positive definite.
    """
    p = info.shape[0]
    for a in range(p):
        info[a, a] += 1.0
    ok = cholesky_columns(info, L, np.empty((p, p)))
    for a in range(p):
        info[a, a] -= 1.0
    if ok:
        cho_solve(L, eta, z)
    return ok


@njit(cache=True, nogil=True)
def prediction_std(L: np.ndarray, phi: np.ndarray, scale: np.ndarray, work: np.ndarray,
                   out: np.ndarray) -> None:
    r"""Posterior standard deviation of each row of :math:`\Phi x` (``out``, n) [N·m].

    :math:`\sqrt{a\Lambda^{-1}a^T}` with :math:`a = \Phi_i\,\mathrm{diag}(s)`, i.e.
    :math:`\|L^{-1}a^T\|` (``L`` the factor of :math:`\Lambda`); ``work`` a (p,) scratch.
    """
    n, p = phi.shape
    for i in range(n):
        for a in range(p):
            work[a] = phi[i, a] * scale[a]
        forward(L, work, work)
        s = 0.0
        for a in range(p):
            s += work[a] * work[a]
        out[i] = math.sqrt(s)


@njit(cache=True, nogil=True)
def prior_std(phi: np.ndarray, scale: np.ndarray, out: np.ndarray) -> None:
    r"""Prior standard deviation of each row of :math:`\Phi x`.

    :math:`\|\Phi_i\,\mathrm{diag}(s)\|` per row.
    """
    n, p = phi.shape
    for i in range(n):
        s = 0.0
        for a in range(p):
            v = phi[i, a] * scale[a]
            s += v * v
        out[i] = math.sqrt(s)


@njit(cache=True, nogil=True)
def window_rms(phi: np.ndarray, y: np.ndarray, rows: np.ndarray, x: np.ndarray,
               noise: np.ndarray, residual: np.ndarray, noise_rms: np.ndarray) -> None:
    r"""RMS per joint of :math:`y - \Phi x` and of the rows' noise, over the valid rows.

    ``phi`` (W, n, p), ``y``, ``rows`` (bool), ``noise`` (W, n): the last W samples' rows;
    a joint without a valid row gets 0.
    """
    count_w, n, p = phi.shape
    for i in range(n):
        r2 = 0.0
        v2 = 0.0
        count = 0
        for k in range(count_w):
            if not rows[k, i]:
                continue
            r = y[k, i]
            for a in range(p):
                r -= phi[k, i, a] * x[a]
            r2 += r * r
            v2 += noise[k, i] * noise[k, i]
            count += 1
        count = max(count, 1)
        residual[i] = math.sqrt(r2 / count)
        noise_rms[i] = math.sqrt(v2 / count)


@njit(cache=True, nogil=True)
def symmetric_product(lam: np.ndarray, d: np.ndarray, out: np.ndarray) -> None:
    r"""``out`` = :math:`\Lambda d` of the symmetric ``lam`` (its lower triangle read).

    Row a of the triangle gives :math:`\sum_{b \le a}\Lambda_{ab}d_b` to entry a (four
    interleaved partial sums, :func:`row_dot`'s fixed order) and
    :math:`\Lambda_{ab}d_a` to each entry b < a (a contiguous multiply-add the
    compiler vectorises): a fixed order, one pass over the triangle.
    """
    p = d.shape[0]
    for a in range(p):
        out[a] = 0.0
    for a in range(p):
        row, da = lam[a, :a + 1], d[a]
        s0 = s1 = s2 = s3 = 0.0
        k = 0
        while k + 4 <= a + 1:
            s0 += row[k] * d[k]
            s1 += row[k + 1] * d[k + 1]
            s2 += row[k + 2] * d[k + 2]
            s3 += row[k + 3] * d[k + 3]
            k += 4
        while k <= a:
            s0 += row[k] * d[k]
            k += 1
        out[a] += (s0 + s1) + (s2 + s3)
        for b in range(a):
            out[b] += row[b] * da


@njit(cache=True, nogil=True)
def quadratic_form(lam: np.ndarray, d: np.ndarray, work: np.ndarray) -> float:
    r""":math:`d^T\Lambda d` of the symmetric ``lam`` (lower triangle read); ``work`` (p,)."""
    symmetric_product(lam, d, work)
    total = 0.0
    for a in range(d.shape[0]):
        total += d[a] * work[a]
    return total


@njit(cache=True, nogil=True)
def friction_regressor(v: np.ndarray, out: np.ndarray, stick_velocity: float = 0.0) -> None:
    r""":math:`Y_f(\dot q)` of :math:`F_v\dot q + f_c(\dot q)` into ``out`` (n, 3n), zeroed.

    A joint slower than ``stick_velocity`` gets no Coulomb column: near rest the
    friction is static, of unknown value within its bound (a resting joint's row carries
    it as noise); every row of a moving joint is faster than that.
    """
    n = v.shape[0]
    for i in range(n):
        for c in range(3 * n):
            out[i, c] = 0.0
        out[i, i] = v[i]
        if abs(v[i]) < stick_velocity:
            continue
        if v[i] >= 0.0:
            out[i, n + i] = 1.0
        else:
            out[i, 2 * n + i] = -1.0


@njit(cache=True, nogil=True)
def filter_rows(P: np.ndarray, G: np.ndarray, P_last: np.ndarray, G_last: np.ndarray,
                tau: np.ndarray, valid: np.ndarray, started: np.ndarray, a: float,
                period: float, phi: np.ndarray, y: np.ndarray) -> None:
    r"""One sample of the momentum filter (:class:`tsctl.identification.MomentumFilter`).

    :math:`\Phi_j = (P_j - P_{j-1})/T + (G_{j-1} + G_j)/2`; a valid row that had
    started is filtered, :math:`w \leftarrow a w + (1 - a)\Phi_j`, a valid row that had
    not starts at :math:`\Phi_j`; ``started`` becomes ``valid``.
    """
    n, p = phi.shape
    for i in range(n):
        if not valid[i]:
            started[i] = False
            continue
        if started[i]:
            for c in range(p):
                row = (P[i, c] - P_last[i, c]) / period + 0.5 * (G_last[i, c] + G[i, c])
                phi[i, c] = a * phi[i, c] + (1.0 - a) * row
            y[i] = a * y[i] + (1.0 - a) * tau[i]
        else:
            for c in range(p):
                phi[i, c] = (P[i, c] - P_last[i, c]) / period + 0.5 * (G_last[i, c] + G[i, c])
            y[i] = tau[i]
        started[i] = True


@njit(cache=True, nogil=True)
def dot(a: np.ndarray, b: np.ndarray) -> float:
    """:math:`a^T b` of two (m,) arrays, summed in order."""
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i] * b[i]
    return s


@njit(cache=True, nogil=True)
def convolve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The full discrete convolution of two (m,) and (k,) arrays (``numpy.convolve``)."""
    out = np.zeros(a.shape[0] + b.shape[0] - 1)
    for i in range(a.shape[0]):
        for j in range(b.shape[0]):
            out[i + j] += a[i] * b[j]
    return out


@njit(cache=True, nogil=True)
def weighted_rows(kernel: np.ndarray, ring: np.ndarray, first: int, out: np.ndarray) -> None:
    r""":math:`\sum_j \kappa_j u_{first + j}` of the ring ``ring`` (size, n), into ``out``."""
    size, n = ring.shape
    for i in range(n):
        out[i] = 0.0
    for j in range(kernel.shape[0]):
        row = (first + j) % size
        w = kernel[j]
        for i in range(n):
            out[i] += w * ring[row, i]


@njit(cache=True, nogil=True)
def ring_window(ring: np.ndarray, first: int, width: int, out: np.ndarray) -> None:
    """Rows ``first .. first + width - 1`` of the ring buffer ``ring``, oldest first."""
    size = ring.shape[0]
    for j in range(width):
        row = (first + j) % size
        for i in range(ring.shape[1]):
            out[j, i] = ring[row, i]


@njit(cache=True, nogil=True)
def row_noise(M: np.ndarray, sigma_q: np.ndarray, gain: float, out: np.ndarray) -> None:
    r""":math:`\|g\|\sqrt{\sum_j M_{ij}^2\hat\sigma_{q,j}^2}` per joint (M's upper triangle)."""
    n = sigma_q.shape[0]
    for i in range(n):
        s = 0.0
        for j in range(n):
            m = M[i, j] if j >= i else M[j, i]
            s += m * m * sigma_q[j] * sigma_q[j]
        out[i] = gain * math.sqrt(s)


@njit(cache=True, nogil=True)
def stick_test(velocities: np.ndarray, centre_row: int, stick_velocity: float,
               last_min: np.ndarray, last_sign: np.ndarray, last_max: np.ndarray,
               valid: np.ndarray, resting: np.ndarray) -> None:
    """Rows of moving joints and of resting ones (:meth:`tsctl.identification.Identifier._sample`).

    ``valid``: one sign, faster than ``stick_velocity``, over the interval's two windows
    (the Coulomb term is known); ``resting``: slower than ``stick_velocity`` over both
    (at rest: the friction is whatever static friction holds, within its bound). Updates
    ``last_min``, ``last_sign`` and ``last_max`` (the window's minimum of sign·q̇, its
    sign, and its largest |q̇|).
    """
    rows, n = velocities.shape
    for i in range(n):
        sign = 1.0 if velocities[centre_row, i] >= 0.0 else -1.0
        low = math.inf
        high = 0.0
        for r in range(rows):
            low = min(low, velocities[r, i] * sign)
            high = max(high, abs(velocities[r, i]))
        valid[i] = min(low, last_min[i]) > stick_velocity and sign == last_sign[i]
        resting[i] = max(high, last_max[i]) < stick_velocity
        last_min[i], last_sign[i], last_max[i] = low, sign, high


@njit(cache=True, nogil=True)
def momentum_terms(y0: np.ndarray, y_plus: np.ndarray, y_minus: np.ndarray, y: np.ndarray,
                   eps: float, p: int, P: np.ndarray, G: np.ndarray) -> None:
    r"""Rows P = [Y_p, 0] and G = [Y_h, ·] of the momentum form (:mod:`.regressor`).

    :math:`Y_p` = ``y0``, :math:`Y_h = Y - (Y_p(q + \epsilon\dot q) - Y_p(q -
    \epsilon\dot q))/(2\epsilon)`; only the first ``p`` columns are written.
    """
    n = y0.shape[0]
    for i in range(n):
        for c in range(p):
            P[i, c] = y0[i, c]
            G[i, c] = y[i, c] - (y_plus[i, c] - y_minus[i, c]) / (2.0 * eps)

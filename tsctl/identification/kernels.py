r"""Compiled arithmetic of the identifier (numba, ``nogil``): no BLAS, no LAPACK.

The identifier's small linear algebra (the information update, the Cholesky factor and
its solves, the posterior's predictions, the physical mode's Gauss-Newton step, the
filters and fits) runs here, in plain loops:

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
TRIL_ROWS = np.array([0, 1, 1, 2, 2, 2, 3, 3, 3, 3])  # the 10 entries of a 4x4 L, row by row
TRIL_COLS = np.array([0, 0, 1, 0, 1, 2, 0, 1, 2, 3])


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
    ok = cholesky(info, L)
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
def quadratic_form(lam: np.ndarray, d: np.ndarray, work: np.ndarray) -> float:
    r""":math:`d^T\Lambda d` of the symmetric ``lam`` (lower triangle read); ``work`` (p,)."""
    p = d.shape[0]
    for a in range(p):
        s = 0.0
        for b in range(p):
            s += (lam[a, b] if b <= a else lam[b, a]) * d[b]
        work[a] = s
    total = 0.0
    for a in range(p):
        total += d[a] * work[a]
    return total


@njit(cache=True, nogil=True)
def pseudo_inertia(theta: np.ndarray, J: np.ndarray) -> None:
    r"""The pseudo-inertia :math:`J` (4×4) of one body's θ (10,), into ``J``.

    :math:`J = [\Sigma, h; h^T, m]`, :math:`\Sigma = \tfrac12\mathrm{tr}(I)\mathbf 1 - I`
    (:func:`tsctl.identification.consistency.pseudo_inertia`).
    """
    ixx, ixy, iyy, ixz, iyz, izz = theta[4], theta[5], theta[6], theta[7], theta[8], theta[9]
    half = 0.5 * (ixx + iyy + izz)
    J[0, 0], J[1, 1], J[2, 2] = half - ixx, half - iyy, half - izz
    J[0, 1] = J[1, 0] = -ixy
    J[0, 2] = J[2, 0] = -ixz
    J[1, 2] = J[2, 1] = -iyz
    for r in range(3):
        J[r, 3] = J[3, r] = theta[1 + r]
    J[3, 3] = theta[0]


@njit(cache=True, nogil=True)
def from_pseudo_inertia(J: np.ndarray, theta: np.ndarray) -> None:
    """One body's θ (10,) of its pseudo-inertia ``J`` (inverse of :func:`pseudo_inertia`)."""
    tr = J[0, 0] + J[1, 1] + J[2, 2]
    theta[0] = J[3, 3]
    for r in range(3):
        theta[1 + r] = J[r, 3]
    theta[4] = tr - J[0, 0]
    theta[5] = -J[0, 1]
    theta[6] = tr - J[1, 1]
    theta[7] = -J[0, 2]
    theta[8] = -J[1, 2]
    theta[9] = tr - J[2, 2]


@njit(cache=True, nogil=True)
def physical_factors(x: np.ndarray, eps: np.ndarray, p: np.ndarray) -> bool:
    r"""Whether every body of ``x`` has :math:`J_b - \varepsilon_b I \succ 0`; then its L in ``p``.

    ``p`` (10·nb,): the entries of each body's Cholesky factor of
    :math:`J_b - \varepsilon_b I`, row by row; left partly written when False.
    """
    nb = eps.shape[0]
    J = np.empty((4, 4))
    L = np.empty((4, 4))
    for b in range(nb):
        pseudo_inertia(x[BODY * b:BODY * b + BODY], J)
        for r in range(4):
            J[r, r] -= eps[b]
        if not cholesky(J, L):
            return False
        for k in range(BODY):
            p[BODY * b + k] = L[TRIL_ROWS[k], TRIL_COLS[k]]
    return True


@njit(cache=True, nogil=True)
def body_thetas(p: np.ndarray, eps: np.ndarray, theta: np.ndarray, jac: np.ndarray) -> None:
    r"""θ and :math:`d\theta/dp` of every body with :math:`J_b = \varepsilon_b I + L_bL_b^T`.

    ``p`` (10·nb,) the entries of the :math:`L_b`, row by row; ``theta`` (10·nb,);
    ``jac`` (nb, 10, 10), ``jac[b, i, k]`` = :math:`\partial\theta_{b,i}/\partial p_{b,k}`
    (:func:`tsctl.identification.constrained.body_theta`).
    """
    nb = eps.shape[0]
    L = np.zeros((4, 4))
    J = np.empty((4, 4))
    dJ = np.empty((4, 4))
    column = np.empty(BODY)
    for b in range(nb):
        for k in range(BODY):
            L[TRIL_ROWS[k], TRIL_COLS[k]] = p[BODY * b + k]
        for r in range(4):
            for c in range(4):
                s = 0.0
                for m in range(4):
                    s += L[r, m] * L[c, m]
                J[r, c] = s
            J[r, r] += eps[b]
        from_pseudo_inertia(J, theta[BODY * b:BODY * b + BODY])
        for k in range(BODY):  # dJ/dp_k = E_k L^T + L E_k^T, E_k the unit entry (i, j)
            i, j = TRIL_ROWS[k], TRIL_COLS[k]
            for r in range(4):
                for c in range(4):
                    dJ[r, c] = 0.0
            for c in range(4):
                dJ[i, c] += L[c, j]
                dJ[c, i] += L[c, j]
            from_pseudo_inertia(dJ, column)
            for m in range(BODY):
                jac[b, m, k] = column[m]


@njit(cache=True, nogil=True)
def mode_residual(p: np.ndarray, free: np.ndarray, eps: np.ndarray, x0: np.ndarray,
                  scale: np.ndarray, z_hat: np.ndarray, z: np.ndarray, d: np.ndarray,
                  jac: np.ndarray) -> None:
    r"""z(p, free), :math:`d = z - \hat z` and the Jacobian blocks of z (in ``jac``).

    The inertial part of z is :math:`(\theta(p) - x_0)/s`; the free part (friction) is
    ``free`` itself (its Jacobian the identity, not stored).
    """
    k = p.shape[0]
    body_thetas(p, eps, z[:k], jac)
    nb = eps.shape[0]
    for b in range(nb):
        for i in range(BODY):
            a = BODY * b + i
            for m in range(BODY):
                jac[b, i, m] /= scale[a]
    for a in range(k):
        z[a] = (z[a] - x0[a]) / scale[a]
    for a in range(free.shape[0]):
        z[k + a] = free[a]
    for a in range(z.shape[0]):
        d[a] = z[a] - z_hat[a]


@njit(cache=True, nogil=True)
def normal_equations(lam: np.ndarray, jac: np.ndarray, d: np.ndarray, k: int,
                     H: np.ndarray, g: np.ndarray, work: np.ndarray) -> None:
    r""":math:`H = J^T\Lambda J` (lower triangle) and :math:`g = J^T\Lambda d`.

    J is block-diagonal: nb blocks (10×10, ``jac``) for the inertial entries ``:k``, the
    identity for the rest. ``work``: a (p, p) scratch (:math:`\Lambda J`).
    """
    p = d.shape[0]
    nb = jac.shape[0]
    for r in range(p):  # work = Λ J, column block by block
        for b in range(nb):
            for m in range(BODY):
                s = 0.0
                for i in range(BODY):
                    a = BODY * b + i
                    s += (lam[r, a] if a <= r else lam[a, r]) * jac[b, i, m]
                work[r, BODY * b + m] = s
        for c in range(k, p):
            work[r, c] = lam[r, c] if c <= r else lam[c, r]
    for c in range(p):  # H = J^T (Λ J): row c of J^T is column c of J
        if c < k:
            b, m = c // BODY, c % BODY
            for e in range(c + 1):
                s = 0.0
                for i in range(BODY):
                    s += jac[b, i, m] * work[BODY * b + i, e]
                H[c, e] = s
        else:
            for e in range(c + 1):
                H[c, e] = work[c, e]
    for c in range(p):  # g = J^T Λ d = (Λ J)^T d
        s = 0.0
        for r in range(p):
            s += work[r, c] * d[r]
        g[c] = s


@njit(cache=True, nogil=True)
def damped_step(H: np.ndarray, g: np.ndarray, damping: float, A: np.ndarray, L: np.ndarray,
                step: np.ndarray) -> bool:
    r"""The Levenberg-Marquardt step :math:`-(H + \lambda(\mathrm{diag}H + 10^{-12}))^{-1}g`.

    False if the damped matrix is not positive definite (then damp more).
    """
    p = g.shape[0]
    for a in range(p):
        for b in range(a + 1):
            A[a, b] = H[a, b]
        A[a, a] += damping * (H[a, a] + 1e-12)
    if not cholesky(A, L):
        return False
    for a in range(p):
        step[a] = -g[a]
    cho_solve(L, step, step)
    return True


@njit(cache=True, nogil=True)
def friction_regressor(v: np.ndarray, out: np.ndarray) -> None:
    r""":math:`Y_f(\dot q)` of :math:`F_v\dot q + f_c(\dot q)` into ``out`` (n, 3n), zeroed."""
    n = v.shape[0]
    for i in range(n):
        for c in range(3 * n):
            out[i, c] = 0.0
        out[i, i] = v[i]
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
def jacobi_eigh(A: np.ndarray, w: np.ndarray, V: np.ndarray) -> None:
    """Eigenvalues ``w`` and eigenvectors (columns of ``V``) of a small symmetric ``A``.

    Cyclic Jacobi rotations until the off-diagonal part is below 1e-15 of the norm.
    """
    m = A.shape[0]
    B = A.copy()
    for i in range(m):
        for j in range(m):
            V[i, j] = 1.0 if i == j else 0.0
    norm = 0.0
    for i in range(m):
        for j in range(m):
            norm += B[i, j] * B[i, j]
    for _ in range(100):
        off = 0.0
        for i in range(m):
            for j in range(i + 1, m):
                off += B[i, j] * B[i, j]
        if off <= 1e-30 * norm or off == 0.0:
            break
        for i in range(m):
            for j in range(i + 1, m):
                if B[i, j] == 0.0:
                    continue
                theta = (B[j, j] - B[i, i]) / (2.0 * B[i, j])
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(m):  # B <- B R, then R^T B
                    bki, bkj = B[k, i], B[k, j]
                    B[k, i], B[k, j] = c * bki - s * bkj, s * bki + c * bkj
                for k in range(m):
                    bik, bjk = B[i, k], B[j, k]
                    B[i, k], B[j, k] = c * bik - s * bjk, s * bik + c * bjk
                for k in range(m):
                    vki, vkj = V[k, i], V[k, j]
                    V[k, i], V[k, j] = c * vki - s * vkj, s * vki + c * vkj
    for i in range(m):
        w[i] = B[i, i]


@njit(cache=True, nogil=True)
def nearest_factor(J: np.ndarray, floor: float, out: np.ndarray) -> None:
    """The 10 entries of the Cholesky factor of ``J`` (4×4), its eigenvalues raised to ``floor``.

    ``J`` itself when it is positive definite; else the nearest matrix with eigenvalues
    at least ``max(floor, 1e-12 max(w))`` (a point mass, a rod).
    """
    L = np.zeros((4, 4))
    if not cholesky(J, L):
        w = np.empty(4)
        V = np.empty((4, 4))
        S = 0.5 * (J + J.T)
        jacobi_eigh(S, w, V)
        top = max(w.max(), 1e-12)
        low = max(floor, 1e-12 * top)
        for i in range(4):
            for j in range(4):
                s = 0.0
                for k in range(4):
                    s += V[i, k] * max(w[k], low) * V[j, k]
                S[i, j] = s
        cholesky(S, L)
    for k in range(BODY):
        out[k] = L[TRIL_ROWS[k], TRIL_COLS[k]]


@njit(cache=True, nogil=True)
def physical_mode(p: np.ndarray, free: np.ndarray, eps: np.ndarray, x0: np.ndarray,
                  scale: np.ndarray, z_hat: np.ndarray, lam: np.ndarray,
                  iterations: int, z_out: np.ndarray) -> bool:
    r"""The posterior's mode among physical parameters (:mod:`.constrained`), into ``z_out``.

    ``p``, ``free``: the warm start (the last solution's factors and free entries),
    updated in place. When :math:`\hat z` is physical it is the answer (True is
    returned); else at most ``iterations`` damped Gauss-Newton steps from the warm start
    (False). ``lam``: :math:`\Lambda` (lower triangle read).
    """
    k = p.shape[0]
    size = z_hat.shape[0]
    nb = eps.shape[0]
    x_hat = x0 + scale * z_hat
    trial = np.empty(k)
    if physical_factors(x_hat[:k], eps, trial):
        p[:] = trial
        free[:] = z_hat[k:]
        z_out[:] = z_hat
        return True
    z, d, jac = np.empty(size), np.empty(size), np.empty((nb, BODY, BODY))
    z_new, d_new, jac_new = np.empty(size), np.empty(size), np.empty((nb, BODY, BODY))
    H, A, L = np.zeros((size, size)), np.zeros((size, size)), np.zeros((size, size))
    work, g, step = np.empty((size, size)), np.empty(size), np.empty(size)
    vec = np.empty(size)
    p_new, f_new = np.empty(k), np.empty(size - k)
    mode_residual(p, free, eps, x0, scale, z_hat, z, d, jac)
    cost = quadratic_form(lam, d, vec)
    damping = 1e-6
    for _ in range(iterations):
        normal_equations(lam, jac, d, k, H, g, work)
        new = math.nan
        while True:
            if damped_step(H, g, damping, A, L, step):
                for a in range(k):
                    p_new[a] = p[a] + step[a]
                for a in range(size - k):
                    f_new[a] = free[a] + step[k + a]
                mode_residual(p_new, f_new, eps, x0, scale, z_hat, z_new, d_new, jac_new)
                new = quadratic_form(lam, d_new, vec)
            if new <= cost or damping > 1e6:  # False for NaN: damp more
                break
            damping *= 10.0
        if not new <= cost:
            break
        converged = cost - new <= 1e-9 * cost
        p[:], free[:], z[:], d[:], jac[:] = p_new, f_new, z_new, d_new, jac_new
        cost = new
        damping = max(damping / 10.0, 1e-9)
        if converged:
            break
    z_out[:] = z
    return False


@njit(cache=True, nogil=True)
def stick_test(velocities: np.ndarray, centre_row: int, stick_velocity: float,
               last_min: np.ndarray, last_sign: np.ndarray, valid: np.ndarray) -> None:
    """Rows whose Coulomb term is known (:meth:`tsctl.identification.Identifier._valid`).

    One sign, faster than ``stick_velocity``, over the interval's two windows; updates
    ``last_min`` and ``last_sign`` (the window's minimum of sign·q̇ and its sign).
    """
    rows, n = velocities.shape
    for i in range(n):
        sign = 1.0 if velocities[centre_row, i] >= 0.0 else -1.0
        low = math.inf
        for r in range(rows):
            low = min(low, velocities[r, i] * sign)
        valid[i] = min(low, last_min[i]) > stick_velocity and sign == last_sign[i]
        last_min[i], last_sign[i] = low, sign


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

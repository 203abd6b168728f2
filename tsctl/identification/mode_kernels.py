r"""Compiled arithmetic of the physical mode (numba, ``nogil``; as :mod:`.kernels`).

The pseudo-inertia of a body and back, the physicality test, a 4×4 symmetric
eigendecomposition (Jacobi) and the log-barrier interior point method of
:class:`tsctl.identification.constrained.ConstrainedMode`: the posterior's mode among
physical parameters, every body's :math:`J_b \succeq \varepsilon_b I` and, for the
entries it is given (the armature), :math:`x_a > \ell_a`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .kernels import (
    BODY,
    cho_solve,
    cholesky,
    cholesky_columns,
    quadratic_form,
    symmetric_product,
)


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
def is_physical(x: np.ndarray, eps: np.ndarray) -> bool:
    r"""Whether every body of ``x`` has :math:`J_b - \varepsilon_b I \succ 0` (a Cholesky test)."""
    J, L = np.empty((4, 4)), np.empty((4, 4))
    for b in range(eps.shape[0]):
        pseudo_inertia(x[BODY * b:BODY * b + BODY], J)
        for r in range(4):
            J[r, r] -= eps[b]
        if not cholesky(J, L):
            return False
    return True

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
def _slack(z: np.ndarray, x0: np.ndarray, scale: np.ndarray, eps: np.ndarray, b: int,
           S: np.ndarray, L: np.ndarray) -> bool:
    r""":math:`S_b = J_b(x_0 + s z) - \varepsilon_b I` and its factor ``L``; False if not PD."""
    theta = np.empty(BODY)
    for k in range(BODY):
        a = BODY * b + k
        theta[k] = x0[a] + scale[a] * z[a]
    pseudo_inertia(theta, S)
    for r in range(4):
        S[r, r] -= eps[b]
    return cholesky(S, L)


@njit(cache=True, nogil=True)
def _barrier_value(z: np.ndarray, z_hat: np.ndarray, lam: np.ndarray, x0: np.ndarray,
                   scale: np.ndarray, eps: np.ndarray, bounded: np.ndarray, low: np.ndarray,
                   weight: float, work: np.ndarray) -> float:
    r""":math:`\tfrac12 d^T\Lambda d - t\sum_b \log\det S_b - t\sum_a \log(x_a - \ell_a)`.

    :math:`d = z - \hat z`, the second sum over the entries ``bounded`` with their
    lower bounds ``low`` :math:`\ell`; inf outside.
    """
    S, L = np.empty((4, 4)), np.empty((4, 4))
    total = 0.0
    for b in range(eps.shape[0]):
        if not _slack(z, x0, scale, eps, b, S, L):
            return math.inf
        for r in range(4):
            total -= 2.0 * weight * math.log(L[r, r])
    for k in range(bounded.shape[0]):
        a = bounded[k]
        gap = x0[a] + scale[a] * z[a] - low[k]
        if not gap > 0.0:
            return math.inf
        total -= weight * math.log(gap)
    d = z - z_hat
    return total + 0.5 * quadratic_form(lam, d, work)


@njit(cache=True, nogil=True)
def _inverse4(L: np.ndarray, out: np.ndarray) -> None:
    """:math:`(LL^T)^{-1}` of a 4×4 factor."""
    e = np.empty(4)
    for c in range(4):
        for r in range(4):
            e[r] = 1.0 if r == c else 0.0
        cho_solve(L, e, e)
        for r in range(4):
            out[r, c] = e[r]


@njit(cache=True, nogil=True)
def _newton_direction(z: np.ndarray, eps: np.ndarray, x0: np.ndarray, scale: np.ndarray,
                      z_hat: np.ndarray, lam: np.ndarray, basis: np.ndarray,
                      bounded: np.ndarray, low: np.ndarray, weight: float,
                      H: np.ndarray, Lh: np.ndarray, U: np.ndarray, g: np.ndarray,
                      dz: np.ndarray) -> float:
    r"""Newton's step ``dz`` of the barrier objective at ``z``; returns the decrement λ².

    Gradient :math:`\Lambda(z - \hat z) - t\,s_a\,\mathrm{tr}(S_b^{-1}E_a)` and Hessian
    :math:`\Lambda + t\,s_a s_c\,\mathrm{tr}(S_b^{-1}E_aS_b^{-1}E_c)` within each body b;
    a bounded entry a adds :math:`-t s_a/g_a` and :math:`t s_a^2/g_a^2`,
    :math:`g_a = x_a - \ell_a`; :math:`\lambda^2 = -g^T dz`; NaN if the Hessian is not
    positive definite.
    """
    size = z.shape[0]
    S, L, Si = np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4))
    SiE = np.empty((BODY, 4, 4))
    for a in range(size):  # H = Λ (lower triangle), g = Λ(z − ẑ)
        dz[a] = z[a] - z_hat[a]
        row, out = lam[a, :a + 1], H[a, :a + 1]
        for c in range(a + 1):
            out[c] = row[c]
    symmetric_product(lam, dz, g)
    for b in range(eps.shape[0]):  # the barrier's gradient and Hessian, body by body
        _slack(z, x0, scale, eps, b, S, L)
        _inverse4(L, Si)
        for m in range(BODY):  # S⁻¹ E_m
            for r in range(4):
                for c in range(4):
                    acc = 0.0
                    for q in range(4):
                        acc += Si[r, q] * basis[m, q, c]
                    SiE[m, r, c] = acc
        for m in range(BODY):
            a = BODY * b + m
            tr = 0.0
            for r in range(4):
                tr += SiE[m, r, r]
            g[a] -= weight * scale[a] * tr
            for j in range(m + 1):
                tr2 = 0.0  # tr(S⁻¹E_m S⁻¹E_j)
                for r in range(4):
                    for c in range(4):
                        tr2 += SiE[m, r, c] * SiE[j, c, r]
                H[a, BODY * b + j] += weight * scale[a] * scale[BODY * b + j] * tr2
    for k in range(bounded.shape[0]):  # -t log(x_a - l_a)
        a = bounded[k]
        gap = x0[a] + scale[a] * z[a] - low[k]
        g[a] -= weight * scale[a] / gap
        H[a, a] += weight * scale[a] * scale[a] / (gap * gap)
    if not cholesky_columns(H, Lh, U):
        return math.nan
    for a in range(size):
        dz[a] = -g[a]
    cho_solve(Lh, dz, dz)
    decrement = 0.0
    for a in range(size):
        decrement -= g[a] * dz[a]
    return decrement


CENTRED = 1e-3  # a stage of the barrier method ends at λ² ≤ CENTRED · t (the last: 1e-6 t)
STAGE = 10.0  # the barrier weight falls by this factor from one stage to the next


@njit(cache=True, nogil=True)
def physical_mode(z: np.ndarray, eps: np.ndarray, x0: np.ndarray, scale: np.ndarray,
                  z_hat: np.ndarray, lam: np.ndarray, basis: np.ndarray, bounded: np.ndarray,
                  low: np.ndarray, weight: float, steps: int, state: np.ndarray) -> int:
    r"""The posterior's mode among physical parameters, by a log-barrier interior point method.

    :math:`\min_z \tfrac12 (z - \hat z)^T\Lambda(z - \hat z) - t\sum_b \log\det
    (J_b(x_0 + s z) - \varepsilon_b I) - t\sum_a\log(x_a - \ell_a)` (:mod:`.constrained`;
    ``bounded``, ``low``: the entries with a lower bound, and it), convex since
    :math:`J_b` is linear in z: damped Newton steps from ``z`` (strictly physical;
    updated in place), each stage centred (:data:`CENTRED`) before the weight falls by
    :data:`STAGE`, down to ``weight``. ``state[0]`` is the weight reached, kept across
    calls: a call starts at the last weight, raised to :math:`\lambda^2/m` (m the number
    of constraints) when the new :math:`\hat z` leaves ``z`` far from centred
    (re-centring). At most ``steps`` Newton steps per call; the next call goes on from
    there. ``basis`` (10, 4, 4): the pseudo-inertia of each unit
    parameter. Returns the steps taken (0: ``z`` was the optimum).
    """
    size = z.shape[0]
    H, Lh, U = np.zeros((size, size)), np.zeros((size, size)), np.empty((size, size))
    g, dz, trial, work = np.empty(size), np.empty(size), np.empty(size), np.empty(size)
    t = max(state[0], weight)
    dec = _newton_direction(z, eps, x0, scale, z_hat, lam, basis, bounded, low, t,
                            H, Lh, U, g, dz)
    constraints = 4.0 * eps.shape[0] + bounded.shape[0]
    if dec > 1e3 * CENTRED * t:  # far from the centre of this stage: a larger weight
        t = min(max(t, dec / constraints), state[1])
        dec = _newton_direction(z, eps, x0, scale, z_hat, lam, basis, bounded, low, t,
                                H, Lh, U, g, dz)
    value = _barrier_value(z, z_hat, lam, x0, scale, eps, bounded, low, t, work)
    taken = 0
    while taken < steps:
        if not dec >= 0.0:  # NaN: the Hessian failed
            break
        final = t <= weight
        if dec <= (1e-6 if final else CENTRED) * t:
            if final:
                break
            t = max(t / STAGE, weight)
            dec = _newton_direction(z, eps, x0, scale, z_hat, lam, basis, bounded, low, t,
                                    H, Lh, U, g, dz)
            value = _barrier_value(z, z_hat, lam, x0, scale, eps, bounded, low, t, work)
            continue
        step = 1.0
        accepted = False
        for _ in range(60):  # backtracking: stay physical, decrease the objective
            for a in range(size):
                trial[a] = z[a] + step * dz[a]
            new = _barrier_value(trial, z_hat, lam, x0, scale, eps, bounded, low, t, work)
            if new <= value - 0.25 * step * dec:
                accepted = True
                break
            step *= 0.5
        if not accepted:
            break
        z[:] = trial
        value = new
        taken += 1
        dec = _newton_direction(z, eps, x0, scale, z_hat, lam, basis, bounded, low, t,
                                H, Lh, U, g, dz)
    state[0] = t
    return taken



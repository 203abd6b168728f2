r"""Zero-lag q and q̇ from the measured q: a centred local polynomial fit, and its noise.

The identifier is not in the control path, so it may look ``h`` steps into the
measurement's future: for a window of measured :math:`q_m[k-2h..k]` it fits, per joint,
a polynomial of degree ``order`` by least squares (Savitzky & Golay, Anal. Chem. 1964)
and evaluates it and its derivative at the centre :math:`k - h`:

.. math::

    \bar q = c_0^T w, \qquad \dot{\bar q} = c_1^T w, \qquad w = q_m[k-2h..k],

without the lag of a causal filter (the controller's velocity estimate lags by its
filter's time constant) and without a raw second derivative (the momentum form needs
only :math:`\dot q`). Quantisation and noise average out in the fit; what the
polynomial does not explain is their level: with :math:`W = 2h + 1` points and
:math:`o + 1` coefficients,

.. math::

    \hat\sigma_q^2 = \frac{\|w - H w\|^2}{W - o - 1}
                   = \frac{\|w\|^2 - \|L^{-1}V^T w\|^2}{W - o - 1},

H the fit's hat matrix, V the window's Vandermonde matrix (abscissae scaled to
[-1, 1]) and :math:`LL^T = V^TV`. For quantisation alone
:math:`\hat\sigma_q \approx \Delta/\sqrt{12}`.

The coefficients are the rows of :math:`(V^TV)^{-1}V^T`, computed here with the
identifier's compiled Cholesky (:mod:`.kernels`) rather than ``scipy.signal.savgol_coeffs``
(LAPACK's least squares, whose last bits depend on the BLAS kernel of the CPU): they
agree with scipy's to rounding (``tests/test_identification.py``).

The fit's derivative is a smoothing of the measured motion: by parts,
:math:`c_1^T w = \sum_{i=0}^{2h-1} k_i\,\omega_i`, with
:math:`\omega_i = (q_m[i+1] - q_m[i])/\Delta t` the mean velocity over period i of
the window and :math:`k_i = -\Delta t\sum_{m \le i} c_{1,m}` (``kernel``,
:math:`\sum k_i = 1`). So :math:`\hat M\dot{\bar q} \approx k \star p` (M varies
little over the window) and the momentum equation holds for the k-smoothed momentum with
the k-smoothed torque (:class:`.identifier.Identifier`): the torque side is smoothed by
the same kernel, from the applied commands.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .kernels import cho_solve, cholesky, forward


@njit(cache=True, nogil=True)
def _gram(width: int, order: int, pos: int, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The scaled Vandermonde matrix V (width, order + 1) about ``pos`` and L of VᵀV."""
    V = np.empty((width, order + 1))
    for j in range(width):
        x = (j - pos) / scale
        power = 1.0
        for k in range(order + 1):
            V[j, k] = power
            power *= x
    G = np.zeros((order + 1, order + 1))
    for a in range(order + 1):
        for b in range(a + 1):
            s = 0.0
            for j in range(width):
                s += V[j, a] * V[j, b]
            G[a, b] = s
    L = np.zeros((order + 1, order + 1))
    cholesky(G, L)
    return V, L


@njit(cache=True, nogil=True)
def savgol(width: int, order: int, deriv: int, pos: int, delta: float) -> np.ndarray:
    """Savitzky-Golay coefficients: ``deriv``-th derivative at ``pos`` of the window's fit.

    For a dot product with the window, oldest value first (``scipy.signal.savgol_coeffs``
    with ``use="dot"``); ``delta`` the sample spacing [s].
    """
    scale = max(float(max(pos, width - 1 - pos)), 1.0)
    V, L = _gram(width, order, pos, scale)
    e = np.zeros(order + 1)
    e[deriv] = math.gamma(deriv + 1.0) / (scale * delta) ** deriv
    cho_solve(L, e, e)  # (VᵀV)⁻¹ e_d d!/(s Δ)^d
    out = np.empty(width)
    for j in range(width):
        s = 0.0
        for k in range(order + 1):
            s += V[j, k] * e[k]
        out[j] = s
    return out


@njit(cache=True, nogil=True)
def fit_window(window: np.ndarray, half: int, c0: np.ndarray, c1: np.ndarray,
               D: np.ndarray, V: np.ndarray, L: np.ndarray, q: np.ndarray, v: np.ndarray,
               velocities: np.ndarray, noise: np.ndarray) -> None:
    r"""q̄, q̇̄ at the centre, q̇ at the rows of ``D``, and σ̂_q of a window (width, n).

    Outputs ``q``, ``v``, ``noise`` (n,) and ``velocities`` (len(D), n) (module doc).
    """
    width, n = window.shape
    order = V.shape[1] - 1
    proj = np.empty(order + 1)
    for i in range(n):
        a = 0.0
        b = 0.0
        for j in range(width):
            a += c0[j] * window[j, i]
            b += c1[j] * window[j, i]
        q[i], v[i] = a, b
        for r in range(D.shape[0]):
            s = 0.0
            for j in range(width):
                s += D[r, j] * window[j, i]
            velocities[r, i] = s
        centre = window[half, i]
        total = 0.0
        for k in range(order + 1):
            proj[k] = 0.0
        for j in range(width):
            x = window[j, i] - centre
            total += x * x
            for k in range(order + 1):
                proj[k] += V[j, k] * x
        forward(L, proj, proj)
        explained = 0.0
        for k in range(order + 1):
            explained += proj[k] * proj[k]
        noise[i] = math.sqrt(max(total - explained, 0.0) / (width - order - 1))


class LocalFit:
    """The centred fit of a window of ``2h + 1`` measured q (module doc).

    Parameters
    ----------
    n:
        Joints.
    half:
        h [steps]: the fit spans 2h + 1 steps; q and q̇ come out h steps late.
    order:
        Polynomial degree o (< 2h).
    dt:
        Step [s].

    Attributes
    ----------
    c0, c1:
        The coefficients of q̄ and q̇̄ at the centre (width,).
    points, D:
        Window rows where the polynomial's q̇ is evaluated (9 points h/4 apart, the
        centre's in row :attr:`centre_row`) and their coefficients (9, width): the sign
        test of a row (a cubic's q̇ is a quadratic, its extremes at the ends or its
        vertex).
    kernel:
        k (module doc), (width - 1,), summing to 1.
    """

    def __init__(self, n: int, half: int, order: int, dt: float) -> None:
        width = 2 * half + 1
        self.n, self.half, self.width, self.order, self.size = n, half, width, order, width
        self.c0 = savgol(width, order, 0, half, dt)
        self.c1 = savgol(width, order, 1, half, dt)
        self.points = np.unique(np.linspace(0, width - 1, 9).round().astype(int))
        self.centre_row = int(np.flatnonzero(self.points == half)[0])
        self.D = np.array([savgol(width, order, 1, int(r), dt) for r in self.points])
        self.kernel = -dt * np.cumsum(self.c1)[:-1]  # k (module doc), sums to 1
        self._V, self._L = _gram(width, order, half, float(max(half, 1)))

    def sample_into(self, window: np.ndarray, q: np.ndarray, v: np.ndarray,
                    velocities: np.ndarray, noise: np.ndarray) -> None:
        """:meth:`sample` into given arrays (``window`` C-contiguous float64)."""
        fit_window(window, self.half, self.c0, self.c1, self.D, self._V, self._L, q, v,
                   velocities, noise)

    def sample(self, window: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                  np.ndarray]:
        """``(q̄, q̇̄, q̇ across the window, σ̂_q)`` of ``window`` (width, n), oldest first.

        q̄, q̇̄ at the centre (n,); the polynomial's q̇ at :attr:`points`, (9, n); σ̂_q
        per joint [rad].
        """
        n = window.shape[1]
        q, v, noise = np.empty(n), np.empty(n), np.empty(n)
        velocities = np.empty((self.D.shape[0], n))
        fit_window(np.ascontiguousarray(window, dtype=float), self.half, self.c0, self.c1,
                   self.D, self._V, self._L, q, v, velocities, noise)
        return q, v, velocities, noise

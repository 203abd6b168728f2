r"""Zero-lag q and q̇ from the measured q: a centred local polynomial fit, and its noise.

The identifier is not in the control path, so it may look ``h`` steps into the
measurement's future: at step k it fits, per joint, a polynomial of degree ``order`` to
the measured :math:`q_m[k-2h..k]` by least squares (Savitzky & Golay, Anal. Chem. 1964;
``scipy.signal.savgol_coeffs``) and evaluates it and its derivative at the centre
:math:`k - h`:

.. math::

    \bar q = c_0^T w, \qquad \dot{\bar q} = c_1^T w, \qquad w = q_m[k-2h..k],

without the lag of a causal filter (the controller's velocity estimate lags by its
filter's time constant) and without a raw second derivative (the momentum form needs
only :math:`\dot q`). Quantisation and noise average out in the fit; what the
polynomial does not explain is their level: with :math:`W = 2h + 1` points and
:math:`o + 1` coefficients,

.. math::

    \hat\sigma_q^2 = \frac{\|w - H w\|^2}{W - o - 1}
                   = \frac{\|w\|^2 - \|B^T w\|^2}{W - o - 1},

H the fit's hat matrix, B an orthonormal basis of the polynomials on the window. For
quantisation alone :math:`\hat\sigma_q \approx \Delta/\sqrt{12}`.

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

import numpy as np
from scipy.signal import savgol_coeffs


class LocalFit:
    """Ring buffer of the measured q and the centred fit of its last ``2h + 1`` values.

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
    """

    def __init__(self, n: int, half: int, order: int, dt: float) -> None:
        width = 2 * half + 1
        self.half, self.width, self.order = half, width, order
        self.c0 = savgol_coeffs(width, order, deriv=0, use="dot")
        self.c1 = savgol_coeffs(width, order, deriv=1, delta=dt, use="dot")
        # q̇ of the window's polynomial at 9 points h/4 apart, the centre in row 4 (the
        # sign test: a cubic's q̇ is a quadratic, its extremes at the ends or its vertex)
        self.points = np.unique(np.linspace(0, width - 1, 9).round().astype(int))
        self.centre_row = int(np.flatnonzero(self.points == half)[0])
        self.D = np.array([savgol_coeffs(width, order, deriv=1, delta=dt, pos=int(r),
                                         use="dot") for r in self.points])
        self.kernel = -dt * np.cumsum(self.c1)[:-1]  # k (module doc), sums to 1
        x = np.arange(width, dtype=float) - half
        self.basis = np.linalg.qr(np.vander(x, order + 1))[0]  # B, (W, o + 1)
        self.size = width
        self.buffer: np.ndarray = np.zeros((width, n))
        self.count = 0

    def reset(self, n: int | None = None) -> None:
        """Forget every value."""
        n = self.buffer.shape[1] if n is None else n
        self.buffer = np.zeros((self.size, n))
        self.count = 0

    def push(self, q: np.ndarray) -> None:
        """Add the measured q of the next step."""
        self.buffer[self.count % self.size] = q
        self.count += 1

    @property
    def full(self) -> bool:
        """Whether the buffer holds ``size`` values."""
        return self.count >= self.size

    def _last(self) -> np.ndarray:
        """The buffer's values, oldest first (``size``, n)."""
        k = self.count % self.size
        return np.concatenate([self.buffer[k:], self.buffer[:k]])

    def sample(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(q̄, q̇̄, q̇ across the window, σ̂_q)`` (module doc).

        q̄, q̇̄ at the centre (n,); the polynomial's q̇ at :attr:`points` of the window,
        oldest first, (9, n), the centre's in row :attr:`centre_row`; σ̂_q per joint
        [rad].
        """
        window = self._last()
        centred = window - window[self.half]
        rss = (centred * centred).sum(axis=0) - ((self.basis.T @ centred) ** 2).sum(axis=0)
        noise = np.sqrt(np.maximum(rss, 0.0) / (self.width - self.order - 1))
        velocities = self.D @ window
        return self.c0 @ window, velocities[self.centre_row], velocities, noise

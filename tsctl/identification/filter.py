"""The filtered momentum equation: regression rows that need no acceleration.

Integrating :math:`\\dot p = \\tau - f - Y_h\\theta` (:mod:`.regressor`) over a sampling
interval :math:`[t_{j-1}, t_j]` of length :math:`T` gives, per joint,

.. math::

    \\underbrace{\\frac{1}{T}\\int_{t_{j-1}}^{t_j} \\tau\\,dt}_{y_j} =
    \\underbrace{\\Big[\\frac{P_j - P_{j-1}}{T} + \\frac{G_{j-1} + G_j}{2}\\Big]}_{\\Phi_j} x,
    \\qquad P = [Y_p, 0],\\ G = [Y_h, Y_f],

exact for the torque (the command is held constant over each control period, and
:math:`\\tau = K\\,\\mathrm{sat}(u)` is the applied one, saturated or not), trapezoidal
for :math:`G`. Both sides then pass through the same first-order low-pass
:math:`F: w_j = a\\,w_{j-1} + (1 - a)\\,\\Phi_j` with :math:`a = e^{-2\\pi f_c T}`, so
:math:`F[y] = F[\\Phi]\\,x` still holds; :math:`(P_j - P_{j-1})/T` filtered is exactly
:math:`(1-a)/(aT)\\,(P_j - F[P]_j)`, the filtered momentum form, and measurement noise
in :math:`\\dot q` is never differentiated unfiltered.

A joint's row is kept while its Coulomb term is known, its velocity of one sign with
:math:`|\\dot q_i| > v_{stick}` over the whole interval, or while the joint rests
(:math:`|\\dot q_i| < v_{stick}` throughout: its static friction, unknown within its
bound, is the row's noise). Between the two (a reversal, a start or a stop) the row's
filter restarts from its next kept interval.
"""

from __future__ import annotations

import math

import numpy as np

from .kernels import filter_rows


class MomentumFilter:
    """Turns samples of :math:`(P, G)` and the applied torque into filtered rows.

    Parameters
    ----------
    n:
        Joints.
    p:
        Parameters (columns of Φ).
    period:
        Sampling interval :math:`T` [s].
    cutoff:
        Low-pass cut-off :math:`f_c` [Hz].
    """

    def __init__(self, n: int, p: int, period: float, cutoff: float) -> None:
        self.n, self.p, self.period = n, p, period
        self.a = math.exp(-2.0 * math.pi * cutoff * period)
        self.reset()

    def reset(self) -> None:
        """Forget every sample; each row restarts."""
        self._has_last = False
        self._P_last = np.zeros((self.n, self.p))  # (P, G) of the last sample (copies)
        self._G_last = np.zeros((self.n, self.p))
        self.phi = np.zeros((self.n, self.p))  # F[Φ]
        self.y = np.zeros(self.n)  # F[y]
        self.started = np.zeros(self.n, dtype=bool)

    def sample(self, P: np.ndarray, G: np.ndarray, tau_mean: np.ndarray,
               valid: np.ndarray) -> np.ndarray:
        """Add the sample ending the interval; return the rows usable now (bool, n).

        ``tau_mean`` is the mean applied torque over the interval, ``valid`` whether
        each joint's row holds over it; the first sample only starts the filter.
        """
        if not self._has_last:
            out = np.zeros(self.n, dtype=bool)
        else:
            filter_rows(P, G, self._P_last, self._G_last, np.ascontiguousarray(tau_mean),
                        np.ascontiguousarray(valid), self.started, self.a, self.period,
                        self.phi, self.y)
            out = valid.copy()
        self._P_last[:], self._G_last[:] = P, G
        self._has_last = True
        return out

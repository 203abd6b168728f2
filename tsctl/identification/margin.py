"""The margin rule: how much of the limits a model-based plan may use, from the evidence.

The look-ahead controller plans its viable set with the limits scaled by a margin μ
(the rest is the feedback's reserve). With an identified model, μ follows the evidence
the identifier has, per joint i, in torque units relative to :math:`\\tau^{max}_i`:

.. math::

    \\epsilon = \\max_i \\frac{k\\,\\sigma_i + \\bar r_i}{\\tau^{max}_i}, \\qquad
    \\mu = \\mathrm{clip}(\\mu_{max} - \\epsilon,\\ \\mu_{min},\\ \\mu_{max}),

with :math:`\\sigma_i` the posterior standard deviation of the torque the model predicts
along the current motion (:meth:`.Identifier.prediction_std`) and :math:`\\bar r_i` the
running RMS of the a-priori residuals: a wide posterior *or* a model that does not
predict the measured torque both keep μ low. Before ``min_rows`` rows per joint the
margin is :math:`\\mu_{min}` whatever the numbers say. This is the residual- and
covariance-driven margin of the identification issue, chosen over a robust set (a
per-grid-point ellipsoid bound) because it costs one small solve per update, not one
per grid point, and because the residual also catches what the covariance cannot:
unmodelled effects.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import ConfigError


@dataclass(frozen=True)
class MarginRule:
    """Parameters of the margin rule (module doc).

    Attributes
    ----------
    low:
        :math:`\\mu_{min}`, the margin without evidence.
    high:
        :math:`\\mu_{max}`, the margin of a well-identified model.
    sigmas:
        k, standard deviations of the torque prediction charged against the margin.
    min_rows:
        Rows per joint before the evidence counts.
    """

    low: float = 0.7
    high: float = 0.95
    sigmas: float = 3.0
    min_rows: int = 200

    def __post_init__(self) -> None:
        if not 0.0 < self.low <= self.high <= 1.0:
            raise ConfigError(f"margins need 0 < low <= high <= 1, got {self.low}, {self.high}")
        if not self.sigmas >= 0 or self.min_rows < 0:
            raise ConfigError("margin sigmas and min_rows must be >= 0")

    def margin(self, std: np.ndarray, residual_rms: np.ndarray, torque_limit: np.ndarray,
               rows: int, n: int) -> float:
        """μ for the given evidence (module doc)."""
        if rows < self.min_rows * n:
            return self.low
        eps = float(np.max((self.sigmas * std + residual_rms) / torque_limit))
        return float(np.clip(self.high - eps, self.low, self.high))

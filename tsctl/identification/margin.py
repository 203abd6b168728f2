"""The margin rule: how much of the limits a model-based plan may use, from the evidence.

The look-ahead controller plans its viable set with the limits scaled by a margin μ
(the rest is the feedback's reserve). With an identified model, μ follows the evidence
the identifier has, per joint i, in torque units relative to :math:`\\tau^{max}_i`:

.. math::

    \\epsilon = \\max_i \\frac{k\\,\\sigma_i + \\bar r_i}{\\tau^{max}_i}, \\qquad
    \\mu = \\mathrm{clip}(\\mu_{max} - \\epsilon,\\ \\mu_{min},\\ \\mu_{max}),

with :math:`\\sigma_i` the posterior standard deviation of the torque the model predicts
along the current motion (:meth:`.Identifier.prediction_std`) and :math:`\\bar r_i` the
RMS residual of the model on the last samples (:meth:`.Identifier.residual_rms`): a
wide posterior *or* a model that does not
predict the measured torque both keep μ low. Before ``min_rows`` rows per joint the
margin is :math:`\\mu_{min}` whatever the numbers say. This is the residual- and
covariance-driven margin of the identification issue, chosen over a robust set (a
per-grid-point ellipsoid bound) because it costs one small solve per update, not one
per grid point, and because the residual also catches what the covariance cannot:
unmodelled effects.

The same evidence decides whether the identified model is used at all
(:meth:`MarginRule.trusted`): only once every joint has ``adopt_rows`` rows and its
residual RMS is below ``trust`` × :math:`\\tau^{max}_i`; until then the controller keeps
the last trusted model (at first its own estimate). A measurement the identifier cannot
explain (a lagging velocity estimate, unmodelled dynamics) so leaves the controller as
it would be without adaptation, never with a model fitted to the error.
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
    trust:
        Largest residual RMS, relative to :math:`\\tau^{max}`, of a model that is used.
    adopt_rows:
        Rows per joint before an identified model is used.
    """

    low: float = 0.7
    high: float = 0.95
    sigmas: float = 3.0
    min_rows: int = 200
    trust: float = 0.01
    adopt_rows: int = 50

    def __post_init__(self) -> None:
        if not 0.0 < self.low <= self.high <= 1.0:
            raise ConfigError(f"margins need 0 < low <= high <= 1, got {self.low}, {self.high}")
        if not self.sigmas >= 0 or self.min_rows < 0 or self.adopt_rows < 0:
            raise ConfigError("margin sigmas, min_rows and adopt_rows must be >= 0")
        if not self.trust > 0:
            raise ConfigError(f"trust must be > 0, got {self.trust}")

    def trusted(self, residual_rms: np.ndarray, torque_limit: np.ndarray, rows: int,
                n: int) -> bool:
        """Whether an identified model with these residuals may be used (module doc)."""
        return rows >= self.adopt_rows * n and bool(
            np.all(residual_rms <= self.trust * torque_limit))

    def margin(self, std: np.ndarray, residual_rms: np.ndarray, torque_limit: np.ndarray,
               rows: int, n: int) -> float:
        """μ for the given evidence (module doc)."""
        if rows < self.min_rows * n:
            return self.low
        eps = float(np.max((self.sigmas * std + residual_rms) / torque_limit))
        return float(np.clip(self.high - eps, self.low, self.high))

"""Recursive least squares with a prior: the information form of the Kalman filter.

The parameters are constant, :math:`x_{k+1} = x_k`, observed through rows
:math:`y = \\Phi x + \\varepsilon`, :math:`\\varepsilon \\sim N(0, \\sigma^2)`
(:mod:`.filter`). In the normalised coordinates :math:`z = (x - x_0)/s`
(:mod:`.parameters`) the prior is :math:`z \\sim N(0, I)`, and the posterior after the
rows so far is :math:`N(\\Lambda^{-1}\\eta, \\Lambda^{-1})` with

.. math::

    \\Lambda = I + \\Lambda_d, \\quad \\Lambda_d \\leftarrow \\rho\\,\\Lambda_d
        + \\tilde\\Phi^T\\tilde\\Phi, \\quad
    \\eta \\leftarrow \\rho\\,\\eta + \\tilde\\Phi^T\\tilde y, \\qquad
    \\tilde\\Phi = \\Phi\\,\\mathrm{diag}(s)/\\sigma,\\ \\tilde y = (y - \\Phi x_0)/\\sigma,

the same estimate the covariance-form Kalman update gives, without its loss of
symmetry over many updates. Forgetting (:math:`\\rho < 1`) discounts only the data:
the prior's information stays, so a direction the motion never excites keeps its prior
value and variance instead of drifting or blowing up (the "unidentifiable" directions,
e.g. 14 of 20 on the horizontal 2-DOF arm). The estimate is solved (Cholesky) only
when asked, at the model update rate.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import cho_factor, cho_solve


class ParameterEstimator:
    """Bayesian least squares of x from rows (Φ, y).

    Parameters
    ----------
    x0:
        Prior mean (the estimate's parameters).
    scale:
        Prior standard deviations s (> 0).
    noise:
        Standard deviation σ of each row's error, per joint [N·m].
    forgetting:
        ρ in (0, 1] per update (1: none).
    """

    def __init__(self, x0: np.ndarray, scale: np.ndarray, noise: np.ndarray,
                 forgetting: float = 1.0) -> None:
        self.x0, self.scale = np.array(x0, dtype=float), np.array(scale, dtype=float)
        self.noise, self.forgetting = np.array(noise, dtype=float), float(forgetting)
        self.reset()

    def reset(self) -> None:
        """Back to the prior."""
        p = self.x0.size
        self.info = np.zeros((p, p))  # Λ_d
        self.eta = np.zeros(p)
        self.rows = 0
        self.x = self.x0.copy()
        self._factor: tuple[np.ndarray, bool] | None = None

    def add(self, phi: np.ndarray, y: np.ndarray, rows: np.ndarray) -> None:
        """Accumulate the rows ``rows`` (bool mask) of (Φ, y)."""
        if not rows.any():
            return
        if not rows.all():
            phi, y, noise = phi[rows], y[rows], self.noise[rows]
        else:
            noise = self.noise
        a = phi * self.scale
        a /= noise[:, None]
        b = (y - phi @ self.x0) / noise
        if self.forgetting < 1.0:
            self.info *= self.forgetting
            self.eta *= self.forgetting
        self.info += a.T @ a
        self.eta += a.T @ b
        self.rows += int(rows.sum())

    def solve(self) -> np.ndarray:
        """The posterior mean x̂ (also kept as :attr:`x`)."""
        lam = self.info + np.eye(self.x0.size)
        self._factor = cho_factor(lam, lower=True, check_finite=False)
        z = cho_solve(self._factor, self.eta, check_finite=False)
        self.x = self.x0 + self.scale * z
        return self.x

    def information(self) -> np.ndarray:
        r""":math:`\Lambda = I + \Lambda_d`, the posterior information (normalised)."""
        return self.info + np.eye(self.x0.size)

    def prediction_std(self, phi: np.ndarray) -> np.ndarray:
        """Posterior standard deviation of each row of Φx [N·m], at the last solve.

        :math:`\\sqrt{\\mathrm{diag}(\\Phi S \\Lambda^{-1} S \\Phi^T)}`, S = diag(s).
        """
        a = phi * self.scale
        if self._factor is None:
            return np.sqrt(np.einsum("ij,ij->i", a, a))
        w = cho_solve(self._factor, a.T, check_finite=False)
        return np.sqrt(np.maximum(np.einsum("ij,ji->i", a, w), 0.0))

    def covariance(self) -> np.ndarray:
        """Posterior covariance of x at the last solve."""
        lam = self.info + np.eye(self.x0.size)
        return self.scale[:, None] * np.linalg.inv(lam) * self.scale[None, :]

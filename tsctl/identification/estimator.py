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
when asked, at the model update rate. The arithmetic is the compiled, BLAS-free one of
:mod:`.kernels` (the same bits on every CPU, no thread pool); :math:`\\Lambda_d` is kept
as its lower triangle.
"""

from __future__ import annotations

import numpy as np

from . import kernels as K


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
        self._info = np.zeros((p, p))  # Λ_d, lower triangle
        self.eta = np.zeros(p)
        self.rows = 0
        self.x = self.x0.copy()
        self._L = np.zeros((p, p))  # the factor of Λ at the last solve
        self._solved = False
        self._work = np.empty(p)
        self._lam = np.empty((p, p))  # information_lower()'s array

    @property
    def info(self) -> np.ndarray:
        r""":math:`\Lambda_d`, the data's information (normalised), symmetric (a copy)."""
        low = np.tril(self._info)
        return low + np.tril(low, -1).T

    def add(self, phi: np.ndarray, y: np.ndarray, rows: np.ndarray) -> None:
        """Accumulate the rows ``rows`` (bool mask) of (Φ, y)."""
        self.rows += K.add_rows(self._info, self.eta, np.ascontiguousarray(phi, dtype=float),
                                np.ascontiguousarray(y, dtype=float),
                                np.ascontiguousarray(rows, dtype=np.bool_), self.scale,
                                np.ascontiguousarray(self.noise, dtype=float), self.x0,
                                self.forgetting, self._work)

    def solve(self) -> np.ndarray:
        """The posterior mean x̂ (also kept as :attr:`x`)."""
        z = np.empty(self.x0.size)
        if not K.posterior_mean(self._info, self.eta, self._L, z):
            raise FloatingPointError("the posterior information is not positive definite "
                                     "(a NaN or infinite row reached the estimator)")
        self._solved = True
        self.x = self.x0 + self.scale * z
        return self.x

    def information(self) -> np.ndarray:
        r""":math:`\Lambda = I + \Lambda_d`, the posterior information (normalised)."""
        return self.info + np.eye(self.x0.size)

    def information_lower(self) -> np.ndarray:
        r""":math:`\Lambda` in the lower triangle (the upper one is not defined), no copy.

        What the physical mode reads (:mod:`.mode_kernels`), in one array the estimator
        owns, overwritten by the next call: two array operations instead of
        :meth:`information`'s symmetric copy.
        """
        lam = self._lam
        np.copyto(lam, self._info)
        lam.flat[::lam.shape[0] + 1] += 1.0
        return lam

    def prediction_std(self, phi: np.ndarray) -> np.ndarray:
        r"""Posterior standard deviation of each row of Φx [N·m], at the last solve.

        :math:`\sqrt{\mathrm{diag}(\Phi S \Lambda^{-1} S \Phi^T)}`, S = diag(s).
        """
        phi = np.ascontiguousarray(phi, dtype=float)
        out = np.empty(phi.shape[0])
        if self._solved:
            K.prediction_std(self._L, phi, self.scale, self._work, out)
        else:
            K.prior_std(phi, self.scale, out)
        return out

    def covariance(self) -> np.ndarray:
        """Posterior covariance of x at the last solve."""
        lam = self.information()
        return self.scale[:, None] * np.linalg.inv(lam) * self.scale[None, :]

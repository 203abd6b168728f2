"""The most probable physical parameters: the posterior's mode inside the physical set.

The estimator's mean :math:`\\hat z` (:mod:`.estimator`) need not be physical. Projecting
it body by body (:func:`.consistency.project`) can move exactly the combinations the
data determined, because the unidentifiable coordinates sit at their prior values (on
the horizontal 2-DOF arm the link masses): tracking then suffers from an error the data
had removed. Instead, the model gets

.. math::

    z^\\star = \\arg\\min_z\\ (z - \\hat z)^T \\Lambda (z - \\hat z)
    \\quad\\text{s.t. } J_b(\\theta(z)) \\succ 0 \\ \\forall b,

the mode of the posterior restricted to physical parameters: the data's directions
(large :math:`\\Lambda`) are kept, the correction goes into the directions the data does
not see. Each body's pseudo-inertia is written :math:`J_b = \\varepsilon_b I + L_b L_b^T`
with :math:`L_b` lower triangular (a Cholesky parametrisation, as the log-Cholesky one of
Rucker & Wensing, RA-L 2022, but with the floor :math:`\\varepsilon_b I` in place of the
exponential diagonal, which collapses to :math:`-\\infty` on a flat body such as a
planar link), so every iterate is physical with :math:`J_b \\succeq \\varepsilon_b I`; one
damped Gauss-Newton step per model update (``iterations``), warm-started from the last
solution, follows the estimate as it moves. When :math:`\\hat z` itself is physical it is
the answer. The iteration is compiled (:func:`.kernels.physical_mode`); :func:`body_theta`
is its reference in numpy, which the tests hold the kernel to.
"""

from __future__ import annotations

import numpy as np

from . import kernels as K
from .consistency import from_pseudo_inertia, pseudo_inertia
from .parameters import BODY

_TRIL = np.tril_indices(4)  # the 10 entries of L, row by row
_RANGE = np.arange(4)
_UNIT = np.zeros((10, 4, 4))
_UNIT[np.arange(10), _TRIL[0], _TRIL[1]] = 1.0


def cholesky_parameters(J: np.ndarray, floor: float = 0.0) -> np.ndarray:
    """The 10 entries of the Cholesky factor L of J, row by row.

    A J that is not positive definite (a point mass, a rod: :math:`J - \\varepsilon I`
    of a rank-deficient pseudo-inertia) has its eigenvalues raised to ``floor`` (> 0)
    first: the nearest such matrix (:func:`.kernels.nearest_factor`).
    """
    out = np.empty(BODY)
    K.nearest_factor(np.ascontiguousarray(J, dtype=float), float(floor), out)
    return out


def body_theta(p: np.ndarray, eps: np.ndarray | float = 0.0
               ) -> tuple[np.ndarray, np.ndarray]:
    r"""θ and dθ/dp of bodies with :math:`J = \varepsilon I + LL^T` (numpy reference).

    L is lower triangular with the entries ``p`` (row by row); ``p`` is (10,) for one
    body, giving θ (10,) and dθ/dp (10, 10), or (nb, 10) for nb bodies at once, giving
    (nb, 10) and (nb, 10, 10). The compiled :func:`.kernels.body_thetas` is what the
    model update runs.
    """
    p = np.asarray(p, dtype=float)
    L = np.zeros(p.shape[:-1] + (4, 4))
    L[..., _TRIL[0], _TRIL[1]] = p
    Lt = np.swapaxes(L, -1, -2)
    J = L @ Lt
    J[..., _RANGE, _RANGE] += np.asarray(eps, dtype=float)[..., None]
    dL = _UNIT @ Lt[..., None, :, :]  # dL/dp_k = E_k, stacked along the next-to-first axis
    dJ = dL + np.swapaxes(dL, -1, -2)
    return from_pseudo_inertia(J), np.swapaxes(from_pseudo_inertia(dJ), -1, -2)


class ConstrainedMode:
    """Tracks :math:`z^\\star` (module doc) across model updates.

    Parameters
    ----------
    x0, scale:
        Prior mean and standard deviations (:mod:`.parameters`); ``x0`` is physical.
    inertial:
        Number of inertial entries of x (10 per body); the rest (friction) is free.
    eps:
        Smallest eigenvalue :math:`\\varepsilon_b` of J, per body [kg·m²]; the prior's
        must be larger.
    iterations:
        Gauss-Newton steps per update at most.
    """

    def __init__(self, x0: np.ndarray, scale: np.ndarray, inertial: int, eps: np.ndarray,
                 iterations: int = 1) -> None:
        self.x0, self.scale = np.asarray(x0, dtype=float), np.asarray(scale, dtype=float)
        self.inertial = inertial
        self.eps, self.iterations = np.asarray(eps, dtype=float), iterations
        self.reset()

    def reset(self) -> None:
        """Warm start at the prior."""
        self._p = np.concatenate([
            cholesky_parameters(pseudo_inertia(self.x0[BODY * b:BODY * b + BODY])
                                - e * np.eye(4), e)
            for b, e in enumerate(self.eps)])
        self._free = np.zeros(self.x0.size - self.inertial)
        self.physical = True  # whether the last estimate was physical itself

    def solve(self, z_hat: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """X of :math:`z^\\star` for the estimate ``z_hat`` with information ``lam`` (Λ)."""
        z = np.empty(self.x0.size)
        self.physical = K.physical_mode(self._p, self._free, self.eps, self.x0, self.scale,
                                        np.ascontiguousarray(z_hat, dtype=float),
                                        np.ascontiguousarray(lam, dtype=float),
                                        self.iterations, z)
        return self.x0 + self.scale * z

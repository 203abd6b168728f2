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
the answer.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import TypeVar

import numpy as np

from .consistency import from_pseudo_inertia, pseudo_inertia, pseudo_inertias
from .parameters import BODY

T = TypeVar("T")
_TRIL = np.tril_indices(4)  # the 10 entries of L, row by row
_RANGE = np.arange(4)
_UNIT = np.zeros((10, 4, 4))
_UNIT[np.arange(10), _TRIL[0], _TRIL[1]] = 1.0


def cholesky_parameters(J: np.ndarray, floor: float = 0.0) -> np.ndarray:
    """The 10 entries of the Cholesky factor L of J, row by row.

    A J that is not positive definite (a point mass, a rod: :math:`J - \\varepsilon I`
    of a rank-deficient pseudo-inertia) has its eigenvalues raised to ``floor`` (> 0)
    first: the nearest such matrix.
    """
    try:
        return np.linalg.cholesky(J)[_TRIL].copy()
    except np.linalg.LinAlgError:
        w, V = np.linalg.eigh(0.5 * (J + J.T))
        w = np.maximum(w, max(floor, 1e-12 * max(float(w.max()), 1e-12)))
        return np.linalg.cholesky((V * w) @ V.T)[_TRIL].copy()


def body_theta(p: np.ndarray, eps: np.ndarray | float = 0.0
               ) -> tuple[np.ndarray, np.ndarray]:
    r"""θ and dθ/dp of bodies with :math:`J = \varepsilon I + LL^T`.

    L is lower triangular with the entries ``p`` (row by row); ``p`` is (10,) for one
    body, giving θ (10,) and dθ/dp (10, 10), or (nb, 10) for nb bodies at once, giving
    (nb, 10) and (nb, 10, 10).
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
        self.x0, self.scale, self.inertial = x0, scale, inertial
        self.eps, self.iterations = np.asarray(eps, dtype=float), iterations
        nb = inertial // BODY  # positions of the bodies' 10x10 blocks in the Jacobian
        b, i, j = np.meshgrid(np.arange(nb), np.arange(BODY), np.arange(BODY), indexing="ij")
        self._rows, self._cols = (BODY * b + i).reshape(-1), (BODY * b + j).reshape(-1)
        self.reset()

    def reset(self) -> None:
        """Warm start at the prior."""
        self._p = self._parameters(self.x0)
        self._free = np.zeros(self.x0.size - self.inertial)

    def _parameters(self, x: np.ndarray) -> np.ndarray:
        return np.concatenate([
            cholesky_parameters(pseudo_inertia(x[BODY * b:BODY * b + BODY]) - e * np.eye(4), e)
            for b, e in enumerate(self.eps)])

    def _z(self, p: np.ndarray, free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """z(p, free) and its Jacobian."""
        nb, s, k = self.inertial // BODY, self.scale, self.inertial
        theta, blocks = body_theta(p.reshape(nb, BODY), self.eps)
        jac = np.zeros((self.x0.size, self.x0.size))
        jac[self._rows, self._cols] = blocks.reshape(-1)
        jac[:k] /= s[:k, None]
        jac[k:, k:] = np.eye(free.size)
        return np.r_[(theta.reshape(-1) - self.x0[:k]) / s[:k], free], jac

    def solve(self, z_hat: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """X of :math:`z^\\star` for the estimate ``z_hat`` with information ``lam`` (Λ)."""
        return drain(self.steps(z_hat, lam))

    def steps(self, z_hat: np.ndarray, lam: np.ndarray) -> Generator[None, None, np.ndarray]:
        """:meth:`solve` in parts; returns x.

        Yields after the physical test, the first evaluation of z(p), and within each
        trial step of the damped Gauss-Newton iteration between its linear solve and
        its evaluation of z(p).
        """
        x_hat = self.x0 + self.scale * z_hat
        J = pseudo_inertias(x_hat[:self.inertial])
        if np.all(np.linalg.eigvalsh(J)[:, 0] > self.eps):  # physical: the answer
            L = np.linalg.cholesky(J - self.eps[:, None, None] * np.eye(4))
            self._p = L[:, _TRIL[0], _TRIL[1]].reshape(-1)
            self._free = z_hat[self.inertial:].copy()
            return x_hat
        yield
        p, free = self._p, self._free
        z, jac = self._z(p, free)
        cost = (z - z_hat) @ lam @ (z - z_hat)
        damping = 1e-6
        yield
        for _ in range(self.iterations):
            H = jac.T @ lam @ jac
            g = jac.T @ (lam @ (z - z_hat))
            while True:
                yield
                step = np.linalg.solve(H + damping * np.diag(np.diag(H) + 1e-12), -g)
                p_new, f_new = p + step[:p.size], free + step[p.size:]
                yield
                z_new, jac_new = self._z(p_new, f_new)
                new = (z_new - z_hat) @ lam @ (z_new - z_hat)
                if new <= cost or damping > 1e6:  # False for NaN: damp more
                    break
                damping *= 10.0
            if not new <= cost:
                break
            converged = cost - new <= 1e-9 * cost
            p, free, z, jac, cost = p_new, f_new, z_new, jac_new, new
            damping = max(damping / 10.0, 1e-9)
            if converged:
                break
        self._p, self._free = p, free
        return self.x0 + self.scale * z


def drain(steps: Generator[None, None, T]) -> T:
    """Run a generator of parts to its end; its return value."""
    while True:
        try:
            next(steps)
        except StopIteration as done:
            return done.value

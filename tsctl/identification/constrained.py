"""The most probable physical parameters: the posterior's mode inside the physical set.

The estimator's mean :math:`\\hat z` (:mod:`.estimator`) need not be physical. Projecting
it body by body (:func:`.consistency.project`) can move exactly the combinations the
data determined, because the unidentifiable coordinates sit at their prior values (on
the horizontal 2-DOF arm the link masses): tracking then suffers from an error the data
had removed. Instead, the model gets

.. math::

    z^\\star = \\arg\\min_z\\ \\tfrac12 (z - \\hat z)^T \\Lambda (z - \\hat z)
    \\quad\\text{s.t. } J_b(\\theta(z)) \\succeq \\varepsilon_b I \\ \\forall b,
    \\quad x_a(z) > \\ell_a \\ \\forall a \\in A

(A: the armature, :math:`\\ell = 0`: a rotor's inertia is positive), the mode of the
posterior restricted to physical parameters: the data's directions
(large :math:`\\Lambda`) are kept, the correction goes into the directions the data does
not see. Each body's pseudo-inertia :math:`J_b` (Wensing, Kim & Slotine, RA-L 2017) is
linear in θ, so this is a convex problem (a quadratic objective under linear matrix
inequalities): it is solved by Newton's method on the log barrier
:math:`-t\\sum_b\\log\\det(J_b - \\varepsilon_b I)` (:func:`.mode_kernels.physical_mode`), which
converges from any physical start, warm-started from the last update's solution. When
:math:`\\hat z` itself is physical it is the answer. (A parametrisation
:math:`J_b = \\varepsilon_b I + L_bL_b^T` with one Gauss-Newton step per update, tsctl's
earlier method, is not convex: on plants far from the estimate it stalled where the
model it gave left errors larger than the torque limits, and the model was never
trusted.)
"""

from __future__ import annotations

import numpy as np

from . import mode_kernels as K
from .consistency import from_pseudo_inertia, pseudo_inertia
from .parameters import BODY

MODE_STEPS = 16  # Newton steps of the physical mode per model update at most
BARRIER_WEIGHT = 1e-3  # final t of the log barrier: the duality gap, 4 t per body, is far
# below the 0.5 that one prior standard deviation costs
BARRIER_START = 1e2  # t of the barrier method's first stage
_BASIS = np.array([pseudo_inertia(np.eye(BODY)[k]) for k in range(BODY)])  # J of unit θ_k


class ConstrainedMode:
    """Tracks :math:`z^\\star` (module doc) across model updates.

    Parameters
    ----------
    x0, scale:
        Prior mean and standard deviations (:mod:`.parameters`).
    inertial:
        Number of inertial entries of x (10 per body); the rest (armature, friction) is
        free but for ``bounded``.
    eps:
        Smallest eigenvalue :math:`\\varepsilon_b` of J, per body [kg·m²].
    iterations:
        Newton steps per update at most (the next update goes on from where it stopped).
    weight:
        The final t of the log barrier (its stages start at :data:`BARRIER_START`).
    bounded:
        Indices of entries of x kept above ``low`` (the armature; default none).
    low:
        Their lower bounds (default 0).
    """

    def __init__(self, x0: np.ndarray, scale: np.ndarray, inertial: int, eps: np.ndarray,
                 iterations: int = MODE_STEPS, weight: float = BARRIER_WEIGHT,
                 bounded: np.ndarray | None = None, low: np.ndarray | None = None) -> None:
        self.x0, self.scale = np.asarray(x0, dtype=float), np.asarray(scale, dtype=float)
        self.inertial, self.weight = inertial, float(weight)
        self.eps, self.iterations = np.asarray(eps, dtype=float), int(iterations)
        self.bounded = np.zeros(0, dtype=np.int64) if bounded is None else \
            np.asarray(bounded, dtype=np.int64)
        self.low = np.zeros(self.bounded.size) if low is None else np.asarray(low, dtype=float)
        self.reset()

    def reset(self) -> None:
        """Warm start at the prior, raised into the physical set's interior where needed.

        A body whose prior pseudo-inertia is not above its floor (a point mass, a rod)
        starts from the nearest one with eigenvalues at least twice the floor.
        """
        z = np.zeros(self.x0.size)
        w, V = np.empty(4), np.empty((4, 4))
        for b, e in enumerate(self.eps):
            part = slice(BODY * b, BODY * b + BODY)
            J = pseudo_inertia(self.x0[part])
            K.jacobi_eigh(J, w, V)
            if w.min() > 2.0 * e:
                continue
            theta = from_pseudo_inertia((V * np.maximum(w, 2.0 * e + 1e-12 * w.max())) @ V.T)
            z[part] = (theta - self.x0[part]) / self.scale[part]
        for a, low in zip(self.bounded, self.low, strict=True):  # strictly above its bound
            start = max(self.x0[a], low + 0.01 * self.scale[a])
            z[a] = (start - self.x0[a]) / self.scale[a]
        self._z = z
        self._state = np.array([BARRIER_START, BARRIER_START])  # the weight reached, its top
        self.physical = True  # whether the last estimate was physical itself
        self.steps = 0  # Newton steps of the last solve

    def solve(self, z_hat: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """X of :math:`z^\\star` for the estimate ``z_hat`` with information ``lam`` (Λ)."""
        z_hat = np.ascontiguousarray(z_hat, dtype=float)
        x_hat = self.x0 + self.scale * z_hat
        k = self.inertial
        self.physical = bool(K.is_physical(x_hat[:k], self.eps)
                             and np.all(x_hat[self.bounded] > self.low))
        if self.physical:  # the mean is physical: the answer, and the next warm start
            self._z = z_hat.copy()
            self.steps = 0
            return x_hat
        self.steps = K.physical_mode(self._z, self.eps, self.x0, self.scale, z_hat,
                                     np.ascontiguousarray(lam, dtype=float), _BASIS,
                                     self.bounded, self.low, self.weight, self.iterations,
                                     self._state)
        return self.x0 + self.scale * self._z

"""Physical consistency of θ: every body's pseudo-inertia positive definite.

For a body with mass m, first moment h = m c and rotational inertia I about the joint
frame's origin, the pseudo-inertia (Wensing, Kim & Slotine, RA-L 2017)

.. math::

    J = \\begin{bmatrix} \\Sigma & h \\\\ h^T & m \\end{bmatrix}, \\qquad
    \\Sigma = \\tfrac12 \\mathrm{tr}(I)\\,\\mathbf 1 - I

is the second moment of the body's mass distribution; :math:`J \\succ 0` holds exactly
for the parameters of a physical body (positive mass, triangle inequalities of the
principal moments), and then every M(q) is positive definite. :func:`project` maps a
body's θ to the nearest (Frobenius, in J) J with eigenvalues at least ε. The adaptive
model uses the finer :mod:`.constrained` (the posterior's mode among physical
parameters), which keeps what the data determined; the estimator keeps its own raw
estimate.
"""

from __future__ import annotations

import numpy as np

from .parameters import BODY


def pseudo_inertia(theta: np.ndarray) -> np.ndarray:
    """J (4×4) of one body's θ (Pinocchio's order: m, h, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)."""
    m, h = theta[0], theta[1:4]
    ixx, ixy, iyy, ixz, iyz, izz = theta[4:10]
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    J = np.empty((4, 4))
    J[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    J[:3, 3] = J[3, :3] = h
    J[3, 3] = m
    return J


def pseudo_inertias(theta: np.ndarray) -> np.ndarray:
    """:func:`pseudo_inertia` of every body of θ (10·nb,) at once, shape (nb, 4, 4)."""
    t = np.asarray(theta, dtype=float).reshape(-1, BODY)
    ixx, ixy, iyy, ixz, iyz, izz = (t[:, k] for k in range(4, 10))
    half = 0.5 * (ixx + iyy + izz)
    J = np.empty((t.shape[0], 4, 4))
    J[:, 0, 0], J[:, 1, 1], J[:, 2, 2] = half - ixx, half - iyy, half - izz
    J[:, 0, 1] = J[:, 1, 0] = -ixy
    J[:, 0, 2] = J[:, 2, 0] = -ixz
    J[:, 1, 2] = J[:, 2, 1] = -iyz
    J[:, :3, 3] = J[:, 3, :3] = t[:, 1:4]
    J[:, 3, 3] = t[:, 0]
    return J


def from_pseudo_inertia(J: np.ndarray) -> np.ndarray:
    """One body's θ from its pseudo-inertia J (inverse of :func:`pseudo_inertia`).

    ``J`` may be a stack (..., 4, 4); the result is then (..., 10).
    """
    sigma = J[..., :3, :3]
    tr = np.trace(sigma, axis1=-2, axis2=-1)
    out = np.empty(J.shape[:-2] + (BODY,))
    out[..., 0] = J[..., 3, 3]
    out[..., 1:4] = J[..., :3, 3]
    out[..., 4] = tr - sigma[..., 0, 0]
    out[..., 5] = -sigma[..., 0, 1]
    out[..., 6] = tr - sigma[..., 1, 1]
    out[..., 7] = -sigma[..., 0, 2]
    out[..., 8] = -sigma[..., 1, 2]
    out[..., 9] = tr - sigma[..., 2, 2]
    return out


def is_consistent(theta: np.ndarray, eps: float = 0.0) -> bool:
    """Whether every body's J has eigenvalues > ``eps``."""
    return all(np.linalg.eigvalsh(pseudo_inertia(theta[i:i + BODY])).min() > eps
               for i in range(0, theta.size, BODY))


def project(theta: np.ndarray, eps: np.ndarray) -> np.ndarray:
    """θ with each body's J projected onto :math:`\\{J : J \\succeq \\varepsilon_b I\\}`.

    ``eps`` holds one ε_b per body [kg·m²]; a consistent body comes back unchanged.
    """
    out = np.array(theta, dtype=float)
    J = np.array([pseudo_inertia(out[i:i + BODY]) for i in range(0, out.size, BODY)])
    w, V = np.linalg.eigh(J)  # all bodies in one call
    for b in np.flatnonzero(w.min(axis=1) < eps):
        out[BODY * b:BODY * b + BODY] = from_pseudo_inertia(
            (V[b] * np.maximum(w[b], eps[b])) @ V[b].T)
    return out


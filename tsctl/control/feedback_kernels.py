"""The feedback law of the tracking steps with per-joint gains (numba).

:func:`inertia_feedback` puts gains that differ between joints through the factor of
:math:`\\hat M`, so that the feedback torque's stiffness and damping are symmetric
(``docs/method.md``, "Default gains"); :func:`uniform_gains` tells when it is not needed.
:func:`tsctl.control.kernels.tracking_command` calls both.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

KP, KV = 0, 1  # rows of ``gains``: tsctl.control.kernels.KP, KV


@njit(cache=True)
def uniform_gains(gains: np.ndarray) -> bool:
    """Whether all joints have one :math:`K_p` and one :math:`K_v` (rows of ``gains``)."""
    for j in range(1, gains.shape[1]):
        if gains[KP, j] != gains[KP, 0] or gains[KV, j] != gains[KV, 0]:
            return False
    return True


@njit(cache=True)
def inertia_feedback(q: np.ndarray, v: np.ndarray, qd: np.ndarray, dqd: np.ndarray,
                     sigma_dot: float, M: np.ndarray, gains: np.ndarray, L: np.ndarray,
                     y: np.ndarray, a: np.ndarray) -> None:
    r"""Per-joint gains through the factor of :math:`\hat M`: ``a``'s feedback part replaced.

    With :math:`\hat M = LL^T` (Cholesky, :math:`L` lower triangular, into ``L``) the
    feedback acceleration is

    .. math::

        a_{fb} = L^{-T}\left(K_p L^T e + K_v L^T\dot e\right), \qquad
        \hat M a_{fb} = L K_p L^T e + L K_v L^T \dot e

    so the feedback torque has stiffness :math:`L K_p L^T` and damping :math:`L K_v L^T`,
    both symmetric positive definite. The loop :math:`M\ddot e + LK_vL^T\dot e +
    LK_pL^T e = 0` is then stable for every inertia :math:`M` of the plant, whatever the
    model error (energy :math:`\tfrac12\dot e^T M\dot e + \tfrac12 e^T LK_pL^T e`
    decreases), while :math:`\hat M K_p e` with a diagonal :math:`K_p` whose entries
    differ is not: on a Kinova arm with an unmodelled 1.4 kg payload its error dynamics
    had an eigenvalue of +10 1/s at the start. With :math:`M = \hat M`, :math:`z =
    L^T e` obeys :math:`\ddot z = -K_v\dot z - K_p z`: joint i's gains set the
    bandwidth of the i-th coordinate of :math:`z`, and with equal gains :math:`a_{fb} =
    K_v\dot e + K_p e` exactly. ``y``: (n,) scratch. ``M`` is the inertia to factor
    (:func:`tsctl.control.kernels.tracking_command` gives :math:`\hat M`, or while the
    model keeps some joints' rows of the estimate, the identified model's own); its
    symmetric part is factored, and where that is not positive definite ``a`` stays as
    given (diagonal gains).
    """
    n = q.shape[0]
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return
        d = math.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, n):
            x = 0.5 * (M[i, j] + M[j, i])
            for k in range(j):
                x -= L[i, k] * L[j, k]
            L[i, j] = x / d
    for i in range(n):  # y = K_p L^T e + K_v L^T ė
        z, z_dot = 0.0, 0.0
        for j in range(i, n):
            z += L[j, i] * (qd[j] - q[j])
            z_dot += L[j, i] * (dqd[j] * sigma_dot - v[j])
        y[i] = gains[KP, i] * z + gains[KV, i] * z_dot
    for i in range(n - 1, -1, -1):  # L^T a_fb = y, back substitution in place
        x = y[i]
        for j in range(i + 1, n):
            x -= L[j, i] * y[j]
        y[i] = x / L[i, i]
    for j in range(n):  # a = a_ff + a_fb: take out the diagonal feedback, add a_fb
        a[j] += y[j] - (gains[KV, j] * (dqd[j] * sigma_dot - v[j])
                        + gains[KP, j] * (qd[j] - q[j]))

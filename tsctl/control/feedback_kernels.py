"""The feedback law of the tracking steps (numba).

:func:`add_feedback` adds :math:`K_v\\dot e + K_p e` to the commanded acceleration:
with gains that differ between joints through the factor of :math:`\\hat M`
(:func:`inertia_feedback`), so that the feedback torque's stiffness and damping are
symmetric (``docs/method.md``, "Default gains"); with the joint speed limits, closing the
error no faster than they allow (:func:`closing_scale`).
:func:`tsctl.control.kernels.tracking_command` calls it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..identification.kernels import backward  # y ← L⁻ᵀ y, in place

KP, KV = 0, 1  # rows of ``gains``: tsctl.control.kernels.KP, KV
CLOSING_FRACTION = 0.95  # [-] of each joint's speed limit, the most the feedback asks
BARRIER_SHARE = 0.5  # [-] a joint whose reference moves faster is the arm-speed barrier's


@njit(cache=True)
def uniform_gains(gains: np.ndarray) -> bool:
    """Whether all joints have one :math:`K_p` and one :math:`K_v` (rows of ``gains``)."""
    for j in range(1, gains.shape[1]):
        if gains[KP, j] != gains[KP, 0] or gains[KV, j] != gains[KV, 0]:
            return False
    return True


@njit(cache=True)
def factor_inertia(M: np.ndarray, L: np.ndarray) -> bool:
    """Cholesky :math:`LL^T` of the symmetric part of ``M`` into ``L``; False if not PD."""
    n = M.shape[0]
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, n):
            x = 0.5 * (M[i, j] + M[j, i])
            for k in range(j):
                x -= L[i, k] * L[j, k]
            L[i, j] = x / d
    return True


@njit(cache=True)
def closing_scale(w: np.ndarray, dqd: np.ndarray, sigma_dot: float, v: np.ndarray,
                  e: np.ndarray, v_max: np.ndarray) -> float:
    r"""The largest :math:`\alpha \le 1` keeping :math:`|\dot q_r + \alpha w| \le \mu_c v^{max}`.

    The feedback :math:`K_v\dot e + K_p e` drives the joints towards the speeds
    :math:`\dot q_r + w` (:math:`\dot q_r = q_d'\dot\sigma`), with :math:`w` the
    speed at which it closes the position error: :math:`(K_p/K_v)e` with one gain per
    joint, :math:`L^{-T}(K_p/K_v)L^Te` through the inertia's factor. After a large
    error (a payload the model lacks, an identified model landing) :math:`w` can be
    several times a joint's limit: a UR10 wrist closing a 0.09 rad error at its
    125 rad/s bandwidth reached 1.8× its limit. The step scales the whole error by
    :math:`\alpha`, so that it closes along the same direction, the fastest joint at
    :math:`\mu_c` = :data:`CLOSING_FRACTION` of its limit (the rest is for the
    transient). Clipping each joint's :math:`w_j` instead mixes the coordinates of
    :math:`z = L^Te`: a UR10 closing 0.3 rad on every joint then reached 1.14× its
    shoulder's limit, against 0.95× so. Only the joints whose reference moves slower
    than :data:`BARRIER_SHARE` of their limit bound :math:`\alpha`: for the others the
    arm-speed barrier slows the path (their :math:`q_d'` is large), and one of them near
    its limit, lagging by a millimetre, would otherwise cut every joint's stiffness (on
    random Panda plants without identification, 24 of 30 runs then saturated, against
    none). And only those whose error is not growing (:math:`(\dot q_j - \dot q_{r,j})
    e_j \ge 0`, from ``v`` and ``e``): scaled, the stiffness's force is at most
    :math:`\hat M K_v \mu_c v^{max}`, 0.36 N·m on a Kinova wrist, and a larger
    disturbance (an unknown payload) drove the wrist away at 1.8× its limit, 0.5 rad off
    the reference. A joint driven away keeps its full stiffness until it turns back.
    ``inf``: no limit. Within the limits, :math:`\alpha = 1` exactly.
    """
    alpha = 1.0
    for j in range(w.shape[0]):
        vm = CLOSING_FRACTION * v_max[j]
        if vm < math.inf:
            v_ref = dqd[j] * sigma_dot
            if abs(v_ref) < BARRIER_SHARE * v_max[j] and (v[j] - v_ref) * e[j] >= 0.0:
                x = v_ref + w[j]
                if x > vm:
                    alpha = min(alpha, (vm - v_ref) / w[j])
                elif x < -vm:
                    alpha = min(alpha, (-vm - v_ref) / w[j])
    return alpha


@njit(cache=True)
def scale_error(w: np.ndarray, dqd: np.ndarray, sigma_dot: float, v: np.ndarray,
                e: np.ndarray, v_max: np.ndarray) -> None:
    """``e`` scaled in place by :math:`\\alpha` of :func:`closing_scale` (closing speeds ``w``)."""
    alpha = closing_scale(w, dqd, sigma_dot, v, e, v_max)
    if alpha < 1.0:
        for j in range(e.shape[0]):
            e[j] *= alpha


@njit(cache=True)
def inertia_feedback(e: np.ndarray, v: np.ndarray, dqd: np.ndarray, sigma_dot: float,
                     gains: np.ndarray, L: np.ndarray, v_max: np.ndarray, y: np.ndarray,
                     a: np.ndarray) -> None:
    r"""Per-joint gains through the factor :math:`L` of :math:`\hat M`: ``a`` += :math:`a_{fb}`.

    With :math:`\hat M = LL^T` (``L``, :func:`factor_inertia`) the feedback acceleration
    is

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
    K_v\dot e + K_p e` exactly. ``e``: :math:`q_d - q`, scaled in place by
    :math:`\alpha` of :func:`closing_scale` where the speeds :math:`w =
    L^{-T}(K_p/K_v)L^Te` at which it closes would take a joint past its speed limit
    ``v_max`` (``inf``: none); :math:`\dot e = q_d'\dot\sigma - \dot q`. ``y``: (n,)
    scratch.
    """
    n = e.shape[0]
    if _limited(v_max):  # w = L^{-T} (K_p/K_v) L^T e, the speeds the error closes at
        for i in range(n):
            z = 0.0
            for j in range(i, n):
                z += L[j, i] * e[j]
            y[i] = gains[KP, i] / gains[KV, i] * z
        backward(L, y, y)
        scale_error(y, dqd, sigma_dot, v, e, v_max)
    for i in range(n):  # y = K_p L^T e + K_v L^T ė
        z, z_dot = 0.0, 0.0
        for j in range(i, n):
            z += L[j, i] * e[j]
            z_dot += L[j, i] * (dqd[j] * sigma_dot - v[j])
        y[i] = gains[KP, i] * z + gains[KV, i] * z_dot
    backward(L, y, y)
    for j in range(n):
        a[j] += y[j]


@njit(cache=True)
def _limited(v_max: np.ndarray) -> bool:
    """Whether any joint has a finite speed limit."""
    for j in range(v_max.shape[0]):
        if v_max[j] < math.inf:
            return True
    return False


@njit(cache=True)
def add_feedback(q: np.ndarray, v: np.ndarray, qd: np.ndarray, dqd: np.ndarray,
                 sigma_dot: float, M: np.ndarray, gains: np.ndarray, v_max: np.ndarray,
                 e: np.ndarray, L: np.ndarray, y: np.ndarray, a: np.ndarray) -> None:
    r"""Adds the feedback :math:`K_v\dot e + K_p e` (16) to the acceleration ``a``.

    :math:`e = q_d - q` (into ``e``), :math:`\dot e = q_d'\dot\sigma - \dot q`. With
    gains that differ between joints, through the factor of ``M``
    (:func:`inertia_feedback`; ``M`` :math:`\hat M`, or the identified model's own
    while the model in use keeps some joints' rows of the estimate); with one
    :math:`K_p` and one :math:`K_v` (the paper's), or where ``M``'s symmetric part is not
    positive definite, per joint. Either way, where the speeds at which the error closes
    would take a joint past its speed limit ``v_max`` (``inf``: none), the error is
    scaled down (:func:`closing_scale`; ``e`` holds it). ``L``: (n, n) and ``y``: (n,)
    scratch.
    """
    n = q.shape[0]
    for j in range(n):
        e[j] = qd[j] - q[j]
    if not uniform_gains(gains) and factor_inertia(M, L):
        inertia_feedback(e, v, dqd, sigma_dot, gains, L, v_max, y, a)
        return
    if _limited(v_max):
        for j in range(n):
            y[j] = gains[KP, j] / gains[KV, j] * e[j]
        scale_error(y, dqd, sigma_dot, v, e, v_max)
    for j in range(n):
        a[j] = (a[j] + gains[KV, j] * (dqd[j] * sigma_dot - v[j])  # K_v ė  (16)
                + gains[KP, j] * e[j])  # K_p e  (16)

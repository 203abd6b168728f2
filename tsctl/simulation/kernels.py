"""Compiled arithmetic of the plant step (numba).

A plant step without Coulomb friction is one Pinocchio call, ``aba``, between two
compiled calls: :func:`actuate` (saturation, :math:`K`, viscous friction) before it and
:func:`advance` (semi-implicit Euler and the divergence screen) after it.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def actuate(u: np.ndarray, v: np.ndarray, limit: np.ndarray, gain: np.ndarray,
            viscous: np.ndarray, u_applied: np.ndarray, tau: np.ndarray,
            tau_net: np.ndarray) -> None:
    """Saturation (34), command gain (27) and viscous friction, in one pass.

    :math:`\\mathrm{sat}(u)`, :math:`\\tau = K\\,\\mathrm{sat}(u)` and
    :math:`\\tau - F_v\\dot q`, written to ``u_applied``, ``tau`` and ``tau_net``. A NaN
    command stays NaN, so that the divergence screen sees it.
    """
    for i in range(u.shape[0]):
        x = u[i]
        if x > limit[i]:
            x = limit[i]
        elif x < -limit[i]:
            x = -limit[i]
        u_applied[i] = x
        tau[i] = gain[i] * x
        tau_net[i] = tau[i] - viscous[i] * v[i]


@njit(cache=True)
def advance(q: np.ndarray, v: np.ndarray, dv: np.ndarray, h: float, tau: np.ndarray,
            viscous: np.ndarray, bound: np.ndarray, q_next: np.ndarray, v_next: np.ndarray,
            tau_net: np.ndarray) -> bool:
    """Semi-implicit Euler: :math:`\\dot q^+ = \\dot q + h\\ddot q`, :math:`q^+ = q + h\\dot q^+`.

    Writes ``q_next``, ``v_next`` and ``tau_net`` :math:`= \\tau - F_v\\dot q^+` for the
    next substep. Returns False if a speed exceeds ``bound`` or the state is not finite
    (the caller then raises with the details).
    """
    ok = True
    for i in range(q.shape[0]):
        vi = v[i] + h * dv[i]
        qi = q[i] + h * vi
        v_next[i], q_next[i] = vi, qi
        tau_net[i] = tau[i] - viscous[i] * vi
        if not (abs(vi) <= bound[i] and abs(qi) < np.inf):  # False for NaN too
            ok = False
    return ok

"""Admissible time-scaling acceleration, (20)-(21), and the switching logic (26)."""

from __future__ import annotations

import numpy as np


def joint_scaling_bounds(beta1: np.ndarray, beta2: np.ndarray, u_max: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint :math:`\\ddot c_i^{min}`, :math:`\\ddot c_i^{max}` as printed after (19).

    For :math:`\\beta_{1i} > 0`: :math:`\\ddot c_i^{max} = (u_i^{max} - \\beta_{2i})/\\beta_{1i}`,
    :math:`\\ddot c_i^{min} = (-u_i^{max} - \\beta_{2i})/\\beta_{1i}`; the two swap for
    :math:`\\beta_{1i} < 0`; :math:`\\beta_{1i} = 0` gives :math:`(-\\infty, \\infty)`.
    """
    beta1 = np.asarray(beta1, dtype=float)
    zero = beta1 == 0.0
    safe = np.where(zero, 1.0, beta1)
    with np.errstate(over="ignore"):  # a tiny beta1 gives an infinite bound, as it should
        upper = (u_max - beta2) / safe
        lower = (-u_max - beta2) / safe
    c_max = np.where(zero, np.inf, np.where(beta1 > 0, upper, lower))
    c_min = np.where(zero, -np.inf, np.where(beta1 > 0, lower, upper))
    return c_min, c_max


def scaling_bounds(beta1: np.ndarray, beta2: np.ndarray, u_max: np.ndarray
                   ) -> tuple[float, float]:
    """Admissible interval of :math:`\\ddot c`, reduced over joints, (20)-(21).

    :math:`\\ddot c^{min} = \\max_i \\ddot c_i^{min}` (21),
    :math:`\\ddot c^{max} = \\min_i \\ddot c_i^{max}` (20).
    Same result as :func:`joint_scaling_bounds` reduced over joints, written for the
    1 kHz loop: since :math:`u^{max} > 0`, the two candidate bounds of a joint are
    ordered by the sign of :math:`\\beta_{1i}`, so min/max of the pair select them.
    """
    return limited_scaling_bounds(beta1, beta2, u_max, -u_max)


def limited_scaling_bounds(beta1: np.ndarray, beta2: np.ndarray, u_max: np.ndarray,
                           neg_u_max: np.ndarray) -> tuple[float, float]:
    """:func:`scaling_bounds` with ``neg_u_max`` :math:`= -u^{max}` given, cached by the caller.

    Saves one negation per step; same result, bit for bit.
    """
    if 0.0 in beta1.tolist():  # a joint with beta1 = 0 does not bound c̈
        c_min, c_max = joint_scaling_bounds(beta1, beta2, u_max)
        return float(c_min.max()), float(c_max.min())
    a = u_max - beta2
    a /= beta1  # candidate (u_max - beta2) / beta1
    b = neg_u_max - beta2
    b /= beta1  # candidate (-u_max - beta2) / beta1
    # Reductions of a few floats are cheaper on Python lists than through numpy's.
    return max(np.minimum(a, b).tolist()), min(np.maximum(a, b).tolist())  # (21), (20)


def select_scaling_acceleration(v: float, c_min: float, c_max: float) -> tuple[float, bool]:
    """Switching logic (26): :math:`\\ddot c` from the law's ``v`` and the bounds.

    Returns ``(c_ddot, crossed)``. When the bounds cross (:math:`\\ddot c^{max} <
    \\ddot c^{min}`) no :math:`\\ddot c` keeps every joint admissible; (26) then takes
    :math:`\\min(v, \\ddot c^{min})`: :math:`\\ddot c` never exceeds the law's ``v``
    (it may still be positive), and the actuators saturate. Otherwise
    :math:`\\ddot c = \\mathrm{sat}(v; \\ddot c^{min}, \\ddot c^{max})` (23).
    """
    if c_max < c_min:
        return (c_min if c_min < v else v), True
    return max(min(v, c_max), c_min), False

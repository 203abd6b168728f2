r"""The friction part of the torque rows along a path, shared by the planner and the viable set.

Along :math:`q = q_d(s)` traversed forwards, the torque (1) is

.. math::

    \tau = a(s) u_s + b(s) x + g(q_d) + f_c(q_d') + F_v q_d' \sqrt{x},
    \qquad x = \dot s^2,\; u_s = \ddot s.

Two friction terms need care, and both :mod:`tsctl.planning.toppra_planner` and
:mod:`tsctl.planning.viable` treat them with the functions below:

* Coulomb :math:`f_c`: the sign of :math:`\dot q_i` is the sign of :math:`q_{d,i}'(s)`.
  Where that sign changes, or is zero, within one grid step of a grid point, the upper
  limit row takes :math:`+f_c^+` and the lower one :math:`-f_c^-` (both values the jump
  can take), :func:`coulomb_directions`.
* Viscous :math:`w\sqrt{x}` with :math:`w = F_v q_d'` is not linear in :math:`x`. Where
  it pushes a row towards its limit it is bounded by the tangent of :math:`\sqrt x` at
  :math:`\hat x` (an upper bound for every :math:`x`, exact at :math:`\hat x`); where it
  pulls away it is dropped (:func:`viscous_tangent`). Both keep the rows conservative.
"""

from __future__ import annotations

import numpy as np
from numba import njit

TINY_X = 1e-12  # [1/s²] floor of x̂ in the tangent bound


def coulomb_directions(dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""Which Coulomb value each torque row takes, from :math:`q_d'` on the grid, shape (N, n).

    Returns ``(up_positive, lo_negative)``: the upper-limit row uses :math:`+f_c^+` where
    ``up_positive`` and :math:`-f_c^-` elsewhere; the lower-limit row :math:`-f_c^-` where
    ``lo_negative`` and :math:`+f_c^+` elsewhere (module docstring).
    """
    sign = np.sign(dq)
    lo_sign, hi_sign = sign.copy(), sign.copy()  # sign range within one grid step
    for shifted in (np.vstack((sign[:1], sign[:-1])), np.vstack((sign[1:], sign[-1:]))):
        lo_sign, hi_sign = np.minimum(lo_sign, shifted), np.maximum(hi_sign, shifted)
    both = (lo_sign != hi_sign) | (sign == 0)
    return both | (sign > 0), both | (sign < 0)


def coulomb_terms(up_positive: np.ndarray, lo_negative: np.ndarray, coulomb_positive: np.ndarray,
                  coulomb_negative: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coulomb torque of the upper and lower rows [N·m] (see :func:`coulomb_directions`)."""
    fc_up = np.where(up_positive, coulomb_positive, -coulomb_negative)
    fc_lo = np.where(lo_negative, -coulomb_negative, coulomb_positive)
    return fc_up, fc_lo


@njit(cache=True, nogil=True)
def viscous_tangent(w: np.ndarray, root: float, b_up: np.ndarray, c_up: np.ndarray,
                    b_lo: np.ndarray, c_lo: np.ndarray) -> None:
    r"""Add the tangent bound of :math:`w_i\sqrt{x}` at :math:`\sqrt{\hat x}` = ``root`` in place.

    :math:`\sqrt{x} \le \sqrt{\hat x}/2 + x/(2\sqrt{\hat x})`: a row that :math:`w_i > 0`
    pushes up (the upper row) gains :math:`b \mathrel{+}= w_i/(2\sqrt{\hat x})`,
    :math:`c \mathrel{+}= w_i\sqrt{\hat x}/2`; for :math:`w_i < 0` the lower row does.
    One grid point: arrays of shape (n,). Compiled (numba).
    """
    for i in range(w.shape[0]):
        wi = w[i]
        if wi > 0.0:
            b_up[i] += wi / (2 * root)
            c_up[i] += wi * root / 2
        elif wi < 0.0:
            b_lo[i] += wi / (2 * root)
            c_lo[i] += wi * root / 2

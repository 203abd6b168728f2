"""Regressors of the rigid-body dynamics, linear in the parameters x.

Pinocchio's joint torque regressor gives :math:`\\tau = Y(q, \\dot q, \\ddot q)\\,\\theta`
for :math:`\\tau = M(q)\\ddot q + C(q,\\dot q)\\dot q + g(q)` (1). The identifier never
uses :math:`\\ddot q`: it works with the generalised momentum :math:`p = M(q)\\dot q`,

.. math::

    \\dot p = \\tau - f(\\dot q) - \\left(g(q) - C(q,\\dot q)^T\\dot q\\right), \\qquad
    p = Y_p(q,\\dot q)\\,\\theta, \\quad g - C^T\\dot q = Y_h(q,\\dot q)\\,\\theta,

from :math:`\\dot M = C + C^T`. With :math:`Y(q, 0, w) - Y(q, 0, 0)` the regressor of
:math:`M(q)w` (one call on a copy of the model without gravity),
:math:`Y_p = Y(q,0,\\dot q) - Y(q,0,0)` and
:math:`Y_h = Y(q,\\dot q,0) - \\dot Y_p`, where :math:`\\dot Y_p = \\partial_q Y_p\\cdot
\\dot q` (:math:`\\dot M\\dot q`) is a central difference of the *model* function
:math:`Y_p(\\cdot, \\dot q)` along :math:`\\dot q` (step ``EPS`` s), not of any measurement.

Armature columns :math:`\\mathrm{diag}(\\dot q)` in :math:`Y_p` (:math:`p \\mathrel{+}=
\\mathrm{diag}(\\theta_a)\\dot q`, constant: nothing in :math:`Y_h`), which Pinocchio's
regressor leaves out (:class:`tsctl.identification.Identifier` writes them). Friction
columns (optional) :math:`Y_f(\\dot q)` with
:math:`f = Y_f\\theta_f = F_v\\dot q + f_c(\\dot q)` (32)-(33): ``diag(q̇)``, then
``diag(q̇ ≥ 0)`` for :math:`f_c^+` and ``-diag(q̇ < 0)`` for :math:`f_c^-`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from .kernels import momentum_terms

EPS = 1e-5  # [s] step along q̇ of the central difference giving Ṁq̇


def torque_regressor(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray,
                     a: np.ndarray) -> np.ndarray:
    """:math:`Y(q,\\dot q,\\ddot q)`, shape (n, 10·nb), a copy (Pinocchio's data owns it)."""
    return np.array(pin.computeJointTorqueRegressor(model, data, q, v, a))


def friction_regressor(v: np.ndarray) -> np.ndarray:
    """:math:`Y_f(\\dot q)` of :math:`F_v\\dot q + f_c(\\dot q)`, shape (n, 3n)."""
    n = v.size
    out = np.zeros((n, 3 * n))
    idx = np.arange(n)
    out[idx, idx] = v
    pos = v >= 0.0
    out[idx[pos], n + idx[pos]] = 1.0
    out[idx[~pos], 2 * n + idx[~pos]] = -1.0
    return out


class MomentumRegressor:
    """:math:`Y_p(q,\\dot q)` and :math:`Y_h(q,\\dot q)` of the momentum form (module doc).

    Parameters
    ----------
    model:
        The Pinocchio model whose parameters are identified (its inertias are not read).
    pin_q:
        Joint values to Pinocchio configuration (:meth:`tsctl.Robot.pin_q`).
    """

    def __init__(self, model: pin.Model, pin_q: Callable[[np.ndarray], np.ndarray]) -> None:
        self.model, self.data, self.pin_q = model, model.createData(), pin_q
        # the regressor does not read the inertias: a copy without gravity stays valid
        # and gives Y(q, 0, w) of M(q)w alone, in one call
        self.flat = model.copy()
        self.flat.gravity.setZero()
        self._flat_data = self.flat.createData()
        self._zero = np.zeros(model.nv)

    def momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:math:`Y_p` with :math:`Y_p\\theta = M(q)\\dot q` [kg·m²/s per parameter unit]."""
        return torque_regressor(self.flat, self._flat_data, self.pin_q(q), self._zero, v)

    def terms(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:math:`(Y_p, Y_h)` at the measured state; four regressor calls."""
        y_p = self.momentum(q, v)
        y_dot = (self.momentum(q + EPS * v, v) - self.momentum(q - EPS * v, v)) / (2 * EPS)
        y = torque_regressor(self.model, self.data, self.pin_q(q), v, self._zero)
        return y_p, y - y_dot

    def terms_into(self, q: np.ndarray, v: np.ndarray, P: np.ndarray, G: np.ndarray) -> None:
        """:meth:`terms` into the first columns of ``P`` and ``G`` (the identifier's rows).

        The same four calls, read straight from Pinocchio's data (no copies), the
        arithmetic compiled (:func:`.kernels.momentum_terms`).
        """
        flat, flat_data, pin_q, zero = self.flat, self._flat_data, self.pin_q, self._zero
        regressor = pin.computeJointTorqueRegressor
        y0 = regressor(flat, flat_data, pin_q(q), zero, v).copy()
        y_plus = regressor(flat, flat_data, pin_q(q + EPS * v), zero, v).copy()
        y_minus = regressor(flat, flat_data, pin_q(q - EPS * v), zero, v)
        y = regressor(self.model, self.data, pin_q(q), v, zero)
        momentum_terms(y0, y_plus, y_minus, y, EPS, y0.shape[1], P, G)

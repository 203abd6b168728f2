"""The parameter vector θ and its prior.

.. math::

    x = [\\theta;\\ \\theta_f], \\qquad
    \\theta_b = [m,\\ m c_x,\\ m c_y,\\ m c_z,\\ I_{xx},\\ I_{xy},\\ I_{yy},\\ I_{xz},
                 I_{yz},\\ I_{zz}]_b

per body b in Pinocchio's order (``Inertia.toDynamicParameters``: mass, first moment,
rotational inertia about the joint frame's origin), then, when friction is identified,
:math:`\\theta_f = [F_v;\\ f_c^+;\\ f_c^-]` (32)-(33), n entries each.

The prior is the estimate's own x with a standard deviation per entry that scales with
the body (:func:`prior_scale`): the identifier works in the normalised coordinates
:math:`z = (x - x_0) / s`, whose prior covariance is the identity.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..robot.friction import Friction

BODY = 10  # dynamic parameters per body (Pinocchio)
FRICTION_FLOOR = 0.01  # floor of the friction prior, relative to the torque limit


def dynamic_parameters(model: pin.Model) -> np.ndarray:
    """θ of every body of ``model``, concatenated, shape (10·nb,)."""
    return np.concatenate([model.inertias[i].toDynamicParameters()
                           for i in range(1, model.njoints)])


def friction_parameters(friction: Friction) -> np.ndarray:
    """θ_f = [F_v; f_c⁺; f_c⁻], shape (3n,)."""
    return np.concatenate([friction.viscous, friction.coulomb_positive,
                           friction.coulomb_negative])


def friction_from(theta_f: np.ndarray) -> Friction:
    """The :class:`~tsctl.Friction` of θ_f (negative entries clipped to 0)."""
    n = theta_f.size // 3
    f = np.maximum(theta_f, 0.0)
    return Friction(f[:n], f[n:2 * n], f[2 * n:])


def prior_scale(model: pin.Model, torque_limit: np.ndarray, relative: float,
                friction: Friction | None) -> np.ndarray:
    """Prior standard deviation s of every entry of x.

    Per body, with :math:`\\bar m = \\max(m, 0.1\\,\\mathrm{mean}(m))` and the body's own
    length :math:`\\ell = \\max(\\|c\\|, 0.05\\,\\mathrm{m})` (centre of mass from the
    joint): ``relative`` × (:math:`\\bar m`, :math:`\\bar m \\ell`, :math:`\\bar m \\ell^2`)
    for the mass, first-moment and inertia entries [kg, kg·m, kg·m²], so that a small
    distal body's inertia, which a motion may hardly excite, cannot wander by more than
    its own size without evidence. ``friction``: the estimate's, when identified; each
    coefficient's standard deviation is ``relative`` × (its value + ``FRICTION_FLOOR`` ×
    :math:`\tau^{max}`) [N·m, or N·m·s/rad per rad/s], so that friction does not absorb
    what the rest of the model leaves unexplained on a joint that hardly moves.
    """
    masses = np.array([model.inertias[i].mass for i in range(1, model.njoints)])
    floor = 0.1 * max(float(masses.mean()), 1e-3)
    blocks = []
    for i in range(1, model.njoints):
        m = max(model.inertias[i].mass, floor)
        ell = max(float(np.linalg.norm(model.inertias[i].lever)), 0.05)
        blocks.append(np.r_[m, np.full(3, m * ell), np.full(6, m * ell * ell)])
    s = np.concatenate(blocks) * relative
    if friction is not None:
        tau_floor = FRICTION_FLOOR * np.asarray(torque_limit, dtype=float)
        s = np.r_[s, relative * (friction_parameters(friction) + np.tile(tau_floor, 3))]
    return s


def model_with(model: pin.Model, theta: np.ndarray) -> pin.Model:
    """A copy of ``model`` whose bodies have the dynamic parameters θ (10 per body)."""
    out = model.copy()
    for i in range(1, out.njoints):
        out.inertias[i] = pin.Inertia.FromDynamicParameters(theta[BODY * i - BODY:BODY * i])
    return out

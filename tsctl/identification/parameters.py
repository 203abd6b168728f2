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

from ..friction import Friction

BODY = 10  # dynamic parameters per body (Pinocchio)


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


def length_scale(model: pin.Model) -> float:
    """A characteristic link length L [m]: the longest joint offset, at least 0.1 m."""
    offsets = [np.linalg.norm(model.jointPlacements[i].translation)
               for i in range(1, model.njoints)]
    return max(0.1, float(max(offsets, default=0.0)))


def prior_scale(model: pin.Model, torque_limit: np.ndarray, relative: float,
                friction: bool) -> np.ndarray:
    """Prior standard deviation s of every entry of x.

    Per body, with :math:`\\bar m = \\max(m, 0.1\\,\\mathrm{mean}(m))` and the length L of
    :func:`length_scale`: ``relative`` × (:math:`\\bar m`, :math:`\\bar m L`,
    :math:`\\bar m L^2`) for the mass, first-moment and inertia entries [kg, kg·m,
    kg·m²]. Friction: ``relative`` × 5 % of :math:`\\tau^{max}` for the Coulomb terms
    [N·m] and for the viscous ones per rad/s [N·m·s/rad].
    """
    masses = np.array([model.inertias[i].mass for i in range(1, model.njoints)])
    floor = 0.1 * max(float(masses.mean()), 1e-3)
    L = length_scale(model)
    blocks = []
    for m in np.maximum(masses, floor):
        blocks.append(np.r_[m, np.full(3, m * L), np.full(6, m * L * L)])
    s = np.concatenate(blocks) * relative
    if friction:
        tau = 0.05 * np.asarray(torque_limit, dtype=float) * relative
        s = np.r_[s, tau, tau, tau]
    return s


def model_with(model: pin.Model, theta: np.ndarray) -> pin.Model:
    """A copy of ``model`` whose bodies have the dynamic parameters θ (10 per body)."""
    out = model.copy()
    for i in range(1, out.njoints):
        out.inertias[i] = pin.Inertia.FromDynamicParameters(theta[BODY * i - BODY:BODY * i])
    return out

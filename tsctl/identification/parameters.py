"""The parameter vector θ and its prior.

.. math::

    x = [\\theta;\\ \\theta_a;\\ \\theta_f], \\qquad
    \\theta_b = [m,\\ m c_x,\\ m c_y,\\ m c_z,\\ I_{xx},\\ I_{xy},\\ I_{yy},\\ I_{xz},
                 I_{yz},\\ I_{zz}]_b

per body b in Pinocchio's order (``Inertia.toDynamicParameters``: mass, first moment,
rotational inertia about the joint frame's origin), then the armature
:math:`\\theta_a` of every joint (the rotor inertia reflected through the gearbox,
``model.armature``: :math:`M + \\mathrm{diag}(\\theta_a)`, which Pinocchio's regressor
leaves out), then, when friction is identified,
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
ARMATURE_FLOOR = 0.5  # floor of the armature prior, relative to the joint's rigid-body M_ii


def dynamic_parameters(model: pin.Model) -> np.ndarray:
    """θ of every body of ``model``, concatenated, shape (10·nb,)."""
    return np.concatenate([model.inertias[i].toDynamicParameters()
                           for i in range(1, model.njoints)])


def armature_parameters(model: pin.Model) -> np.ndarray:
    """θ_a, the armature of every joint [kg·m² or kg] (``model.armature``), shape (n,)."""
    return np.array(model.armature, dtype=float)


def armature_scale(model: pin.Model, relative: float) -> np.ndarray:
    """Prior standard deviation of θ_a [kg·m²], one per joint.

    ``relative`` × (:math:`a_0 +` :data:`ARMATURE_FLOOR` × the joint's rigid-body
    :math:`M_{ii}` at the neutral configuration), so that an armature a URDF does not
    carry (:math:`a_0 = 0`; an arm's rotors add tens of per cent to the inertia a joint
    moves) is within a standard deviation or two.
    """
    a0 = armature_parameters(model)
    M = pin.crba(model, model.createData(), pin.neutral(model))
    return relative * (a0 + ARMATURE_FLOOR * np.maximum(np.diag(M) - a0, 0.0))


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
    """A copy of ``model`` whose bodies have the dynamic parameters θ (10 per body).

    A longer θ (the layout of :func:`tsctl.planning.model_parameters`) sets the
    armature from its next n entries too.
    """
    out = model.copy()
    for i in range(1, out.njoints):
        out.inertias[i] = pin.Inertia.FromDynamicParameters(theta[BODY * i - BODY:BODY * i])
    inertial = BODY * (out.njoints - 1)
    if theta.size >= inertial + out.nv:
        out.armature = np.maximum(np.asarray(theta[inertial:inertial + out.nv], dtype=float),
                                  0.0)
    return out

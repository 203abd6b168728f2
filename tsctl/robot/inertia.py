"""Load-time check of a model's inertias: every controlled joint must move some inertia.

A URDF link without ``<inertial>``, with zero mass or with a degenerate inertia tensor
is accepted by the URDF parser, and the joint-space inertia matrix :math:`M(q)` of the
controlled joints is then singular: ABA divides by zero at the first step and the
simulation diverges at t = 0.001 s. :func:`check_inertias` reports it at load time, in
one line naming the link:

- a body whose mass is negative or not finite, or whose rotational inertia about its
  centre of mass is not a physical tensor (an eigenvalue below 0, or the triangle
  inequality :math:`I_1 + I_2 \\ge I_3` of the principal moments broken);
- a joint whose subtree has no inertia about its axis: :math:`M_{jj}(q_0) \\le`
  :data:`SINGULAR` times the largest diagonal entry (a zero-mass or point-mass link
  turning about its own centre of mass, a link without ``<inertial>`` at the end of
  the chain), naming the joint's child link.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..exceptions import URDFError

SINGULAR = 1e-12
"""Relative size of :math:`M_{jj}` below which joint j moves no inertia [-]."""
TOLERANCE = 1e-9
"""Relative slack of the eigenvalue and triangle-inequality tests [-]."""


def _link_of(model: pin.Model, joint_id: int) -> str:
    """The name of the link a joint moves (its body frame), else the joint's name."""
    for frame in model.frames:
        if frame.parentJoint == joint_id and frame.type == pin.FrameType.BODY:
            return frame.name
    return model.names[joint_id]


def _check_body(model: pin.Model, joint_id: int, what: str) -> None:
    inertia = model.inertias[joint_id]
    link = _link_of(model, joint_id)
    mass = float(inertia.mass)
    if not (np.isfinite(mass) and mass >= 0.0):
        raise URDFError(f"{what}: link '{link}' has mass {mass:g}; a mass must be >= 0 kg")
    moments = np.linalg.eigvalsh(np.asarray(inertia.inertia))
    scale = TOLERANCE * max(float(np.max(np.abs(moments))), 1e-30)
    if moments[0] < -scale or moments[0] + moments[1] < moments[2] - scale:
        raise URDFError(f"{what}: link '{link}' has a degenerate inertia tensor (principal "
                        f"moments {', '.join(f'{m:.3g}' for m in moments)} kg·m²: not >= 0 "
                        "or not I1 + I2 >= I3); fix its <inertia>")


def check_inertias(model: pin.Model, q: np.ndarray, what: object) -> None:
    """Raise :class:`~tsctl.exceptions.URDFError` naming the link whose inertia is unusable.

    ``q``: a Pinocchio configuration of ``model``; ``what``: the robot or file, for the
    message. See the module docstring for the tests.
    """
    for joint_id in range(1, model.njoints):
        _check_body(model, joint_id, str(what))
    M = pin.crba(model, model.createData(), q)
    diagonal = np.diag(M)
    top = float(np.max(np.abs(diagonal))) if diagonal.size else 0.0
    for i in range(1, model.njoints):
        j = model.joints[i].idx_v
        if not diagonal[j] > SINGULAR * top:
            link = _link_of(model, i)
            raise URDFError(
                f"{what}: joint '{model.names[i]}' moves no inertia (M_jj = "
                f"{diagonal[j]:.3g}): link '{link}' and the links it carries have no mass or "
                "no <inertial> about that axis; give link "
                f"'{link}' a mass and an inertia in the URDF, or lock the joint (--joints)")

"""The inertia of a MuJoCo body as a Pinocchio ``Inertia``, and back.

MuJoCo keeps a body's inertia as its mass ``body_mass``, the centre of mass
``body_ipos`` and the principal axes ``body_iquat`` and moments ``body_inertia`` in the
body frame; Pinocchio as mass, lever (the centre of mass) and the rotational inertia
about the centre of mass in the joint frame. With the body frame as the joint frame
(MuJoCo puts a URDF link's body at its joint's origin, as Pinocchio puts the joint)
the two describe the same rigid body.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin


def body_inertia(model: mujoco.MjModel, body: int) -> pin.Inertia:
    """The inertia of ``body`` in its frame."""
    rotation = np.empty(9)
    mujoco.mju_quat2Mat(rotation, model.body_iquat[body])
    R = rotation.reshape(3, 3)
    return pin.Inertia(float(model.body_mass[body]), model.body_ipos[body].copy(),
                       R @ np.diag(model.body_inertia[body]) @ R.T)


def set_body_inertia(model: mujoco.MjModel, body: int, inertia: pin.Inertia) -> None:
    """Write ``inertia`` (in the body frame) into ``body``: mass, centre, principal axes."""
    moments, axes = np.linalg.eigh(0.5 * (inertia.inertia + inertia.inertia.T))
    if np.linalg.det(axes) < 0:  # a rotation, for the quaternion
        axes[:, 0] = -axes[:, 0]
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(axes).reshape(-1))
    model.body_mass[body] = inertia.mass
    model.body_ipos[body] = inertia.lever
    model.body_iquat[body] = quat
    model.body_inertia[body] = np.maximum(moments, 0.0)


def scale_body(model: mujoco.MjModel, body: int, factor: float) -> None:
    """Mass and rotational inertia of ``body`` times ``factor`` (centre of mass kept)."""
    model.body_mass[body] *= factor
    model.body_inertia[body] *= factor

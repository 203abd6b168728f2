"""Model error: build the true plant from the estimated model.

The robot tsctl loads is the *estimate* the controller knows. The plant the simulator
integrates is derived from it by :func:`make_plant`, so that the model error is real
and documented: scaled masses and inertias, an unknown payload, a second URDF.
:func:`estimated` derives the controller's copy, with friction left out or mis-estimated.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from .exceptions import ConfigError, FrameNotFound
from .robot import Robot, load_robot


@dataclass(frozen=True)
class ModelError:
    """How the true plant and the controller's estimate differ (default: not at all).

    Attributes
    ----------
    mass_scale:
        Every link's mass and rotational inertia in the plant is the estimate's times
        this factor (1.2 = the plant is 20 % heavier than the controller believes).
    payload_mass:
        A point mass [kg] in the plant that the estimate does not know.
    payload_frame:
        Frame carrying the payload; default the robot's tool frame.
    payload_offset:
        Position of the payload in that frame [m].
    friction_scale:
        The estimate's friction is the plant's times this factor (0 = left out). It
        changes the controller's model, not the plant: :func:`estimate_and_plant`
        applies it (and :func:`make_plant` does not).
    plant_urdf:
        A second URDF used as the plant, with the same controlled joints.
    """

    mass_scale: float = 1.0
    payload_mass: float = 0.0
    payload_frame: str | None = None
    payload_offset: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0))
    friction_scale: float = 1.0
    plant_urdf: str | None = None

    def __post_init__(self) -> None:
        for name in ("mass_scale", "payload_mass", "friction_scale"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(f"{name} must be a finite number, got {value!r}")
        if self.mass_scale <= 0:
            raise ConfigError(f"mass_scale must be > 0, got {self.mass_scale}")
        if self.payload_mass < 0 or self.friction_scale < 0:
            raise ConfigError("payload_mass and friction_scale must be >= 0")
        offset = tuple(float(x) for x in self.payload_offset)
        if len(offset) != 3 or not all(math.isfinite(x) for x in offset):
            raise ConfigError(f"payload_offset must be 3 finite numbers, got {offset}")
        object.__setattr__(self, "payload_offset", offset)

    @property
    def is_exact(self) -> bool:
        """Whether plant and estimate are the same model."""
        return (self.mass_scale == 1.0 and self.payload_mass == 0.0
                and self.friction_scale == 1.0 and self.plant_urdf is None)


def scale_masses(model: pin.Model, factor: float) -> pin.Model:
    """A copy of ``model`` with every body's mass and inertia times ``factor``."""
    out = model.copy()
    for i in range(1, out.njoints):
        inertia = out.inertias[i]
        out.inertias[i] = pin.Inertia(inertia.mass * factor, inertia.lever,
                                      inertia.inertia * factor)
    return out


def add_payload(model: pin.Model, frame: str, mass: float,
                offset: tuple[float, float, float]) -> pin.Model:
    """A copy of ``model`` with a point mass [kg] at ``offset`` [m] in ``frame``."""
    if not model.existFrame(frame):
        raise FrameNotFound(frame, [f.name for f in model.frames
                                    if f.type == pin.FrameType.BODY])
    out = model.copy()
    fr = out.frames[out.getFrameId(frame)]
    point = pin.Inertia(mass, np.array(offset, dtype=float), np.zeros((3, 3)))
    out.inertias[fr.parentJoint] = out.inertias[fr.parentJoint] + fr.placement.act(point)
    return out


def make_plant(estimate: Robot, error: ModelError) -> Robot:
    """The true plant that the simulator integrates, given the estimate and the error.

    Applies ``mass_scale``, ``payload_*`` and ``plant_urdf``; ``friction_scale`` concerns
    the estimate (see :func:`estimate_and_plant`).
    """
    plant = estimate
    if error.plant_urdf is not None:
        plant = load_robot(os.fspath(error.plant_urdf), joints=estimate.joint_names,
                           command_gain=dict(zip(estimate.joint_names,
                                                 estimate.command_gain.tolist(), strict=True)),
                           command_limits=dict(zip(estimate.joint_names,
                                                   estimate.command_limit.tolist(),
                                                   strict=True)),
                           q_initial=estimate.q_initial)
    model = plant.model
    if error.mass_scale != 1.0:
        model = scale_masses(model, error.mass_scale)
    if error.payload_mass > 0:
        model = add_payload(model, error.payload_frame or estimate.tool_frame,
                            error.payload_mass, error.payload_offset)
    return plant.replace(model=model, name=f"{estimate.name} (plant)")


def estimate_and_plant(robot: Robot, error: ModelError) -> tuple[Robot, Robot]:
    """The controller's estimate and the true plant for ``robot`` under ``error``.

    ``robot`` is what was identified: the plant is built from it by :func:`make_plant`
    (mass scale, payload, second URDF) and the estimate by :func:`estimated` (friction
    scale). Pass the first to the controller and the second to :func:`tsctl.simulate`.
    """
    return estimated(robot, error), make_plant(robot, error)


def estimated(robot: Robot, error: ModelError) -> Robot:
    """The controller's model: ``robot`` with its friction scaled by ``friction_scale``."""
    if error.friction_scale == 1.0:
        return robot
    return robot.replace(friction=robot.friction.scaled(error.friction_scale))

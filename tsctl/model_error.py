"""Model error: build the true plant from the estimated model.

The robot tsctl loads is the *estimate* the controller knows. The plant the simulator
integrates is derived from it by :func:`make_plant`, so that the model error is real
and documented: scaled masses and inertias, an unknown payload, another armature, a
second URDF. :func:`estimated` derives the controller's copy, with friction left out or
mis-estimated. :func:`make_plant_engine` builds the engine that integrates the plant:
Pinocchio's ABA (:class:`tsctl.simulation.Simulator`), or MuJoCo on the plant's URDF or
on an independent MJCF (:mod:`tsctl.simulation.mujoco_engine`, the extra
``tsctl[mujoco]``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from .exceptions import ConfigError, FrameNotFound, JointError, MissingExtra
from .robot import Robot, load_robot

if TYPE_CHECKING:
    from .simulation.engine import PlantEngine

PLANT_ENGINES = ("pinocchio", "mujoco")
"""The plant engines: Pinocchio's ABA, MuJoCo's ``mj_step``."""

PLANT_ACTUATORS = ("required", "optional")
"""Whether every controlled joint of a plant MJCF must be actuated in the file."""

PerJoint = float | tuple[tuple[str, float], ...] | None
"""A value for every joint, one per named joint, or unset."""


@dataclass(frozen=True)
class ModelError:
    """How the true plant and the controller's estimate differ (default: not at all).

    Parameters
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
        A second URDF used as the plant, with the same controlled joints (and the
        estimate's armature, which no URDF holds).
    armature_scale:
        The plant's armature is the estimate's (or ``plant_armature``, or the MJCF's)
        times this factor.
    plant_armature:
        The plant's armature [kg·m² or kg], one value for all joints or one per named
        joint (``((joint, value), ...)``), instead of the estimate's or the MJCF's;
        joints not named keep theirs.
    plant_engine:
        What integrates the plant: ``"pinocchio"`` (ABA, default) or ``"mujoco"`` (the
        plant's URDF compiled by MuJoCo, :func:`tsctl.simulation.mujoco_engine.urdf_plant`).
    plant_mjcf:
        An MJCF file as the true plant, integrated by MuJoCo
        (:func:`tsctl.simulation.mujoco_engine.mjcf_plant`); implies ``plant_engine =
        "mujoco"``.
    plant_joints:
        Estimate joint -> joint of ``plant_mjcf``, where the names do not match
        (``((estimate_joint, plant_joint), ...)``).
    plant_actuators:
        ``"required"``: each controlled joint of ``plant_mjcf`` must have an actuator
        or an ``actuatorfrcrange``; ``"optional"``: one without has tsctl's limits only.
    """

    mass_scale: float = 1.0
    payload_mass: float = 0.0
    payload_frame: str | None = None
    payload_offset: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0))
    friction_scale: float = 1.0
    plant_urdf: str | None = None
    armature_scale: float = 1.0
    plant_armature: PerJoint = None
    plant_engine: str = "pinocchio"
    plant_mjcf: str | None = None
    plant_joints: tuple[tuple[str, str], ...] | None = None
    plant_actuators: str = "required"

    def __post_init__(self) -> None:
        for name in ("mass_scale", "payload_mass", "friction_scale", "armature_scale"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(f"{name} must be a finite number, got {value!r}")
        if self.mass_scale <= 0:
            raise ConfigError(f"mass_scale must be > 0, got {self.mass_scale}")
        if self.payload_mass < 0 or self.friction_scale < 0 or self.armature_scale < 0:
            raise ConfigError("payload_mass, friction_scale and armature_scale must be >= 0")
        self._check_plant()
        offset = tuple(float(x) for x in self.payload_offset)
        if len(offset) != 3 or not all(math.isfinite(x) for x in offset):
            raise ConfigError(f"payload_offset must be 3 finite numbers, got {offset}")
        object.__setattr__(self, "payload_offset", offset)

    def _check_plant(self) -> None:
        """Check the keys that choose the plant's model and engine."""
        if self.plant_engine not in PLANT_ENGINES:
            raise ConfigError(f"plant_engine must be one of {', '.join(PLANT_ENGINES)}, got "
                              f"{self.plant_engine!r}")
        if self.plant_actuators not in PLANT_ACTUATORS:
            raise ConfigError(f"plant_actuators must be one of {', '.join(PLANT_ACTUATORS)}, "
                              f"got {self.plant_actuators!r}")
        if self.plant_mjcf is not None:
            if self.plant_urdf is not None:
                raise ConfigError("give plant_urdf or plant_mjcf, not both: each is the plant")
            object.__setattr__(self, "plant_engine", "mujoco")
        elif self.plant_joints is not None or self.plant_actuators != "required":
            raise ConfigError("plant_joints and plant_actuators apply to a plant_mjcf only")
        armature = self.plant_armature
        values = dict(armature).values() if isinstance(armature, tuple) else \
            ([] if armature is None else [armature])
        for value in values:
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ConfigError(f"plant_armature values must be finite numbers >= 0, got "
                                  f"{value!r}")

    @property
    def is_exact(self) -> bool:
        """Whether plant and estimate are the same model, integrated by the same engine."""
        return (self.mass_scale == 1.0 and self.payload_mass == 0.0
                and self.friction_scale == 1.0 and self.plant_urdf is None
                and self.armature_scale == 1.0 and self.plant_armature is None
                and self.plant_engine == "pinocchio" and self.plant_mjcf is None)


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

    Applies ``mass_scale``, ``payload_*``, ``plant_urdf``, ``plant_armature`` and
    ``armature_scale``; ``friction_scale`` concerns the estimate (see
    :func:`estimate_and_plant`). A ``plant_mjcf`` is no Pinocchio model: its plant is
    built by :func:`make_plant_engine`.

    Parameters
    ----------
    estimate:
        The robot as identified (the controller's model, friction aside).
    error:
        The model error.
    """
    plant = estimate
    if error.plant_urdf is not None:
        names = estimate.joint_names

        def per_joint(values: np.ndarray) -> dict[str, float]:
            return dict(zip(names, values.tolist(), strict=True))

        plant = load_robot(os.fspath(error.plant_urdf), joints=names,
                           command_gain=per_joint(estimate.command_gain),
                           command_limits=per_joint(estimate.command_limit),
                           q_initial=estimate.q_initial,
                           armature=per_joint(estimate.armature))
    model = plant.model
    if error.mass_scale != 1.0:
        model = scale_masses(model, error.mass_scale)
    if error.payload_mass > 0:
        model = add_payload(model, error.payload_frame or estimate.tool_frame,
                            error.payload_mass, error.payload_offset)
    armature = plant_armature(plant, error)
    if not np.array_equal(armature, plant.armature):
        model = model.copy() if model is plant.model else model
        model.armature = armature
    return plant.replace(model=model, name=f"{estimate.name} (plant)")


def plant_armature(robot: Robot, error: ModelError) -> np.ndarray:
    """The armature per joint of ``robot``'s plant: ``plant_armature``, then the scale."""
    armature = robot.armature
    given = error.plant_armature
    if isinstance(given, tuple):
        for joint, value in given:
            if joint not in robot.joint_names:
                raise JointError(joint, f"plant_armature: '{joint}' is not a controlled joint.",
                                 robot.joint_names)
            armature[robot.joint_names.index(joint)] = value
    elif given is not None:
        armature[:] = given
    return armature * error.armature_scale


def make_plant_engine(robot: Robot, error: ModelError, *, rate: float = 1000.0,
                      substeps: int = 1) -> PlantEngine:
    """The engine that integrates ``robot``'s true plant under ``error``.

    Parameters
    ----------
    robot:
        What was identified (as :func:`estimate_and_plant` takes it).
    error:
        The model error; ``plant_engine`` and ``plant_mjcf`` choose the engine.
    rate:
        Control rate [Hz] of the run.
    substeps:
        Integration steps per control period.

    Pass the engine to :func:`tsctl.simulate` as its ``plant``.
    """
    from .simulation import Simulator

    if error.plant_mjcf is None and error.plant_engine == "pinocchio":
        return Simulator(make_plant(robot, error), rate=rate, substeps=substeps)
    engine = mujoco_engine()
    if error.plant_mjcf is None:
        return engine.urdf_plant(make_plant(robot, error), rate=rate, substeps=substeps)
    given = error.plant_armature
    armature = None
    if given is not None:  # the MJCF's armature is read later: mark the joints to replace
        armature = _mjcf_armature(robot, given)
    edits = engine.MjcfEdits(error.mass_scale, error.payload_mass,
                             error.payload_frame or robot.tool_frame, error.payload_offset,
                             error.armature_scale, armature)
    return engine.mjcf_plant(error.plant_mjcf, robot, rate=rate, substeps=substeps,
                             joints=dict(error.plant_joints or ()),
                             actuators=error.plant_actuators, edits=edits)


def _mjcf_armature(robot: Robot, given: float | tuple[tuple[str, float], ...]
                   ) -> dict[str, float]:
    """``plant_armature`` as joint -> value for an MJCF plant."""
    values: Mapping[str, float] = dict(given) if isinstance(given, tuple) else \
        dict.fromkeys(robot.joint_names, float(given))
    for joint in values:
        if joint not in robot.joint_names:
            raise JointError(joint, f"plant_armature: '{joint}' is not a controlled joint.",
                             robot.joint_names)
    return dict(values)


def mujoco_engine():  # type: ignore[no-untyped-def]
    """:mod:`tsctl.simulation.mujoco_engine`, or :class:`MissingExtra` naming ``tsctl[mujoco]``."""
    try:
        import mujoco  # noqa: F401
    except ImportError as error:
        raise MissingExtra("mujoco", "mujoco") from error
    from .simulation import mujoco_engine as engine

    return engine


def estimate_and_plant(robot: Robot, error: ModelError) -> tuple[Robot, Robot]:
    """The controller's estimate and the true plant for ``robot`` under ``error``.

    ``robot`` is what was identified: the plant is built from it by :func:`make_plant`
    (mass scale, payload, second URDF) and the estimate by :func:`estimated` (friction
    scale). Pass the first to the controller and the second to :func:`tsctl.simulate`.

    Parameters
    ----------
    robot:
        The robot as identified.
    error:
        The model error.
    """
    return estimated(robot, error), make_plant(robot, error)


def estimated(robot: Robot, error: ModelError) -> Robot:
    """The controller's model: ``robot`` with its friction scaled by ``friction_scale``."""
    if error.friction_scale == 1.0:
        return robot
    return robot.replace(friction=robot.friction.scaled(error.friction_scale))

"""The robot record: a Pinocchio model of the controlled joints, with limits, K and friction.

:func:`tsctl.robot.load_robot` (:mod:`.load`) builds a :class:`Robot` from a URDF path or
a robot name.

Joint coordinates. tsctl writes every configuration as ``n`` joint values ``q`` (angles
[rad] or displacements [m]), one per controlled joint, with ``n = model.nv``. For
revolute, prismatic and continuous joints this is exact; a continuous joint, which
Pinocchio stores as ``(cos q, sin q)``, is converted by :meth:`Robot.pin_q`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError, JointError
from .friction import Friction

SIMPLE_JOINTS = {"RX", "RY", "RZ", "RevoluteUnaligned", "PX", "PY", "PZ", "PrismaticUnaligned"}
CONTINUOUS_JOINTS = {"RUBX", "RUBY", "RUBZ", "RevoluteUnboundedUnaligned"}
"""Pinocchio joint kinds tsctl controls: one coordinate, and the unbounded revolute ones."""


@dataclass(frozen=True, eq=False)
class Robot:
    """A fixed-base serial arm as tsctl controls it.

    The armature (rotor inertia reflected through the gearbox) of each joint lives in
    the Pinocchio model, ``model.armature`` (:attr:`armature`): CRBA, RNEA, ABA and
    ``computeMinverse`` add it to :math:`M`'s diagonal.

    Parameters
    ----------
    name:
        Short name, used in results and tables.
    model:
        Pinocchio model of the controlled joints only (``nv = dof``).
    visual_model:
        Visual geometry, or ``None`` when the meshes did not resolve.
    joint_names:
        Controlled joints, in model order.
    command_gain:
        :math:`K` diagonal, :math:`\\tau = K u` (27) [N·m per command unit].
    command_limit:
        :math:`u^{max}` (34), (40) [command unit].
    friction:
        Joint friction of this model, in torque units.
    q_initial:
        Default initial configuration [rad or m].
    command_unit:
        Unit of :math:`u` (``"N·m"`` when K = 1).
    tool_frame:
        Frame whose trace the viewer draws; ``""``: the model's last frame.
    urdf_path:
        The URDF the model was built from (``None`` if built in memory).
    package_dirs:
        Directories searched for ``package://`` meshes.
    visual_error:
        Why ``visual_model`` is ``None``, if it is.
    spec:
        The specification :func:`load_robot` was given (name or URDF path).
    encoder_counts:
        Encoder counts per revolution (quadrature included; per metre for a prismatic
        joint) per joint, 0 where unknown; ``None`` if none is known. From the sidecar
        key ``encoder_counts``; read by :func:`tsctl.simulation.sensing.sensing_preset`.
    locked_joints:
        The joints of the source model that are not controlled, with the value [rad or
        m] each is locked at (``pinocchio.buildReducedModel``), in model order.
    torque_rate_limit:
        :math:`|\\dot\\tau_i|^{max}` [N·m/s] per joint, ``inf`` where a joint has none;
        ``None`` if no joint has one. From the sidecar key ``torque_rate_limit`` or
        ``load_robot(torque_rate_limits=...)`` (a Franka arm refuses a command whose
        torque changes faster than 1000 N·m/s). The hardware loop
        (:mod:`tsctl.hardware`) clips every step's change to it; see
        :attr:`command_rate_limit` for the command's.
    """

    name: str
    model: pin.Model
    visual_model: pin.GeometryModel | None
    joint_names: tuple[str, ...]
    command_gain: np.ndarray
    command_limit: np.ndarray
    friction: Friction
    q_initial: np.ndarray
    command_unit: str = "N·m"
    tool_frame: str = ""
    urdf_path: Path | None = None
    package_dirs: tuple[str, ...] = ()
    visual_error: str | None = None
    spec: str = ""
    encoder_counts: tuple[float, ...] | None = None
    locked_joints: tuple[tuple[str, float], ...] = ()
    torque_rate_limit: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = self.model.nv
        if self.torque_rate_limit is not None:
            rate = np.array(self.torque_rate_limit, dtype=float).reshape(-1)
            if rate.size != n or not np.all(rate > 0):  # NaN fails too
                raise ConfigError(f"torque_rate_limit needs {n} values > 0 (inf: none on that "
                                  f"joint), got {rate.tolist()}")
            rate.setflags(write=False)
            object.__setattr__(self, "torque_rate_limit",
                               rate if np.any(np.isfinite(rate)) else None)
        for name in ("command_gain", "command_limit", "q_initial"):
            value = np.array(getattr(self, name), dtype=float).reshape(-1)
            if value.size != n:
                raise ConfigError(f"{name} needs {n} entries (one per joint), got {value.size}")
            if not np.all(np.isfinite(value)):
                raise ConfigError(f"{name} must be finite, got {value.tolist()}")
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        for name in ("command_gain", "command_limit"):
            bad = np.flatnonzero(getattr(self, name) <= 0)
            if bad.size:
                joint = self.joint_names[bad[0]]
                raise JointError(joint, f"{name} of joint '{joint}' must be > 0")
        if self.friction.dof != n:
            raise ConfigError(f"friction has {self.friction.dof} joints, the model {n}")
        armature = np.asarray(self.model.armature, dtype=float)
        bad = np.flatnonzero(~(np.isfinite(armature) & (armature >= 0)))
        if bad.size:
            joint = self.joint_names[bad[0]]
            raise JointError(joint, f"armature of joint '{joint}' must be a finite number "
                             f">= 0, got {armature[bad[0]]!r}")
        kinds = [self.model.joints[i].shortname().removeprefix("JointModel")
                 for i in range(1, self.model.njoints)]
        object.__setattr__(self, "_continuous", any(k in CONTINUOUS_JOINTS for k in kinds))
        if not self.tool_frame:
            object.__setattr__(self, "tool_frame", self.model.frames[-1].name)

    @property
    def dof(self) -> int:
        """Number of controlled joints :math:`n`."""
        return int(self.model.nv)

    @property
    def torque_limit(self) -> np.ndarray:
        """:math:`\\tau^{max} = K u^{max}` (2) [N·m]."""
        return self.command_gain * self.command_limit

    @property
    def armature(self) -> np.ndarray:
        """Armature per joint [kg·m² or kg], ``model.armature``: :math:`M + \\mathrm{diag}(a)`."""
        return np.array(self.model.armature, dtype=float)

    @property
    def command_rate_limit(self) -> np.ndarray | None:
        """:math:`|\\dot u_i|^{max} = |\\dot\\tau_i|^{max} / K_i` [command unit/s], or ``None``."""
        if self.torque_rate_limit is None:
            return None
        return self.torque_rate_limit / self.command_gain

    @property
    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper joint limits [rad or m] (infinite for continuous joints)."""
        lower = np.full(self.dof, -np.inf)
        upper = np.full(self.dof, np.inf)
        for i in range(1, self.model.njoints):
            joint = self.model.joints[i]
            if joint.nq == joint.nv:
                lower[joint.idx_v] = self.model.lowerPositionLimit[joint.idx_q]
                upper[joint.idx_v] = self.model.upperPositionLimit[joint.idx_q]
        return lower, upper

    @property
    def velocity_limit(self) -> np.ndarray:
        """Velocity limits [rad/s or m/s], 0 where none is given.

        URDF ``<limit velocity>``, or the sidecar's ``velocity_limit``, or
        ``load_robot(velocity_limits=...)``.
        """
        return np.array(self.model.velocityLimit, dtype=float)

    @property
    def continuous_joints(self) -> bool:
        """Whether a joint is continuous: Pinocchio's q is not the joint values (:meth:`pin_q`)."""
        return self._continuous  # type: ignore[attr-defined, no-any-return]

    def pin_q(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration vector of joint values ``q``.

        ``q`` itself when no joint is continuous; else a new array, a continuous joint's
        angle as :math:`(\\cos q_i, \\sin q_i)`.

        Parameters
        ----------
        q:
            Joint values (n,) [rad or m].
        """
        if not self._continuous:  # type: ignore[attr-defined]
            return q
        out = np.empty(self.model.nq)
        for i in range(1, self.model.njoints):
            joint = self.model.joints[i]
            if joint.nq == 2:
                angle = q[joint.idx_v]
                finite = math.isfinite(angle)  # an infinite angle is NaN, never an exception
                out[joint.idx_q] = math.cos(angle) if finite else math.nan
                out[joint.idx_q + 1] = math.sin(angle) if finite else math.nan
            else:
                out[joint.idx_q] = q[joint.idx_v]
        return out

    def __repr__(self) -> str:
        limits = ", ".join(f"{x:.3g}" for x in self.command_limit)
        return (f"Robot({self.name!r}, dof={self.dof}, joints={list(self.joint_names)}, "
                f"u_max=[{limits}] {self.command_unit})")

    def replace(self, **changes: object) -> Robot:
        """A copy with some attributes replaced (see :func:`dataclasses.replace`).

        Parameters
        ----------
        **changes:
            New values of fields, by name (checked as on construction).
        """
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

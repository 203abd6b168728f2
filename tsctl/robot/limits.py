"""Per-joint limits a user gives: one parser, one meaning, below every subpackage.

:func:`per_joint` reads a number (for every joint) or one number per joint, each
**> 0**: a value of zero or less is always an error, never "no limit". Where a limit
may be absent on some joints (``unlimited=True``), that joint's entry is ``inf``. The
URDF writes ``<limit velocity="0">`` for "not given"; that meaning belongs to the
robot's own data and is translated once, where the robot's limits are read
(:func:`resolve_velocity_limit` with ``True``).

Used by the controllers (:class:`tsctl.TimeScalingController`,
:class:`tsctl.LookaheadController`, TOPP-RA tracking), the viable set
(:class:`tsctl.planning.ViableSet`), the TOPP-RA planner and the sensing chain
(:mod:`tsctl.simulation.sensing`). It imports nothing of tsctl but the robot record and
the exceptions, so that :mod:`tsctl.planning` and :mod:`tsctl.control` both may use it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import cast

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError, URDFError
from .robot import Robot

PerJointValue = float | Sequence[float] | np.ndarray | None


def per_joint(value: PerJointValue, n: int, what: str, *,
              unlimited: bool = False) -> np.ndarray | None:
    """``value`` as ``n`` numbers > 0 (one value broadcast), or ``None`` for ``None``.

    ``unlimited``: ``inf`` is allowed (no limit on that joint); otherwise every entry must
    be finite. Anything else (not numbers, a wrong count, NaN, ≤ 0) is a one-line
    :class:`~tsctl.ConfigError` naming ``what``.
    """
    if value is None:
        return None
    try:
        array = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigError(f"{what} must be a number or one number per joint, got "
                          f"{value!r}") from None
    if array.size == 1:
        array = np.full(n, array[0])
    if array.size != n:
        raise ConfigError(f"{what} needs 1 or {n} entries (one per joint), got {array.size}")
    valid = (array > 0) & (np.isfinite(array) | unlimited)  # NaN fails too
    if not np.all(valid):
        must = "> 0 (inf: no limit)" if unlimited else "finite and > 0"
        raise ConfigError(f"{what} must be {must}, got {array.tolist()}")
    return array


def check_joint_ranges(model: pin.Model, what: object) -> None:
    """Raise :class:`~tsctl.exceptions.URDFError` for a joint whose range is inverted or NaN.

    Every one-coordinate joint of ``model`` (a continuous joint has none): lower must
    not be above upper. ``what``: the robot or file, for the message.
    """
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if joint.nq != 1:
            continue
        low, high = float(lower[joint.idx_q]), float(upper[joint.idx_q])
        if not low <= high:  # NaN too
            raise URDFError(f"{what}: joint '{model.names[j]}' has the position range "
                            f"[{low:g}, {high:g}], lower not below upper; fix its <limit>")


def resolve_velocity_limit(robot: Robot,
                           spec: bool | float | Sequence[float] | np.ndarray | None
                           ) -> np.ndarray | None:
    """:math:`v^{max}` [rad/s or m/s] per joint from a controller's ``velocity_limit``.

    ``None`` or ``False``: no limit (returns ``None``). ``True``: the robot's
    :attr:`~tsctl.Robot.velocity_limit` (URDF ``<limit velocity>``, or the sidecar's
    override), where 0 (the URDF's "not given") means no limit on that joint. A number
    or one per joint: those values, by :func:`per_joint` (each > 0; ``inf`` = no limit
    on that joint). ``None`` is returned if no joint is limited. The array returned is
    read-only.
    """
    if spec is None or spec is False:
        return None
    if spec is True:
        urdf = np.array(robot.velocity_limit, dtype=float)
        limit = np.where(urdf > 0, urdf, np.inf)
    else:
        limit = cast(np.ndarray, per_joint(spec, robot.dof, "velocity limit", unlimited=True))
    if not np.any(np.isfinite(limit)):
        return None
    limit.setflags(write=False)
    return limit

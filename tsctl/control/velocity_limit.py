"""Which joint-speed limits a controller enforces: :func:`resolve_velocity_limit`."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..exceptions import ConfigError
from ..robot import Robot


def resolve_velocity_limit(robot: Robot,
                           spec: bool | float | Sequence[float] | np.ndarray | None
                           ) -> np.ndarray | None:
    """:math:`v^{max}` [rad/s or m/s] per joint from a controller's ``velocity_limit``.

    ``None`` or ``False``: no limit (returns ``None``). ``True``: the robot's
    :attr:`~tsctl.Robot.velocity_limit` (URDF ``<limit velocity>``, or the sidecar's
    override). A number or one per joint: those values. Entries that are infinite, or
    zero in the URDF (no limit given), do not limit their joint; ``None`` is returned
    if no joint is limited. A given value must be > 0 (one-line
    :class:`~tsctl.ConfigError`).
    """
    if spec is None or spec is False:
        return None
    n = robot.dof
    if spec is True:
        limit = np.array(robot.velocity_limit, dtype=float)
        limit = np.where(limit > 0, limit, np.inf)
    else:
        try:
            limit = np.array(spec, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ConfigError(f"velocity limit must be a number or one per joint, got "
                              f"{spec!r}") from None
        if limit.size == 1:
            limit = np.full(n, limit[0])
        if limit.size != n:
            raise ConfigError(f"velocity limit needs 1 or {n} entries (one per joint), got "
                              f"{limit.size}")
        if not np.all(limit > 0):  # NaN fails too
            raise ConfigError(f"velocity limits must be > 0, got {limit.tolist()}")
    if not np.any(np.isfinite(limit)):
        return None
    limit.setflags(write=False)
    return limit

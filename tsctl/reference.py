"""A reference: a path :math:`q_d(s)` and its timing law :math:`s(t)`, checked together.

:class:`Reference` is where the paper's assumptions are checked, once, at the boundary:
:math:`s_0 > 0` (6), :math:`s(t)` increasing (5), :math:`dq_d/ds \\ne 0` (4), and that
the timing law stays inside the path's domain. :func:`check_gravity_margin` checks (3)
for a robot along the path, with :func:`static_margin`, the one computation of (3).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pinocchio as pin

from .exceptions import AssumptionWarning, ConfigError, PathError
from .paths import Path, finite_differences
from .robot import Robot
from .timing import TimingLaw

_GRID = 2001  # samples used to check a path or timing law
_HORIZON = 20.0  # [s] span checked of a timing law that never ends


class Reference:
    """Path plus timing law, validated against (4)-(6).

    Parameters
    ----------
    path:
        The geometric path :math:`q_d(s)`.
    timing:
        The timing law :math:`s(t)`, with :math:`s(0) = s_0 > 0`.

    Raises
    ------
    PathError
        If an assumption of the method does not hold; the message says where.
    """

    def __init__(self, path: Path, timing: TimingLaw) -> None:
        self.path, self.timing = path, timing
        s0 = timing.s_start
        if not (math.isfinite(s0) and s0 > 0):
            raise PathError(
                f"the timing law starts at s0 = {s0:g}; the method needs s0 > 0 (6), "
                "since beta1 = M q_d'(sigma) s vanishes at s = 0. Shift the path parameter."
            )
        if s0 < path.s_start:
            raise PathError(f"the timing law starts at s0 = {s0:g}, before the path's "
                            f"domain [{path.s_start:g}, {path.s_end:g}]")
        if not path.periodic and not math.isfinite(timing.t_end):
            raise PathError(f"the path ends at s_f = {path.s_end:g} but the timing law never "
                            "stops; use a rest-to-rest or constant-speed law that ends at s_f")
        if not path.periodic and timing.s_end > path.s_end + 1e-12:
            raise PathError(f"the timing law goes to s = {timing.s_end:g}, beyond the path's "
                            f"end s_f = {path.s_end:g}")
        self._check_timing()
        self._check_path()

    @property
    def finite(self) -> bool:
        """Whether the task ends: the path has an end and the timing law reaches it."""
        return not self.path.periodic

    @property
    def s_end(self) -> float:
        """Final path parameter :math:`s_f` of the task (``inf`` if periodic)."""
        return self.timing.s_end if self.finite else math.inf

    @property
    def nominal_duration(self) -> float:
        """Time [s] at which the timing law reaches :math:`s_f` (``inf`` if never)."""
        return self.timing.t_end

    def _check_timing(self) -> None:
        t_end = self.timing.t_end if math.isfinite(self.timing.t_end) else _HORIZON
        t = np.linspace(0.0, t_end, _GRID)
        table = self.timing.sample(t)
        if not np.all(np.isfinite(table)):
            k = int(np.flatnonzero(~np.all(np.isfinite(table), axis=1))[0])
            raise PathError(f"the timing law is not finite at t = {t[k]:g} s")
        s, ds = table[:, 0], table[:, 1]
        if np.any(np.diff(s) < -1e-12) or np.any(ds < -1e-12):
            k = int(np.argmin(np.minimum(np.append(np.diff(s), 0.0), ds)))
            raise PathError(f"the timing law decreases near t = {t[k]:g} s; s(t) must be "
                            "strictly increasing (5)")
        if s[-1] <= s[0]:
            raise PathError("the timing law does not advance: s(t_end) = s(0)")

    def _check_path(self) -> None:
        s_last = self.path.s_end if self.finite else self.timing.evaluate(_HORIZON)[0]
        s = np.linspace(self.timing.s_start, s_last, _GRID)
        q, dq, ddq = self.path.derivatives(s)
        if q.ndim != 2 or q.shape[1] != self.path.dim:
            raise PathError(f"the path returns shape {q.shape}, expected (m, {self.path.dim})")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq)) and np.all(np.isfinite(ddq))):
            raise PathError("the path is not finite on its domain")
        speed = np.linalg.norm(dq, axis=1)
        if np.any(speed < 1e-9):
            k = int(np.argmin(speed))
            raise PathError(f"dq_d/ds vanishes at s = {s[k]:g}; the method needs "
                            "dq_d/ds != 0 along the path (4)")
        self._check_derivatives(s[1:-1:40])

    def _check_derivatives(self, s: np.ndarray) -> None:
        """Refuse a path whose derivatives disagree with central differences of it."""
        h = 1e-5 * max(1.0, float(s[-1] - s[0]))
        first, second = finite_differences(self.path, s, h)
        for name, (exact, numeric) in (("dq_d/ds", first), ("d²q_d/ds²", second)):
            scale = 1.0 + np.abs(exact).max()
            bad = np.abs(exact - numeric).max(axis=1) > 1e-4 * scale
            if bad.any():
                k = int(np.flatnonzero(bad)[0])
                raise PathError(f"{name} of the path disagrees with finite differences of "
                                f"it at s = {s[k]:.4g}; give the exact derivatives")

    def check_robot(self, robot: Robot) -> None:
        """Check that the path has one coordinate per controlled joint of ``robot``.

        Parameters
        ----------
        robot:
            The robot to follow the path.
        """
        check_path_joints(self.path, robot)

    def __repr__(self) -> str:
        return f"Reference({self.path!r}, {self.timing!r})"


def gravity_torque(robot: Robot, q: np.ndarray) -> np.ndarray:
    """:math:`g(q)` of the robot's model [N·m], at ``q`` (n,) or at each row of ``q`` (m, n)."""
    q = np.asarray(q, dtype=float)
    data = robot.model.createData()
    g = np.array([pin.computeGeneralizedGravity(robot.model, data, robot.pin_q(x))
                  for x in np.atleast_2d(q)])
    return g if q.ndim == 2 else g[0]


def static_demand(robot: Robot, q: np.ndarray) -> np.ndarray:
    r"""The left side of (3), :math:`|g_i(q)| + f^M_{c,i}` [N·m], at ``q`` or each row of it."""
    return np.abs(gravity_torque(robot, q)) + robot.friction.static_bound()


def static_margin(robot: Robot, q: np.ndarray) -> np.ndarray:
    r""":math:`\tau^{max}_i - |g_i(q)| - f^M_{c,i}` [N·m]; assumption (3) holds where > 0."""
    return robot.torque_limit - static_demand(robot, q)


def check_gravity_margin(robot: Robot, reference: Reference, samples: int = 201) -> list[str]:
    """Warn where assumption (3), :math:`|g_i(q)| + f^M_{c,i} < \\tau^{max}_i`, fails.

    Returns the warning messages (one per joint that fails), each naming the joint and
    the path parameter where the margin is smallest.
    """
    reference.check_robot(robot)
    s_last = reference.s_end if reference.finite else reference.timing.evaluate(_HORIZON)[0]
    s = np.linspace(reference.timing.s_start, s_last, samples)
    need = static_demand(robot, reference.path.positions(s))
    messages = []
    for i, joint in enumerate(robot.joint_names):
        k = int(np.argmax(need[:, i]))
        if need[k, i] >= robot.torque_limit[i]:
            text = (f"assumption (3) fails on joint '{joint}': |g| + f_c = {need[k, i]:.3g} N·m "
                    f">= tau_max = {robot.torque_limit[i]:.3g} N·m at s = {s[k]:.4g}")
            warnings.warn(text, AssumptionWarning, stacklevel=2)
            messages.append(text)
    return messages


def check_path_joints(path: Path, robot: Robot) -> None:
    """Raise :class:`~tsctl.ConfigError` unless ``path`` has one coordinate per joint."""
    if path.dim != robot.dof:
        raise ConfigError(
            f"the path has {path.dim} joints but {robot.name} controls {robot.dof} "
            f"({', '.join(robot.joint_names)}); give a path of dimension {robot.dof}"
        )

r"""Time-optimal, torque-feasible timing of a path by TOPP-RA (optional extra ``toppra``).

Along :math:`q = q_d(s)`, with :math:`x = \dot s^2` and :math:`u_s = \ddot s`, the
torque of the model (1) is affine in :math:`(u_s, x)` up to friction:

.. math::

    \tau = \underbrace{M q_d'}_{a(s)} u_s
          + \underbrace{(M q_d'' + C(q, q_d') q_d')}_{b(s)} x
          + \underbrace{g + f_c(q_d')}_{c(s)} + F_v q_d' \sqrt{x},
    \qquad |\tau| \le \mu K u^{max}

(:math:`\mu` = ``margin``). :math:`a, b, c` come from Pinocchio RNEA of the given
model. Friction is handled so that the plan is feasible for the model as written
(:mod:`tsctl.planning.torque_model`, shared with the viable set):

* Coulomb :math:`f_c`: along a forward traversal the sign of :math:`\dot q_i` is the
  sign of :math:`q_{d,i}'(s)`. Where that sign changes, or is zero, within one grid
  step of a grid point, the upper limit is checked with :math:`+f_c^+` and the lower
  one with :math:`-f_c^-` (both values the jump can take).
* Viscous :math:`F_v q_d' \sqrt{x}` is not linear in :math:`x`. Where it pushes
  :math:`\tau` towards a limit it is bounded by the tangent of :math:`\sqrt x` at the
  previous pass's :math:`\hat x` (an upper bound, exact at :math:`\hat x`); where it
  pulls away from the limit it is dropped. Pass 0 omits it; each further pass is
  feasible for the exact expression.

The constraints use toppra's interpolation discretisation: the constant
:math:`\ddot s` of each segment is checked at both of its ends.

Joint speed limits :math:`|q_{d,i}'(s)\dot s| \le v_i^{max}` (``velocity_limit``) are
toppra's ``JointVelocityConstraint``, a bound on :math:`x` at each grid point.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import cast

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError, MissingExtra, PlanningError
from ..paths import Circle, Path
from ..reference import check_path_joints
from ..robot import Robot
from ..robot.limits import resolve_velocity_limit
from .planned_timing import PlannedTiming
from .torque_model import TINY_X, coulomb_directions, coulomb_terms, viscous_tangent

NO_LIMIT = 1e9  # [rad/s] stands for an infinite joint speed limit (toppra needs numbers)


@dataclass(frozen=True, eq=False)
class Plan:
    r"""A TOPP-RA plan and how it was made.

    Attributes
    ----------
    timing:
        The planned timing law, for :class:`tsctl.Reference`.
    grid, s_dot:
        Grid points :math:`s_k` and planned :math:`\dot s_k` [1/s] of the whole window.
    torque_limit:
        :math:`\mu K u^{max}` used [N·m].
    margin:
        :math:`\mu`.
    planning_time:
        Wall-clock time of the planning [s].
    mean_speed:
        Time-optimal mean :math:`\dot s` [1/s]: over one cycle for a periodic path,
        :math:`(s_f - s_0)/t_f` for a finite one.
    """

    timing: PlannedTiming
    grid: np.ndarray
    s_dot: np.ndarray
    torque_limit: np.ndarray
    margin: float
    planning_time: float
    mean_speed: float

    @property
    def duration(self) -> float:
        """Traversal time [s] (finite path) or time of the first part plus one cycle."""
        return self.timing.duration


def path_period(path: Path) -> float:
    r"""Path length of one period of a periodic path (:math:`2\pi/v_0` for a circle)."""
    if isinstance(path, Circle):
        return 2.0 * math.pi / path.speed
    period = getattr(path, "period", None)
    if not isinstance(period, (int, float)) or not (math.isfinite(period) and period > 0):
        raise ConfigError(f"{type(path).__name__} is periodic but has no 'period'; give "
                          "period= to the planner")
    return float(period)


def torque_rows(robot: Robot, path: Path, grid: np.ndarray, limit: np.ndarray,
                x_hat: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    r"""Coefficients of the torque limits along ``path`` on ``grid`` (module docstring).

    Rows 0..n-1 are :math:`a u_s + b x + c \le \tau^{max}`, rows n..2n-1
    :math:`a u_s + b x + c \ge -\tau^{max}`, with :math:`\tau^{max}` = ``limit`` [N·m]
    and ``x_hat`` the tangent points of the viscous bound (``None``: viscous left out).
    Returns ``a, b, c`` of shape (len(grid), 2n), and the torque bounds ``g`` (2n,)
    for toppra's :math:`F v \le g` with :math:`F = \mathrm{diag}(I, -I)`.
    """
    model, data, fr = robot.model, robot.model.createData(), robot.friction
    q, dq, ddq = path.derivatives(grid)
    zero = np.zeros(robot.dof)
    grav = np.array([pin.rnea(model, data, robot.pin_q(x), zero, zero) for x in q])
    a = np.array([pin.rnea(model, data, robot.pin_q(x), zero, d)
                  for x, d in zip(q, dq, strict=True)]) - grav
    b = np.array([pin.rnea(model, data, robot.pin_q(x), d, dd)
                  for x, d, dd in zip(q, dq, ddq, strict=True)]) - grav
    up_positive, lo_negative = coulomb_directions(dq)  # shared with tsctl.planning.viable
    fc_up, fc_lo = coulomb_terms(up_positive, lo_negative, fr.coulomb_positive,
                                 fr.coulomb_negative)
    b_up, b_lo = b.copy(), b.copy()
    c_up, c_lo = grav + fc_up, grav + fc_lo
    if x_hat is not None:  # tangent bound of the viscous term F_v q_d' sqrt(x)
        w = fr.viscous * dq
        root = np.sqrt(np.maximum(x_hat, TINY_X))
        for k in range(len(grid)):
            viscous_tangent(w[k], float(root[k]), b_up[k], c_up[k], b_lo[k], c_lo[k])
    g = np.concatenate((limit, limit))
    return np.hstack((a, a)), np.hstack((b_up, b_lo)), np.hstack((c_up, c_lo)), g


def _toppra():  # type: ignore[no-untyped-def]
    try:
        import toppra
        import toppra.algorithm
        import toppra.constraint
        import toppra.interpolator
    except ImportError as error:
        raise MissingExtra("toppra", "toppra") from error
    return toppra


def normalized_rows(a: np.ndarray, b: np.ndarray, c: np.ndarray, F: np.ndarray,
                    g: np.ndarray) -> tuple[np.ndarray | None, ...]:
    r"""The stage rows :math:`F(a u + b x + c) \le g` as unit rows :math:`A u + B x + C \le 0`.

    Each row of each stage is divided by :math:`\sqrt{A^2 + B^2}` (the same set of
    :math:`(u, x)`). toppra's Seidel solver walks along a row's line in steps of its
    coefficients, within :math:`\pm 10^{10}` and with absolute tolerances of
    :math:`10^{-10}`: on a short move (:math:`|q_d'| = 10^{-4}` rad per unit of s)
    the torque rows' :math:`a = M q_d'` is about :math:`10^{-6}`, so reaching the
    :math:`x \approx 10^5` such a move needs leaves that range and the plan fails as
    "not controllable". Returns ``A, B, C`` (N + 1, k), ``F`` = I and ``g`` = 0, and no
    bounds on u and x (toppra's ``compute_constraint_params`` layout).
    """
    A, B, C = a @ F.T, b @ F.T, c @ F.T - g
    norm = np.hypot(A, B)
    scale = np.where(norm > 0.0, 1.0 / np.where(norm > 0.0, norm, 1.0), 1.0)
    k = A.shape[1]
    return A * scale, B * scale, C * scale, np.eye(k), np.zeros(k), None, None


def _solve(robot: Robot, path: Path, grid: np.ndarray, limit: np.ndarray,
           x_hat: np.ndarray | None, v_max: np.ndarray | None = None) -> np.ndarray:
    r"""One TOPP-RA pass from rest to rest; returns :math:`\dot s_k` on ``grid``."""
    ta = _toppra()
    from toppra.constraint.linear_constraint import canlinear_colloc_to_interpolate

    a, b, c, g = torque_rows(robot, path, grid, limit, x_hat)
    n = robot.dof
    F = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), -np.eye(n)]])

    class _Torque(ta.constraint.LinearConstraint):  # type: ignore[misc, name-defined]
        def __init__(self) -> None:
            super().__init__()
            self.identical = True
            self.set_discretization_type(ta.constraint.DiscretizationType.Interpolation)

        def compute_constraint_params(self, _path, gridpoints, *args, **kwargs):  # noqa: D102
            rows = canlinear_colloc_to_interpolate(a, b, c, F, g, None, None, gridpoints,
                                                   identical=True)
            return normalized_rows(*rows[:5])

    class _Exact(ta.interpolator.AbstractGeometricPath):  # type: ignore[misc, name-defined]
        """tsctl's path with its exact derivatives, on the planned window."""

        dof = n
        path_interval = np.array([grid[0], grid[-1]])

        def __call__(self, s, order=0):  # noqa: D102
            return path.derivatives(np.atleast_1d(s))[order].reshape(np.shape(s) + (n,))

    constraints = [_Torque()]
    if v_max is not None:  # |q_d' s_dot| <= v_max at the grid points
        constraints.append(ta.constraint.JointVelocityConstraint(
            np.where(np.isfinite(v_max), v_max, NO_LIMIT)))
    algo = ta.algorithm.TOPPRA(constraints, _Exact(), gridpoints=grid,
                               solver_wrapper="seidel")
    _, sd, _ = algo.compute_parameterization(0.0, 0.0)
    if sd is None or not np.all(np.isfinite(sd)):
        raise PlanningError(f"TOPP-RA found no torque-feasible timing on s in [{grid[0]:g}, "
                        f"{grid[-1]:g}] ({algo.problem_data.return_code.name})")
    return np.maximum(np.asarray(sd, dtype=float), 0.0)


def _passes(robot: Robot, path: Path, grid: np.ndarray, limit: np.ndarray,
            viscous_passes: int, v_max: np.ndarray | None = None) -> np.ndarray:
    """Pass 0 without viscous friction, then ``viscous_passes`` tangent passes."""
    sd = _solve(robot, path, grid, limit, None, v_max)
    if not np.any(robot.friction.viscous > 0):
        return sd
    for _ in range(viscous_passes):
        sd = _solve(robot, path, grid, limit, sd**2, v_max)
    return sd


def plan_toppra(robot: Robot, path: Path, s_start: float, s_end: float | None = None, *,
                margin: float = 0.9, segments: int = 200, period: float | None = None,
                cycles: int = 4, viscous_passes: int = 2,
                velocity_limit: bool | float | np.ndarray | None = None) -> Plan:
    r"""Time-optimal timing of ``path`` under :math:`|\tau| \le \mu K u^{max}` for ``robot``.

    Parameters
    ----------
    robot:
        The model planned with (the estimate, or the true plant for the optimum).
    path:
        The geometric path :math:`q_d(s)`.
    s_start, s_end:
        Window :math:`[s_0, s_f]` of a finite path, traversed from rest to rest.
        For a periodic path ``s_end`` is ignored (see below).
    margin:
        :math:`\mu \in (0, 1]`, fraction of the torque limits :math:`K u^{max}` (2).
    segments:
        Grid segments per period (periodic path) or over :math:`[s_0, s_f]`.
    period:
        Path length of one period; default :func:`path_period`.
    cycles:
        Periods planned, from rest to rest, for a periodic path. The timing law is the
        start of that plan up to the first period whose velocity profile repeats in the
        next one, then that period repeated forever: starting at rest, then the
        time-optimal periodic motion.
    viscous_passes:
        Tangent passes for the viscous term (module docstring).
    velocity_limit:
        Joint speed limits :math:`v^{max}` [rad/s or m/s] the plan keeps: ``True`` for
        the robot's (URDF or sidecar), a number or one per joint; ``None`` (default):
        torque limits only, as before. See
        :func:`tsctl.robot.limits.resolve_velocity_limit`.

    Raises
    ------
    PathError
        If no feasible timing exists (e.g. gravity alone exceeds a limit), or no
        period repeats within ``cycles``.
    """
    if not (isinstance(margin, (int, float)) and 0 < margin <= 1):
        raise ConfigError(f"margin must be in (0, 1], got {margin!r}")
    if not (isinstance(segments, int) and segments >= 8):
        raise ConfigError(f"segments must be an integer >= 8, got {segments!r}")
    check_path_joints(path, robot)
    start = time.perf_counter()

    v_max = resolve_velocity_limit(robot, velocity_limit)
    limit = margin * robot.torque_limit  # μ K u_max [N·m]
    if not path.periodic:
        s_end = path.s_end if s_end is None else s_end
        if not (s_end > s_start >= path.s_start and s_end <= path.s_end):
            raise ConfigError(f"planning window [{s_start:g}, {s_end:g}] is not inside the "
                              f"path's domain [{path.s_start:g}, {path.s_end:g}]")
        grid = np.linspace(s_start, s_end, segments + 1)
        sd = _passes(robot, path, grid, limit, viscous_passes, v_max)
        timing = PlannedTiming(grid, sd)
        mean = (s_end - s_start) / timing.duration
    else:
        if not (isinstance(cycles, int) and cycles >= 3):
            raise ConfigError(f"cycles must be an integer >= 3, got {cycles!r}")
        length = path_period(path) if period is None else float(period)
        grid = s_start + np.linspace(0.0, cycles * length, cycles * segments + 1)
        sd = _passes(robot, path, grid, limit, viscous_passes, v_max)
        k = _repeating_cycle(sd, segments, cycles)
        lo, hi = k * segments, (k + 1) * segments
        cycle_sd = sd[lo:hi + 1].copy()
        cycle_sd[-1] = cycle_sd[0]  # close the cycle exactly
        timing = PlannedTiming(grid[:lo + 1], sd[:lo + 1], (grid[lo:hi + 1], cycle_sd))
        mean = float(cast(float, timing.cycle_mean_speed))  # not None: timing has a cycle
    return Plan(timing=timing, grid=grid, s_dot=sd, torque_limit=limit, margin=float(margin),
                planning_time=time.perf_counter() - start, mean_speed=float(mean))


def _repeating_cycle(sd: np.ndarray, segments: int, cycles: int, tol: float = 1e-6) -> int:
    """First period ``k >= 1`` whose profile equals period ``k+1``'s (last one excluded)."""
    scale = float(np.max(sd))
    for k in range(1, cycles - 1):
        this = sd[k * segments:(k + 1) * segments + 1]
        nxt = sd[(k + 1) * segments:(k + 2) * segments + 1]
        if np.max(np.abs(this - nxt)) <= tol * scale:
            return k
    raise PlanningError(f"no period of the planned motion repeats within {cycles} periods; "
                    "plan more cycles")


def planned_torques(robot: Robot, path: Path, timing: PlannedTiming,
                    t: np.ndarray) -> np.ndarray:
    r"""Torque :math:`\tau(t)` of ``robot`` along :math:`q_d(s(t))` by RNEA plus friction.

    The inverse dynamics (1) of the planned motion, at each time ``t`` [s]; shape
    (len(t), n) [N·m]. For checking a plan on a grid finer than the planner's.
    """
    model, data = robot.model, robot.model.createData()
    out = np.empty((len(t), robot.dof))
    for k, x in enumerate(np.asarray(t, dtype=float)):
        s, sd, sdd = timing.evaluate(float(x))
        q, dq, ddq = path.evaluate(s)
        v = dq * sd
        out[k] = pin.rnea(model, data, robot.pin_q(q), v, ddq * sd * sd + dq * sdd)
        out[k] += robot.friction.torque(v)
    return out

r"""The viable set of a path: the path speeds from which the rest can still be followed.

For a path :math:`q_d(\sigma)`, a model and command limits scaled by :math:`\mu`
(``margin``), the viable set is :math:`\{(\sigma, \dot\sigma) : 0 \le \dot\sigma^2 \le
X(\sigma)\}`, where :math:`X` is the largest :math:`x = \dot\sigma^2` from which some
admissible :math:`\ddot\sigma` keeps every later state admissible:
TOPP-RA's controllable sets (Pham & Pham, IEEE T-RO 34(3), 2018). :math:`X` is
computed on a uniform grid of ``points`` by one backward pass
(:mod:`tsctl.planning.viable_kernels`): from :math:`X = 0` at :math:`s_f` on a finite
path (at rest at the end), around the loop to its fixed point on a periodic one.

The torque model is the planner's (:mod:`tsctl.planning.torque_model`): the rows
:math:`a = M q_d'`, :math:`b = M q_d'' + C(q_d, q_d')q_d'`, gravity :math:`g`,
asymmetric Coulomb by the sign of :math:`q_d'`, viscous bounded conservatively, all in
command space (:math:`K^{-1}`). They come from stored slices of Pinocchio's joint-torque
regressor :math:`Y(q, \dot q, \ddot q)`, :math:`\tau = Y\theta` (linear in the dynamic
parameters :math:`\theta`):

.. math::

    a = (Y(q_d, 0, q_d') - Y(q_d, 0, 0))\theta, \quad
    b = (Y(q_d, q_d', q_d'') - Y(q_d, 0, 0))\theta, \quad g = Y(q_d, 0, 0)\theta

so :meth:`ViableSet.refresh` with new parameters is one matrix-vector product and one
compiled pass, without RNEA calls (an adaptive law can refresh the set during a run).

Pinocchio's regressor leaves out the armature :math:`a_r` (``model.armature``), which
CRBA, RNEA and ABA add to :math:`M`'s diagonal. The rows add it:
:math:`a \mathrel{+}= \mathrm{diag}(a_r) q_d'`, :math:`b \mathrel{+}= \mathrm{diag}(a_r)
q_d''`, so that they are RNEA's (:func:`tsctl.planning.torque_rows`), with :math:`a_r`
the entries :math:`\theta_a` of :math:`\theta` (an identified armature refreshes the set
as the inertial parameters do).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError, PlanningError, TsctlError
from ..identification.parameters import (
    BODY,
    armature_parameters,
    dynamic_parameters,
    friction_parameters,
)
from ..paths import Path
from ..reference import check_path_joints
from ..robot import Robot
from ..robot.limits import resolve_velocity_limit
from ..run_size import MAX_POINTS, check_count, check_memory
from . import viable_kernels as vk
from .toppra_planner import path_period, torque_rows
from .torque_model import coulomb_directions

DEFAULT_MARGIN = 0.95  # μ of the look-ahead's viable set: the rest of the limits is feedback's
DEFAULT_POINTS = 400  # grid points of a viable set (over one period or [s_0, s_f])
POINTS_FIX = "lower --lookahead-points (gains.lookahead_points)"


def check_grid_size(points: int, robot: Robot | None = None) -> None:
    """Refuse more grid points than :data:`~tsctl.run_size.MAX_POINTS`, or than fit in memory.

    Per point the set keeps the regressor slices of three torques (3 n × 10 bodies)
    and its rows (about 8 n + 4 numbers); ``robot`` ``None``: the count only.
    """
    check_count("the viable set's grid points", points, MAX_POINTS, POINTS_FIX)
    if robot is not None:
        n = robot.dof
        per_point = 8 * (3 * n * BODY * (robot.model.njoints - 1) + 8 * n + 4)
        check_memory(f"a viable set of {points} grid points on {n} joints", points * per_point,
                     POINTS_FIX)


def model_parameters(robot: Robot) -> np.ndarray:
    r"""The parameter vector of ``robot`` as :meth:`ViableSet.refresh` takes it.

    :math:`[\theta; \theta_a; \theta_f]`: the inertial :math:`\theta` of
    :func:`tsctl.identification.dynamic_parameters` (per body the 10 values of
    ``model.inertias[b].toDynamicParameters()``, :math:`m, mc, I`), the armature
    :math:`\theta_a` of every joint (``model.armature`` [kg·m²]), then :math:`\theta_f`
    of :func:`tsctl.identification.friction_parameters`, the viscous [N·m·s/rad] and
    Coulomb [N·m] coefficients :math:`F_v, f_c^+, f_c^-` of every joint: the
    identification's layout. Length :math:`10 n_b + 4n`.
    """
    return np.concatenate([dynamic_parameters(robot.model), armature_parameters(robot.model),
                           friction_parameters(robot.friction)])


@dataclass(frozen=True, eq=False)
class _Regressor:
    """Regressor slices on the grid and the Coulomb directions (module docstring)."""

    Y: np.ndarray  # (n, 3, p, N): slices of a, b, g per joint and inertial column in use,
    # the grid points last (vk.regressor_rows runs along them)
    columns: np.ndarray  # indices of those columns in θ
    first: np.ndarray  # (n,) per joint, its first column with a non-zero slice
    dq: np.ndarray  # q_d' on the grid (N, n)
    up_positive: np.ndarray  # Coulomb directions (N, n), tsctl.planning.torque_model
    lo_negative: np.ndarray
    armature: tuple[np.ndarray, np.ndarray]  # K^-1 q_d', K^-1 q_d'': the armature's rows


def _regressor(robot: Robot, path: Path, grid: np.ndarray) -> _Regressor:
    """Slices of ``pin.computeJointTorqueRegressor`` along ``path`` (module docstring)."""
    model, data = robot.model, robot.model.createData()
    q, dq, ddq = path.derivatives(grid)
    zero = np.zeros(robot.dof)
    Y = np.empty((len(grid), 3, robot.dof, BODY * (model.njoints - 1)))
    for k in range(len(grid)):
        pq = robot.pin_q(q[k])
        Yg = pin.computeJointTorqueRegressor(model, data, pq, zero, zero).copy()
        Y[k, 0] = pin.computeJointTorqueRegressor(model, data, pq, zero, dq[k]) - Yg
        Y[k, 1] = pin.computeJointTorqueRegressor(model, data, pq, dq[k], ddq[k]) - Yg
        Y[k, 2] = Yg
    columns = np.flatnonzero(np.any(Y.reshape(-1, Y.shape[-1]) != 0.0, axis=0))
    Y = np.ascontiguousarray(Y[..., columns])
    used = np.any(Y != 0.0, axis=(0, 1))  # (n, p): joint j's column m is ever non-zero
    first = np.array([int(np.argmax(row)) if row.any() else row.size for row in used])
    up_positive, lo_negative = coulomb_directions(dq)
    armature = (dq / robot.command_gain, ddq / robot.command_gain)  # M + diag(a_r), per a_r
    return _Regressor(np.ascontiguousarray(Y.transpose(2, 1, 3, 0)), columns, first,
                      np.ascontiguousarray(dq), up_positive, lo_negative, armature)


class ViableSet:
    r"""The viable set :math:`0 \le \dot\sigma^2 \le X(\sigma)` of a path (module docstring).

    Parameters
    ----------
    robot:
        The model (its parameters are the initial :math:`\theta`; its :math:`K` and
        :math:`u^{max}` stay).
    path:
        The path :math:`q_d(\sigma)`.
    s_start, s_end:
        Grid window :math:`[s_0, s_f]` of a finite path (``s_end`` default the path's
        end); on a periodic path one period from ``s_start`` (``s_end`` ignored).
    margin:
        :math:`\mu \in (0, 1]`: the set keeps :math:`|u| \le \mu u^{max}`, and the
        reference's joint speeds within :math:`\mu v^{max}` (the rest is the tracking
        error's: the arm's speed is the reference's minus :math:`\dot e`).
    points:
        Grid points (segments + 1), at least 9.
    velocity_limit:
        Optional joint speed limits :math:`v^{max}` [rad/s]: caps
        :math:`X \le \min_i (v^{max}_i / |q_{d,i}'|)^2`. Default none; as
        :func:`tsctl.robot.limits.resolve_velocity_limit` reads them (``True``: the robot's;
        a number or one per joint, each > 0, ``inf``: no limit on that joint).
    period:
        Path length of one period (periodic path); default
        :func:`tsctl.planning.path_period`.
    fixed:
        The model stays as given: the rows come once from RNEA
        (:func:`tsctl.planning.torque_rows`), no regressor slices are kept (cheaper to
        build), and :meth:`refresh` cannot take new parameters.

    Attributes
    ----------
    grid:
        :math:`\sigma_k` (N,). On a periodic path the last point is the first plus one period.
    x_max:
        :math:`X_k` [1/s²] (N,); :data:`~tsctl.planning.viable_kernels.INFEASIBLE` (-1) where
        no admissible motion exists, not even rest (e.g. gravity alone beyond a limit).
        The points before such a point are computed as if the path ended there freely:
        nothing can be guaranteed through it.
    x_mvc:
        Maximum velocity curve: the largest :math:`x` with some admissible
        :math:`\ddot\sigma` at each point, before the backward pass (N,); computed
        when first read after a refresh.
    feasible:
        Whether the whole path is viable (rest admissible everywhere).
    window_end:
        :math:`\sigma` of the last grid point of the last refresh: :math:`X = 0` there
        after a receding-horizon refresh (the end of the grid otherwise).
    """

    def __init__(self, robot: Robot, path: Path, s_start: float, s_end: float | None = None,
                 *, margin: float = DEFAULT_MARGIN, points: int = DEFAULT_POINTS,
                 velocity_limit: np.ndarray | None = None, period: float | None = None,
                 fixed: bool = False) -> None:
        if not (isinstance(points, int) and points >= 9):
            raise ConfigError(f"viable-set points must be an integer >= 9, got {points!r}")
        check_grid_size(points, robot)
        s_start = _finite_number("s_start", s_start)
        self.periodic = path.periodic
        if self.periodic:
            length = path_period(path) if period is None else float(period)
            s_end = s_start + length
        else:
            s_end = path.s_end if s_end is None else float(s_end)
            if not (s_end > s_start >= path.s_start and s_end <= path.s_end):
                raise ConfigError(f"viable-set window [{s_start:g}, {s_end:g}] is not inside "
                                  f"the path's domain [{path.s_start:g}, {path.s_end:g}]")
        check_path_joints(path, robot)
        self.grid = np.linspace(float(s_start), float(s_end), points)
        self.delta = float(self.grid[1] - self.grid[0])
        self.window_end = float(self.grid[-1])
        self.s_start = float(s_start)
        v_max = resolve_velocity_limit(robot, velocity_limit)
        self._inv_gain = 1.0 / robot.command_gain
        self._u_max = np.asarray(robot.command_limit, dtype=float)
        self.x_max = np.empty(points)
        self._x_mvc = np.empty(points)
        self._work = np.zeros((vk.WORK_ROWS, robot.dof + 1))
        self._spares: list[tuple[np.ndarray, tuple[np.ndarray, ...], np.ndarray]] = []
        theta = model_parameters(robot)
        self.parameter_count = theta.size
        self._theta_given = theta  # the robot's own, for the rows of prepare(own_joints=)
        self._given_rows: tuple[np.ndarray, ...] | None = None  # theirs on the grid, once
        if fixed:  # rows once from RNEA (the planner's torque_rows), no regressor
            self._regressor: _Regressor | None = None
            self._rows, dq = _fixed_rows(robot, path, self.grid)
            self.cap = _velocity_cap(dq, v_max)
            self.margin = _checked_margin(margin)
            self.feasible, self._pass_args = self._pass(0, points, self._rows, self.x_max,
                                                        self.margin, self._work)
            self._mvc_valid = False
            return
        self._regressor = _regressor(robot, path, self.grid)
        self.cap = _velocity_cap(self._regressor.dq, v_max)
        self._rows = tuple(np.zeros((points, robot.dof)) for _ in range(5))
        self.margin = _checked_margin(margin)
        self.refresh(theta, margin)

    def rows(self, theta: np.ndarray, lo: int = 0, hi: int | None = None
             ) -> tuple[np.ndarray, ...]:
        r"""Command-space rows ``A, B, CU, CL, W`` (N, n) for parameters :math:`\theta`.

        ``A`` = :math:`K^{-1}a`, ``B`` = :math:`K^{-1}b`, ``CU``/``CL`` =
        :math:`K^{-1}(g + f_c)` of the upper/lower rows, ``W`` = :math:`K^{-1}F_v q_d'`.
        Only grid points ``lo..hi-1`` are recomputed (the others keep their values); the
        arrays are the set's own, overwritten by the next call.
        """
        self._rows_into(self._theta(theta), lo, self.grid.size if hi is None else hi,
                        self._rows)
        return self._rows

    def _rows_into(self, theta: np.ndarray, lo: int, hi: int,
                   rows: tuple[np.ndarray, ...], own: np.ndarray | None = None) -> None:
        """:meth:`rows` of grid points ``lo..hi-1`` into the arrays ``rows``.

        ``own`` (n,) bool: those joints' rows from the robot's own parameters instead
        (the estimate's rows an adopted model keeps, :meth:`prepare`).
        """
        self._theta_rows(theta, lo, hi, rows)
        if own is not None and np.any(own):
            if self._given_rows is None:  # the robot's own parameters never change
                self._given_rows = tuple(np.empty_like(r) for r in rows)
                self._theta_rows(self._theta_given, 0, self.grid.size, self._given_rows)
            for mine, theirs in zip(rows, self._given_rows, strict=True):
                mine[lo:hi, own] = theirs[lo:hi, own]

    def _theta_rows(self, theta: np.ndarray, lo: int, hi: int,
                    rows: tuple[np.ndarray, ...]) -> None:
        """The rows of parameters ``theta`` at grid points ``lo..hi-1`` into ``rows``."""
        R, n = self._regressor, self._u_max.size
        if R is None:
            raise ConfigError("this ViableSet was built with fixed=True: it keeps no "
                              "regressor, so it cannot take new parameters")
        window = slice(lo, hi)
        inertial = theta.size - 4 * n
        vk.regressor_rows(R.Y, lo, hi, R.first, np.ascontiguousarray(theta[R.columns]),
                          self._inv_gain, R.dq, R.up_positive, R.lo_negative,
                          np.ascontiguousarray(theta[inertial + n:].reshape(3, n)), *rows)
        armature = theta[inertial:inertial + n]
        if np.any(armature != 0.0):  # diag(a_r) q_d', diag(a_r) q_d'' (module docstring)
            rows[0][window] += armature * R.armature[0][window]
            rows[1][window] += armature * R.armature[1][window]

    def refresh(self, theta: np.ndarray, margin: float | None = None,
                window: tuple[float, float] | None = None) -> bool:
        r"""Recompute :attr:`x_max` for parameters :math:`\theta`; returns :attr:`feasible`.

        ``theta`` as :func:`model_parameters` returns it; ``margin`` :math:`\mu`
        (default: the last one). One product with the stored regressor slices and one
        compiled pass: :meth:`prepare` and :meth:`adopt` at once.

        ``window = (sigma, horizon)`` (finite path): a receding horizon. Only the grid
        points in :math:`[\sigma, \sigma + h]` are recomputed, with the terminal
        condition "at rest at the horizon's end" (:math:`X = 0` there; :math:`s_f` if
        nearer): the cost is that of the window, not of the path. The rest keeps its
        values, so refresh the window ahead of :math:`\sigma` well before it is reached.
        """
        self.adopt(self.prepare(theta, margin, window))
        return bool(self.feasible)

    def prepare(self, theta: np.ndarray, margin: float | None = None,
                window: tuple[float, float] | None = None, spare: bool = True,
                own_joints: np.ndarray | None = None) -> _Plan:
        """:meth:`refresh`'s work into arrays not in use; :meth:`adopt` swaps them in.

        For a model update beside a real-time loop: :attr:`x_max`, the rows and
        :attr:`margin` stay as they are until :meth:`adopt`, so a step never reads a
        half-made set. ``spare``: reuse an array set that an earlier :meth:`adopt` freed
        (else new arrays, e.g. for a refresh made in the loop itself). ``own_joints``
        (n,) bool: these joints' rows from the robot's own parameters, as an adopted
        model that keeps them has (:meth:`tsctl.control.EstimatedModel.prepare_parameters`).
        """
        theta = self._theta(theta)
        margin = self.margin if margin is None else _checked_margin(margin)
        lo, hi = self._window(window)
        points, n = self.grid.size, self._u_max.size
        if spare and self._spares:
            x, rows, work = self._spares.pop()
        else:
            x = np.empty(points)
            rows = tuple(np.zeros((points, n)) for _ in range(5))
            work = np.zeros((vk.WORK_ROWS, n + 1))
        if (lo, hi) != (0, points):  # the points outside the window keep their values
            x[:] = self.x_max
            for mine, live in zip(rows, self._rows, strict=True):
                mine[:] = live
        self._rows_into(theta, lo, hi, rows, own_joints)
        feasible, args = self._pass(lo, hi, rows, x, margin, work)
        return _Plan(x, rows, work, margin, float(self.grid[hi - 1]), feasible, args)

    def adopt(self, plan: _Plan) -> None:
        """Use the set of :meth:`prepare` from now on; the one in use until now is freed."""
        self._spares.append((self.x_max, self._rows, self._work))
        self.x_max, self._rows, self._work = plan.x_max, plan.rows, plan.work
        self.margin, self.window_end = plan.margin, plan.window_end
        self.feasible, self._pass_args, self._mvc_valid = plan.feasible, plan.pass_args, False

    def _theta(self, theta: np.ndarray) -> np.ndarray:
        """``theta`` as a float array, checked: the shape of :func:`model_parameters`, finite."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (self.parameter_count,):
            raise ConfigError(f"theta must be a 1-D parameter vector as model_parameters() "
                              f"returns, got shape {theta.shape}")
        if not np.all(np.isfinite(theta)):
            raise ConfigError(f"theta must be finite, got {np.count_nonzero(~np.isfinite(theta))} "
                              "NaN or infinite entries")
        return theta

    def _pass(self, lo: int, hi: int, rows: tuple[np.ndarray, ...], x: np.ndarray,
              margin: float, work: np.ndarray) -> tuple[bool, tuple[Any, ...]]:
        """The compiled pass over grid points ``lo..hi-1`` of ``rows`` into ``x``.

        Returns whether the set is feasible and the pass's arguments (for
        :attr:`x_mvc` and :meth:`optimum`).
        """
        limit = margin * self._u_max
        cap = self.cap * (margin * margin)  # the speeds keep the margin too: (μ v_max)²
        has_viscous = np.any(rows[4] != 0.0, axis=1)
        args: tuple[Any, ...] = (self.delta, cap, *rows, limit, has_viscous)
        if self.periodic:
            feasible = vk.periodic_pass(*args, x, work)  # type: ignore[call-arg]
        else:
            part = slice(lo, hi)
            feasible = vk.backward_pass(  # type: ignore[call-arg]
                0.0, self.delta, cap[part], *(r[part] for r in rows), limit,
                has_viscous[part], x[part], work)
        return bool(feasible), args

    def _window(self, window: tuple[float, float] | None) -> tuple[int, int]:
        """Grid indices ``lo, hi`` (exclusive) of a receding-horizon window."""
        if window is None or self.periodic:
            return 0, self.grid.size
        sigma, horizon = window
        if not (math.isfinite(horizon) and horizon > 0):
            raise ConfigError(f"horizon must be a finite path length > 0, got {horizon!r}")
        eps = 1e-9  # grid points within rounding of sigma or of the horizon's end count
        lo = min(max(int(math.floor((sigma - self.s_start) / self.delta + eps)), 0),
                 self.grid.size - 2)
        return lo, min(self.grid.size, lo + 2 + int(math.ceil(horizon / self.delta - eps)))

    @property
    def x_mvc(self) -> np.ndarray:
        """Maximum velocity curve (N,) [1/s²] of the current parameters, computed on demand."""
        if not self._mvc_valid:
            vk.max_velocity_curve(*self._pass_args, self._x_mvc, self._work)  # type: ignore[call-arg]
            self._mvc_valid = True
        return self._x_mvc

    def sigma_dot_max(self, sigma: float) -> float:
        r"""Largest viable :math:`\dot\sigma` at ``sigma`` [1/s] (linear in :math:`x`)."""
        x, _ = vk.interpolate(self.x_max, self.s_start, self.delta, self.periodic, sigma)
        return math.sqrt(max(x, 0.0))

    def optimum(self) -> tuple[np.ndarray, float]:
        r"""The time-optimal :math:`x_k` inside the set and its traversal time [s].

        Finite path: from rest at :math:`s_0` to rest at :math:`s_f`. Periodic: the
        periodic optimum (forward passes around the loop until :math:`x_0` repeats), and
        the time of one period.
        """
        if not self.feasible:
            raise PlanningError("the path is not viable under these limits: no optimum")
        delta, rows, limit = self.delta, self._rows, self._pass_args[-2]
        x = np.empty_like(self.x_max)
        start = self.x_max[0] if self.periodic else 0.0
        for _ in range(100 if self.periodic else 1):
            try:
                time = vk.forward_pass(start, delta, self.x_max, *rows, limit, x, self._work)  # type: ignore[call-arg]
            except ZeroDivisionError:  # the speed is zero at two grid points in a row
                raise PlanningError("the path cannot be traversed under these limits: the "
                                    "time-optimal speed is zero along a segment (a velocity "
                                    "limit too small?): no optimum") from None
            if abs(x[-1] - start) <= 1e-9 * max(1.0, start):
                break
            start = x[-1]
        return x, float(time)


@dataclass(frozen=True, eq=False)
class _Plan:
    """A viable set computed by :meth:`ViableSet.prepare`, not yet in use."""

    x_max: np.ndarray
    rows: tuple[np.ndarray, ...]
    work: np.ndarray
    margin: float
    window_end: float
    feasible: bool
    pass_args: tuple[Any, ...]


def _checked_margin(margin: Any) -> float:
    """``margin`` as a float in (0, 1], or a :class:`ConfigError`."""
    if not (isinstance(margin, (int, float)) and 0 < margin <= 1):
        raise ConfigError(f"margin must be in (0, 1], got {margin!r}")
    return float(margin)


def _finite_number(name: str, value: Any) -> float:
    """``value`` as a float, or a :class:`ConfigError` naming ``name`` unless finite."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not math.isfinite(number):
        raise ConfigError(f"viable-set {name} must be a finite number, got {value!r}")
    return number


def _fixed_rows(robot: Robot, path: Path, grid: np.ndarray
                ) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """Rows ``A, B, CU, CL, W`` of the model as it is (the planner's RNEA rows), and q_d'."""
    n = robot.dof
    a, b, c, _ = torque_rows(robot, path, grid, robot.torque_limit)  # viscous left out
    k_inv = 1.0 / robot.command_gain
    dq = path.derivatives(grid)[1]
    rows = tuple(np.ascontiguousarray(x * k_inv) for x in (
        a[:, :n], b[:, :n], c[:, :n], c[:, n:], robot.friction.viscous * dq))
    return rows, dq


def _velocity_cap(dq: np.ndarray, v_max: np.ndarray | None) -> np.ndarray:
    r""":math:`\min_i (v^{max}_i/|q_{d,i}'|)^2` per grid point (inf without a limit).

    ``v_max`` as :func:`tsctl.robot.limits.resolve_velocity_limit` returns it (``inf``: no
    limit on that joint).
    """
    if v_max is None:
        return np.full(dq.shape[0], np.inf)
    with np.errstate(divide="ignore"):
        ratio = np.where(np.abs(dq) > 0, v_max / np.abs(dq), np.inf)
    return np.min(ratio, axis=1) ** 2


def viable_set(robot: Robot, path: Path, s_start: float, s_end: float | None = None, *,
               margin: float = DEFAULT_MARGIN, points: int = DEFAULT_POINTS,
               velocity_limit: np.ndarray | None = None) -> ViableSet:
    """The :class:`ViableSet` of ``path`` for ``robot`` (the constructor's arguments)."""
    return ViableSet(robot, path, s_start, s_end, margin=margin, points=points,
                     velocity_limit=velocity_limit)


def time_optimum(robot: Robot, path: Path, s_start: float, s_end: float = math.inf, *,
                 points: int = DEFAULT_POINTS, velocity_limit: np.ndarray | None = None
                 ) -> tuple[float, float]:
    r"""The time-optimal traversal of ``path`` for ``robot`` at the full limits (:math:`\mu = 1`).

    Returns ``(mean_speed [1/s], time [s])``: on a periodic path (``s_end`` infinite)
    the periodic optimum's mean :math:`\dot s` and period time; on a finite path from
    rest at ``s_start`` to rest at ``s_end``. ``(nan, nan)`` if the path is not viable
    (e.g. gravity alone exceeds a limit), a periodic path has no known period, or the
    path's joint count is not the robot's.
    ``velocity_limit``: joint speed limits [rad/s] the optimum must keep too (default none).
    """
    try:
        vs = ViableSet(robot, path, s_start, None if path.periodic else s_end, margin=1.0,
                       points=points, fixed=True, velocity_limit=velocity_limit)
        if not vs.feasible:
            return math.nan, math.nan
        _, time = vs.optimum()
    except TsctlError:  # ConfigError, PathError, PlanningError: no optimum to compare with
        return math.nan, math.nan
    return float((vs.grid[-1] - vs.grid[0]) / time), float(time)

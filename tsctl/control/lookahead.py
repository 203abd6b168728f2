r"""Look-ahead time scaling: the paper's bounds (17)-(21) plus a bound from the viable set.

The controller keeps the paper's structure: computed torque on :math:`q_d(\sigma)`, the
instantaneous torque bounds at the measured state with the full limits, and the timing
law :math:`s(t)` as the speed the user asks for. It adds one bound: the reference state
:math:`(\sigma, \dot\sigma)` of the next step must stay inside the viable set of the path
(:class:`tsctl.planning.ViableSet`), computed with a margin :math:`\mu < 1` on the
limits so that the feedback terms keep the rest (``docs/method.md``).
"""

from __future__ import annotations

import math
import warnings
from typing import Any, cast

import numpy as np

from ..exceptions import ConfigError
from ..paths.kernels import PYTHON
from ..planning.viable import DEFAULT_MARGIN, DEFAULT_POINTS, ViableSet, model_parameters
from ..reference import Reference
from ..robot import Robot
from ..robot.limits import resolve_velocity_limit
from . import lookahead_kernels as LK
from .controller import (
    CompiledController,
    Diagnostics,
    _Flag,
    check_shapes,
    not_finite,
    path_into,
)
from .gains import TrackingGainRows, TrackingGains, _positive, barrier_rate, disturbance_gain
from .kernels import BAD_MEASUREMENT

END_TOLERANCE = 1e-9  # relative distance to s_f at which sigma is taken to have arrived


def _warn_not_viable(viable: ViableSet, name: str) -> None:
    """Warn where no motion, not even rest, is admissible (the set gives no bound there)."""
    bad = viable.grid[viable.x_max < 0.0]
    where = f" (sigma {bad.min():.4g} to {bad.max():.4g})" if bad.size else ""
    warnings.warn(f"the path is not viable for {name} within {viable.margin:g} of the limits "
                  f"on {bad.size} of {viable.grid.size} grid points{where}: not even rest is "
                  "admissible there, so the look-ahead bound is left out near them and the "
                  "actuators will saturate", stacklevel=3)


class LookaheadDiagnostics(Diagnostics):
    """:class:`~tsctl.control.Diagnostics` plus ``conflict``.

    ``conflict``: the look-ahead bound lay below the torque lower bound, and the torque
    bound won.
    """

    SCALARS = Diagnostics.SCALARS + ("conflict",)  # type: ignore[assignment]
    __slots__ = ()
    conflict = _Flag(LK.CONFLICT, "Whether the look-ahead bound was below the torque bound")

    def __init__(self, n: int) -> None:
        super().__init__(n)
        self.values = np.append(self.values, 0.0)


class LookaheadController(TrackingGainRows, CompiledController):
    r"""Computed torque on :math:`q_d(\sigma)`, :math:`\ddot\sigma` within torque and viable set.

    :math:`\sigma` and :math:`\dot\sigma` are the controller's states, integrated with
    :math:`\ddot\sigma` held over the period; :math:`c = \sigma/s` is reported. The law
    steers the path speed to the timing law's:

    .. math::

        \ddot\sigma^* = \ddot s + k_{v\sigma}(\dot s - \dot\sigma)
        \;[+\, k_{p\sigma}(s - \sigma) \text{ on a finite path}]

    then :math:`\ddot\sigma = \mathrm{sat}(\ddot\sigma^*; \ddot\sigma^{min},
    \min(\ddot\sigma^{max}, \ddot\sigma^{la}))`, with the torque bounds of (17)-(21) at
    the measured state (full limits) and :math:`\ddot\sigma^{la}` the largest
    :math:`\ddot\sigma` whose next state is in the viable set
    (:func:`tsctl.control.lookahead_kernels.lookahead_bound`). When
    :math:`\ddot\sigma^{la} < \ddot\sigma^{min}` the torque bound wins and the step is
    counted as a conflict (``conflict``). A finite path ends at rest at :math:`s_f` (the
    viable set is 0 there): once the timing law has ended, the law asks for
    :math:`+\infty` and the look-ahead bound alone brings :math:`\sigma` along the set's
    boundary to rest at :math:`s_f`; from then on the reference holds :math:`q_d(s_f)`.

    Parameters
    ----------
    robot, reference, gains, rate:
        As :class:`~tsctl.TimeScalingController`.
    margin:
        :math:`\mu`, fraction of the limits the viable set may use (default
        :data:`~tsctl.planning.viable.DEFAULT_MARGIN`, 0.95): the
        rest is kept for the feedback terms.
    points:
        Grid points of the viable set, over one period or :math:`[s_0, s_f]`.
    kp_sigma, kv_sigma:
        :math:`k_{p\sigma}` [1/s²], :math:`k_{v\sigma}` [1/s] of the law.
    k_down, k_up:
        Rates [1/s] of the robustness loop: the look-ahead bound uses
        :math:`\rho X(\sigma)`, and :math:`\dot\rho = -k_\downarrow\rho` on every step
        whose bounds crossed or conflicted, :math:`\dot\rho = k_\uparrow(1 - \rho)` on
        the others (:math:`\rho` starts at 1, reported as ``r``). With a model that
        holds, no step crosses and :math:`\rho = 1`; with an optimistic one, the set
        shrinks to where the limits suffice.
    k_recover, quiet_time:
        Once a new model has been adopted (:meth:`adopt_model`, an adaptation's landing)
        and no step has crossed or conflicted for ``quiet_time`` [s] since, ρ recovers at
        ``k_recover`` [1/s] instead of ``k_up``: a set shrunk for the old model's errors
        does not stay shrunk for seconds after the model was corrected. Without a new
        model the conflicts are evidence that the model is optimistic, and ρ recovers at
        ``k_up``.
    velocity_limit:
        Optional joint speed limits [rad/s], as
        :func:`tsctl.robot.limits.resolve_velocity_limit` reads them (``True``: the
        robot's): the viable set keeps the reference's speeds within them, and each
        step keeps the arm's own measured speeds, tracking error included
        (:func:`~tsctl.control.scaling_bounds.arm_speed_bounds`).
    speed_rate:
        λ [1/s] of that arm-speed barrier (default the control rate over
        :data:`~tsctl.control.gains.SPEED_BARRIER_STEPS`).
    horizon:
        Finite path: path length of the receding horizon over which
        :meth:`model_updated` refreshes the set (at rest at its end), so that a refresh
        costs the same on a long path as on a short one; ``None``: the whole path. Once
        :math:`\sigma` is within :math:`h/2` of such a window's end, :meth:`step`
        refreshes the window ahead with the same parameters.

    Attributes
    ----------
    velocity_limit:
        The joint speed limits the viable set keeps [rad/s], or ``None``.
    viable:
        The :class:`~tsctl.planning.ViableSet` of the estimate; ``viable.refresh(theta)``
        updates it for new parameters (the next step uses it).
    """

    name = "lookahead"
    diagnostics: LookaheadDiagnostics

    def __init__(self, robot: Robot, reference: Reference, gains: TrackingGains | None = None,
                 rate: float = 1000.0, margin: float = DEFAULT_MARGIN,
                 points: int = DEFAULT_POINTS,
                 kp_sigma: float = 625.0, kv_sigma: float = 50.0, k_down: float = 10.0,
                 k_up: float = 0.1, k_recover: float = 2.0, quiet_time: float = 0.5,
                 velocity_limit: bool | float | np.ndarray | None = None,
                 horizon: float | None = None, speed_rate: float | None = None) -> None:
        self._init_gains(gains, robot, rate)
        super().__init__(robot, reference, rate)
        self._finite = reference.finite
        if self._finite and not self._s_end > reference.timing.s_start:
            raise ConfigError("the task does not advance: s_f <= s_0")
        s0 = reference.timing.s_start
        self.velocity_limit = resolve_velocity_limit(robot, velocity_limit)
        self.viable = ViableSet(robot, reference.path, s0,
                                self._s_end if self._finite else None, margin=margin,
                                points=points, velocity_limit=self.velocity_limit)
        if not self.viable.feasible:
            _warn_not_viable(self.viable, robot.name)
        self.margin = float(margin)
        theta = model_parameters(robot)
        self._initial = (theta, self.margin)  # restored by reset()
        self._theta = theta  # the parameters of the last refresh
        self._own_joints: np.ndarray | None = None  # its rows kept from the estimate
        self._refreshed = False
        if horizon is not None and not (np.isfinite(horizon) and horizon > 0):
            raise ConfigError(f"horizon must be a path length > 0, got {horizon!r}")
        self.horizon = horizon
        self.speed_rate = barrier_rate(self.rate, speed_rate)
        limited = self.velocity_limit is not None
        v_max = np.full(robot.dof, np.inf) if self.velocity_limit is None \
            else self.velocity_limit
        self._law = np.concatenate((
            [_positive("kp_sigma", kp_sigma), _positive("kv_sigma", kv_sigma), self.dt,
             _positive("k_down", k_down), _positive("k_up", k_up), 1.0 if limited else 0.0,
             self.speed_rate, disturbance_gain(self.rate), _positive("k_recover", k_recover),
             _positive("quiet_time", quiet_time)], v_max))
        self._limit_closing_speed(v_max)
        self._grid = np.array([self.viable.s_start, self.viable.delta,
                               1.0 if self.viable.periodic else 0.0])

    def model_snapshot(self) -> float:
        """:math:`\\sigma` now: where a receding horizon's refresh starts."""
        return float(self.state[LK.SIGMA_STATE])

    def prepare_model(self, theta: np.ndarray, margin: float, snapshot: Any = None,
                      own_joints: np.ndarray | None = None) -> Any:
        r"""The viable set for the new parameters ``theta`` and margin μ, not yet in use.

        With a ``horizon``, only :math:`[\sigma, \sigma + h]` from the snapshot's
        :math:`\sigma` (receding horizon). Computed into spare arrays
        (:meth:`~tsctl.planning.ViableSet.prepare`): the steps keep the set in use until
        :meth:`adopt_model`.

        Parameters
        ----------
        theta:
            The new model parameters (:func:`tsctl.planning.model_parameters`).
        margin:
            μ [-] of the new set.
        snapshot:
            :math:`\sigma` of :meth:`model_snapshot` at the update's start; ``None``: now.
        own_joints:
            (n,) bool: the joints whose rows the model keeps from the estimate as given
            (``None``: none); the set's rows follow the same model.
        """
        sigma = self.model_snapshot() if snapshot is None else float(snapshot)
        window = None if self.horizon is None else (sigma, self.horizon)
        own = None if own_joints is None else np.array(own_joints, dtype=bool)
        return self.viable.prepare(theta, margin, window, own_joints=own), float(margin), \
            (np.array(theta, dtype=float), own)

    def adopt_model(self, prepared: Any) -> None:
        """Use the viable set of :meth:`prepare_model` from the next step on (a swap).

        Parameters
        ----------
        prepared:
            The return value of :meth:`prepare_model`.
        """
        viable, margin, (theta, own) = prepared
        self.viable.adopt(viable)
        self.margin, self._theta, self._own_joints = margin, theta, own
        self._refreshed = True
        self.state[LK.EVIDENCE_STATE] = 1.0  # new evidence: the robustness loop may recover
        self.state[LK.GRACE_STATE] = 1.0  # conflicts the new set causes are not evidence

    def _reset_state(self) -> None:
        r"""Start at :math:`\sigma = s_0`, :math:`\dot\sigma = \dot s(0)`, :math:`c = 1`.

        A viable set refreshed by :meth:`model_updated` returns to the one of the model
        the controller was built with, so that a run does not depend on the one before.
        """
        super()._reset_state()
        self._reset_rows()
        if getattr(self, "_refreshed", False):
            theta, margin = self._initial
            self.viable.refresh(theta, margin)
            self.margin, self._refreshed, self._theta = margin, False, theta
            self._own_joints = None
        s0, s_dot0, _ = self.reference.timing.evaluate(0.0)
        self.state = np.array([1.0, 0.0, 1.0, s0, s_dot0, 1.0, 0.0, 0.0, 0.0])
        self.diagnostics = LookaheadDiagnostics(self.estimate.robot.dof)

    @property
    def finished(self) -> bool:
        """Whether :math:`\\sigma` has reached the end :math:`s_f` of a finite path."""
        return self.state[LK.SIGMA_STATE] >= self._s_end

    def _step_into(self, t: float, q: np.ndarray, v: np.ndarray, u: np.ndarray,
                   q_ref: np.ndarray, v_ref: np.ndarray) -> None:
        """Command :math:`u` [command unit] into ``u``; advances :math:`\\sigma, \\dot\\sigma`.

        Python evaluates the timing law, Pinocchio :math:`\\hat C\\dot q +
        \\hat g` and :math:`\\hat M`; the rest, the path included, is one compiled call,
        :func:`tsctl.control.lookahead_kernels.lookahead_command`.

        Parameters
        ----------
        t, q, v:
            Time [s], measured joint positions and velocities (n,) [rad or m, rad/s or m/s].
        u, q_ref, v_ref:
            (n,) outputs: the command [command unit], :math:`q_r` [rad or m] and
            :math:`\\dot q_r` [rad/s or m/s].
        """
        s, s_dot, s_ddot = self._timing.evaluate(t)
        state, s_end = self.state, self._s_end
        if state[LK.SIGMA_STATE] >= s_end - END_TOLERANCE * max(1.0, abs(s_end)):
            self._hold(q, v, s, u, q_ref, v_ref)
            return
        check_shapes(q, v, self.dof)
        if self.horizon is not None and self.viable.window_end < s_end and \
                state[LK.SIGMA_STATE] > self.viable.window_end - 0.5 * self.horizon:
            self._slide_window()
        kind = self._path_kind
        if kind == PYTHON:  # a path the compiled step cannot evaluate
            path_into(self._path, state[LK.SIGMA_STATE], q_ref, self._work)
        d, m = self.diagnostics, self.estimate
        nle, M = m.dynamics_terms(q, v)
        if LK.lookahead_command(q, v, kind, self._path_data, s, s_dot, s_ddot, self._finite,
                                self._finite and t >= self._t_end, nle, M, m.kernel_model,
                                self._rows, self._law, self._grid, self.viable.x_max,
                                state, u, q_ref, v_ref, d.values) == BAD_MEASUREMENT:
            raise not_finite(q, v)
        d.q_ref, d.v_ref = q_ref, v_ref

    def _slide_window(self) -> None:
        r"""Refresh :math:`[\sigma, \sigma + h]` with the last parameters and margin.

        Called by :meth:`step_into` once :math:`\sigma` is within :math:`h/2` of the window's
        end, where the set is 0 (at rest): without it the reference would brake to rest
        there whenever model updates stop. It costs one refresh of the window, in the
        step (into new arrays, so that a model update preparing its set meanwhile is
        not disturbed).
        """
        window = (self.state[LK.SIGMA_STATE], cast(float, self.horizon))
        self.viable.adopt(self.viable.prepare(self._theta, None, window, spare=False,
                                              own_joints=self._own_joints))

    def _hold(self, q: np.ndarray, v: np.ndarray, s: float, u: np.ndarray, q_ref: np.ndarray,
              v_ref: np.ndarray) -> None:
        """At :math:`s_f`: computed torque on :math:`q_d(s_f)` at rest."""
        d, s_end = self.diagnostics, self._s_end
        self.state[LK.SIGMA_STATE], self.state[LK.SIGMA_DOT_STATE] = s_end, 0.0
        c = s_end / s
        rho = self.state[LK.RHO_STATE]
        self.state[:3] = c, 0.0, rho
        d.sigma, d.sigma_dot, d.c, d.c_dot, d.c_ddot, d.r = s_end, 0.0, c, 0.0, 0.0, rho
        d.c_ddot_min, d.c_ddot_max, d.crossed, d.conflict = -math.inf, math.inf, False, False
        self._hold_into(q, v, s_end, self._gains, self._work, u, q_ref, v_ref)

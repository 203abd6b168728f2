"""Tracking control of online time-scaled reference trajectories, (11)-(26)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import cast

import numpy as np

from ..paths.kernels import PYTHON
from ..reference import Reference
from ..robot import Robot
from ..robot.limits import resolve_velocity_limit
from .controller import CompiledController, check_shapes, not_finite, path_into
from .gains import (
    ScalingGains,
    TrackingGainRows,
    TrackingGains,
    barrier_rate,
    disturbance_gain,
)
from .kernels import BAD_MEASUREMENT, C, time_scaling_command


class TimeScalingController(TrackingGainRows, CompiledController):
    """Computed torque (15) on :math:`q_d(c(t)s(t))`, with :math:`\\ddot c` limited online.

    Each step, with :math:`\\sigma = c s` (11), :math:`\\dot\\sigma = \\dot c s + c \\dot s`,
    :math:`\\gamma = 2\\dot c\\dot s + c\\ddot s` (14) and :math:`q_d', q_d''` at
    :math:`\\sigma`:

    .. math::

        u = \\beta_1 \\ddot c + \\beta_2 \\quad (17), \\qquad
        \\beta_1 = K^{-1}\\hat M(q) q_d' s \\quad (18),

        \\beta_2 = K^{-1}\\left[\\mathrm{RNEA}(q, \\dot q,\\;
            q_d'\\gamma + q_d''\\dot\\sigma^2 + K_v\\dot{\\bar e}_p + K_p\\bar e_p)
            + \\hat F_v\\dot q + \\hat f_c(\\dot q)\\right] \\quad (19)

    :math:`\\ddot c` is the law (24), with :math:`r` from the estimator (25), limited to
    :math:`[\\ddot c^{min}, \\ddot c^{max}]` (20)-(21) by the logic (26). The states
    :math:`c, \\dot c, r` start at 1, 0, 1 (22)-(25) and advance once per period with
    :math:`\\ddot c` held (exact for the double integrator (22)-(23); forward Euler for
    (25)).

    Finite paths. After a saturation, (25) makes :math:`r` follow :math:`c < 1`, so
    when the timing law stops at :math:`s_f`, :math:`\\sigma = c s_f < s_f` would never
    reach the end. Once the timing law has ended, the estimator is replaced by
    :math:`\\dot r = k_r(r^* - r)` with :math:`r^* =` ``homing_target`` (1.02): :math:`c`
    rises, still under the torque limits (20)-(26), :math:`\\sigma` reaches :math:`s_f`
    in finite time, and from then on the reference holds :math:`q_d(s_f)`. While a
    finite timing law runs, :math:`c` may not exceed 1: :math:`\\ddot c \\le
    k_{pc}(1 - c) - k_{vc}\\dot c`. Where braking needs more torque than the limits give,
    (21) would push :math:`c` above 1 and the reference would reach :math:`s_f` early,
    still moving; under the ceiling the actuators saturate instead, and the step is
    recorded as crossed.

    Velocity limits. With ``velocity_limit`` (``True``: the robot's
    :attr:`~tsctl.Robot.velocity_limit`, from the URDF or its sidecar; or one value or
    one per joint [rad/s or m/s]), the bounds (20)-(21) are narrowed so that the
    next step's reference speed :math:`|q_{d,i}'(\\sigma)\\dot\\sigma^+|` stays within
    :math:`v_i^{max}` (:func:`~tsctl.control.scaling_bounds.velocity_scaling_bounds`),
    and so that the arm's own measured speed, tracking error included, approaches its
    limit no faster than the barrier rate ``speed_rate`` λ allows under the
    computed-torque law (:func:`~tsctl.control.scaling_bounds.arm_speed_bounds`; default
    :data:`SPEED_BARRIER_STEPS` periods: λ = rate/10); where torque and speed limits
    conflict, the torque limits win. Default ``None``: not enforced, as in the paper.

    Parameters
    ----------
    robot, reference, gains, rate:
        As :class:`~tsctl.ComputedTorque`.
    scaling:
        :math:`k_{pc}, k_{vc}, k_r` and ``homing_target`` of (24)-(25); default
        ``ScalingGains()`` (:class:`~tsctl.ScalingGains`).
    velocity_limit:
        Joint speed limits [rad/s or m/s] (above): ``True``, a number, one per joint, or
        ``None``.
    speed_rate:
        λ [1/s] of the arm-speed barrier; ``None``: rate / :data:`SPEED_BARRIER_STEPS`.
    """

    name = "time-scaling"

    def __init__(self, robot: Robot, reference: Reference, gains: TrackingGains | None = None,
                 scaling: ScalingGains | None = None, rate: float = 1000.0,
                 velocity_limit: bool | float | Sequence[float] | np.ndarray | None = None,
                 speed_rate: float | None = None) -> None:
        self._init_gains(gains, robot, rate)
        self.scaling = scaling or ScalingGains()
        g = self.scaling  # kvc and kr are resolved by ScalingGains.__post_init__
        self._kpc, self._kvc, self._kr = g.kpc, cast(float, g.kvc), cast(float, g.kr)
        super().__init__(robot, reference, rate)
        self._finite = self._s_end < math.inf  # the timing law reaches an end s_f
        self.velocity_limit = resolve_velocity_limit(robot, velocity_limit)
        limited = self.velocity_limit is not None
        v_max = np.full(robot.dof, np.inf) if self.velocity_limit is None \
            else self.velocity_limit
        self.speed_rate = barrier_rate(self.rate, speed_rate)
        # [k_pc, k_vc, k_r, Δt, r*, limited, s_f, λ, β, v_max...]: the compiled step's (kernels)
        head = np.array([self._kpc, self._kvc, self._kr, self.dt, g.homing_target,
                         1.0 if limited else 0.0, self._s_end, self.speed_rate,
                         disturbance_gain(self.rate)])
        self._scaling: np.ndarray = np.concatenate((head, v_max))
        self._limit_closing_speed(v_max)

    def _reset_state(self) -> None:
        """:math:`c = 1, \\dot c = 0, r = 1`, and the arm-speed barrier without history."""
        super()._reset_state()
        self._reset_rows()

    def _step_into(self, t: float, q: np.ndarray, v: np.ndarray, u: np.ndarray,
                   q_ref: np.ndarray, v_ref: np.ndarray) -> None:
        """Command :math:`u` of (17) [command unit] into ``u``; advances :math:`c, \\dot c, r`.

        Python evaluates the timing law and Pinocchio :math:`\\hat C\\dot q + \\hat g`
        and :math:`\\hat M`; the rest of (11)-(26), the path at :math:`\\sigma = c s` (11)
        included, is one compiled call, :func:`tsctl.control.kernels.time_scaling_command`
        (at the end :math:`s_f` of a finite path it holds :math:`q_d(s_f)` at rest).

        Parameters
        ----------
        t, q, v:
            Time [s], measured joint positions and velocities (n,) [rad or m, rad/s or m/s].
        u, q_ref, v_ref:
            (n,) outputs: the command [command unit], :math:`q_r` [rad or m] and
            :math:`\\dot q_r` [rad/s or m/s].
        """
        s, s_dot, s_ddot = self._timing.evaluate(t)
        check_shapes(q, v, self.dof)
        kind = self._path_kind
        if kind == PYTHON:  # a path the compiled step cannot evaluate
            path_into(self._path, min(self.state[C] * s, self._s_end), q_ref, self._work)
        m, d = self.estimate, self.diagnostics
        nle, M = m.dynamics_terms(q, v)  # Ĉq̇ + ĝ and M̂: RNEA at q̈ = 0, CRBA
        t_end = self._t_end
        if time_scaling_command(q, v, kind, self._path_data, s, s_dot, s_ddot, t >= t_end,
                                self._finite and t < t_end, nle, M, m.kernel_model,
                                self._rows, self._scaling, self.state, u, q_ref, v_ref,
                                d.values) == BAD_MEASUREMENT:
            raise not_finite(q, v)
        d.q_ref, d.v_ref = q_ref, v_ref

"""Tracking control of online time-scaled reference trajectories, (11)-(26)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import cast

import numpy as np

from ..limits import resolve_velocity_limit
from ..reference import Reference
from ..robot import Robot
from .controller import Controller, check_measurement
from .gains import ScalingGains, TrackingGainRows, TrackingGains
from .kernels import time_scaling_command


class TimeScalingController(TrackingGainRows, Controller):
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
    :math:`v_i^{max}` (:func:`~tsctl.control.scaling_bounds.velocity_scaling_bounds`);
    where torque and speed limits conflict, the torque limits win. Default ``None``:
    not enforced, as in the paper.
    """

    name = "time-scaling"

    def __init__(self, robot: Robot, reference: Reference, gains: TrackingGains | None = None,
                 scaling: ScalingGains | None = None, rate: float = 1000.0,
                 velocity_limit: bool | float | Sequence[float] | np.ndarray | None = None
                 ) -> None:
        self._init_gains(gains, robot.dof)
        self.scaling = scaling or ScalingGains()
        g = self.scaling  # kvc and kr are resolved by ScalingGains.__post_init__
        self._kpc, self._kvc, self._kr = g.kpc, cast(float, g.kvc), cast(float, g.kr)
        self._work = np.empty((2, robot.dof))  # scratch of the compiled step
        super().__init__(robot, reference, rate)
        self._s_end = reference.s_end  # s_f, read once (a property chain)
        self.velocity_limit = resolve_velocity_limit(robot, velocity_limit)
        limited = self.velocity_limit is not None
        v_max = np.full(robot.dof, np.inf) if self.velocity_limit is None \
            else self.velocity_limit
        # [k_pc, k_vc, k_r, Δt, r*, limited, v_max...] for the compiled step (kernels)
        head = np.array([self._kpc, self._kvc, self._kr, self.dt, g.homing_target,
                         1.0 if limited else 0.0])
        self._scaling: np.ndarray = np.concatenate((head, v_max))

    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Command :math:`u` of (17) [command unit]; advances :math:`c, \\dot c, r`.

        Python evaluates the timing law and the path at :math:`\\sigma = c s` (11) and
        Pinocchio :math:`\\hat C\\dot q + \\hat g` and :math:`\\hat M`; the rest of
        (11)-(26) is one compiled call, :func:`tsctl.control.kernels.time_scaling_command`.
        """
        d, m = self.diagnostics, self.estimate
        timing = self.reference.timing
        s, s_dot, s_ddot = timing.evaluate(t)
        sigma = self.state[0] * s  # (11)
        s_end = self._s_end
        if sigma >= s_end:  # finite path done: hold q_d(s_f)
            return self._hold(q, v)
        check_measurement(q, v, self.dof)
        qd, dqd, ddqd = self.reference.path.evaluate(sigma)
        nle, M = m.dynamics_terms(q, v)  # Ĉq̇ + ĝ and M̂: RNEA at q̈ = 0, CRBA
        n = q.shape[0]
        u, v_ref = np.empty(n), np.empty(n)
        t_end = timing.t_end
        time_scaling_command(q, v, qd, dqd, ddqd, s, s_dot, s_ddot, t >= t_end,
                             s_end < math.inf and t < t_end, nle, M, self._gains,
                             m.kernel_model, self._scaling, self.state, u, v_ref, d.values,
                             self._work)
        d.q_ref, d.v_ref = qd, v_ref
        return u

    def _hold(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """At the end :math:`s_f` of a finite path: computed torque on :math:`q_d(s_f)` at rest."""
        d, s_end = self.diagnostics, self._s_end
        self.c_dot = 0.0
        d.c, d.r = self.c, self.r
        d.sigma, d.sigma_dot, d.c_dot, d.c_ddot = s_end, 0.0, 0.0, 0.0
        d.c_ddot_min, d.c_ddot_max, d.crossed = -np.inf, np.inf, False
        return self._hold_command(q, v, s_end, self._gains, self._work[0])

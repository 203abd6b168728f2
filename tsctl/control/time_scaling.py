"""Tracking control of online time-scaled reference trajectories, (11)-(26)."""

from __future__ import annotations

import math
from typing import cast

import numpy as np
import pinocchio as pin

from ..reference import Reference
from ..robot import Robot
from .controller import Controller
from .gains import ScalingGains, TrackingGains
from .scaling_bounds import limited_scaling_bounds, select_scaling_acceleration


class TimeScalingController(Controller):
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
    """

    name = "time-scaling"

    def __init__(self, robot: Robot, reference: Reference, gains: TrackingGains | None = None,
                 scaling: ScalingGains | None = None, rate: float = 1000.0) -> None:
        self.gains = gains or TrackingGains()
        self.scaling = scaling or ScalingGains()
        self.kp, self.kv = self.gains.arrays(robot.dof)
        g = self.scaling  # kvc and kr are resolved by ScalingGains.__post_init__
        self._kpc, self._kvc, self._kr = g.kpc, cast(float, g.kvc), cast(float, g.kr)
        super().__init__(robot, reference, rate)
        self._s_end = reference.s_end  # s_f, read once (a property chain)

    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Command :math:`u` of (17) [command unit]; advances :math:`c, \\dot c, r`."""
        d, m = self.diagnostics, self.estimate
        kpc, kvc, kr = self._kpc, self._kvc, self._kr
        reference = self.reference
        timing, path = reference.timing, reference.path
        s, s_dot, s_ddot = timing.evaluate(t)
        c, c_dot, r = self.c, self.c_dot, self.r
        d.c, d.r = c, r
        sigma = c * s  # (11)
        s_end = self._s_end
        if sigma >= s_end:  # finite path done: hold q_d(s_f)
            qd, dqd, ddqd = path.evaluate(s_end)
            self.c_dot = 0.0
            d.sigma, d.sigma_dot, d.c_dot, d.c_ddot = s_end, 0.0, 0.0, 0.0
            d.c_ddot_min, d.c_ddot_max, d.crossed = -np.inf, np.inf, False
            d.q_ref, d.v_ref = qd, 0.0 * dqd
            return m.command(q, v, self.kv * (-v) + self.kp * (qd - q))
        sigma_dot = c_dot * s + c * s_dot  # below (11)
        gamma = 2.0 * c_dot * s_dot + c * s_ddot  # (14)
        qd, dqd, ddqd = path.evaluate(sigma)
        v_ref = dqd * sigma_dot
        a = dqd * gamma
        a += ddqd * (sigma_dot * sigma_dot)  # (13) without c̈ s
        a += self.kv * (v_ref - v)  # K_v ė  (16)
        a += self.kp * (qd - q)  # K_p e  (16)
        beta2 = m.command(q, v, a)  # K⁻¹[M̂ a + Ĉq̇ + ĝ + F̂v q̇ + f̂c(q̇)], one RNEA (19)
        beta1 = pin.crba(m.model, m.data, m.pin_q(q)).dot(dqd)  # M̂ q_d'  (18)
        beta1 *= s if m.unit_gain else s * m.inv_gain  # · s, command space (28)
        c_min, c_max = limited_scaling_bounds(beta1, beta2, m.command_limit,  # (20)-(21)
                                              m.neg_command_limit)
        if t >= timing.t_end:  # finite path, timing law ended: home r to r* > 1
            r_dot = kr * (self.scaling.homing_target - r)
            r_ddot = -kr * r_dot
        else:
            r_dot = -kr * (r - c)  # (25)
            r_ddot = -kr * (r_dot - c_dot)  # derivative of (25)
        v_law = r_ddot + kvc * (r_dot - c_dot) + kpc * (r - c)  # (24)
        c_ddot, crossed = select_scaling_acceleration(v_law, c_min, c_max)  # (26)
        if s_end < math.inf and t < timing.t_end:  # finite task, timed: c <= 1 (ceiling)
            ceiling = kpc * (1.0 - c) - kvc * c_dot
            if c_ddot > ceiling:
                c_ddot, crossed = ceiling, crossed or ceiling < c_min
        u = beta1 * c_ddot  # (17)
        u += beta2
        dt = self.dt
        self.c = c + dt * c_dot + 0.5 * dt * dt * c_ddot  # (22), c̈ held over the period
        self.c_dot = c_dot + dt * c_ddot  # (23)
        self.r = r + dt * r_dot  # (25)
        d.q_ref, d.v_ref, d.sigma, d.sigma_dot, d.c_dot = qd, v_ref, sigma, sigma_dot, c_dot
        d.c_ddot, d.c_ddot_min, d.c_ddot_max, d.crossed = c_ddot, c_min, c_max, crossed
        return u

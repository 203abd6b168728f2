"""Classical computed-torque tracking of the nominal trajectory, (9)-(10)."""

from __future__ import annotations

import numpy as np

from ..reference import Reference
from ..robot import Robot
from .controller import Controller
from .gains import TrackingGains


class ComputedTorque(Controller):
    """Computed torque (9) on the nominal trajectory :math:`q_r(t) = q_d(s(t))` (7).

    .. math::

        u = K^{-1}\\left[\\hat M(q)\\ddot q_0 + \\hat C(q,\\dot q)\\dot q + \\hat g(q)
            + \\hat F_v\\dot q + \\hat f_c(\\dot q)\\right],\\qquad
        \\ddot q_0 = q_d''\\dot s^2 + q_d'\\ddot s + K_v\\dot e_p + K_p e_p

    One RNEA call of the estimated model gives the bracket. The command is not
    limited here: the actuator saturates in the plant, as on a real arm.
    """

    name = "classical"

    def __init__(self, robot: Robot, reference: Reference, gains: TrackingGains | None = None,
                 rate: float = 1000.0) -> None:
        self.gains = gains or TrackingGains()
        self.kp, self.kv = self.gains.arrays(robot.dof)
        super().__init__(robot, reference, rate)

    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Command :math:`u` of (9)-(10) [command unit]."""
        s, s_dot, s_ddot = self.reference.timing.evaluate(t)
        qd, dqd, ddqd = self.reference.path.evaluate(s)
        v_ref = dqd * s_dot
        a = ddqd * (s_dot * s_dot) + dqd * s_ddot  # d²q_d(s)/dt², below (10)
        a += self.kv * (v_ref - v)  # K_v ė_p
        a += self.kp * (qd - q)  # K_p e_p  (10)
        d = self.diagnostics
        d.q_ref, d.v_ref = qd, v_ref
        d.sigma, d.sigma_dot = s, s_dot
        return self.estimate.command(q, v, a)  # u = K⁻¹ τ of (9), (27)-(28)

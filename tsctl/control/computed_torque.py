"""Classical computed-torque tracking of the nominal trajectory, (9)-(10)."""

from __future__ import annotations

import numpy as np

from ..reference import Reference
from ..robot import Robot
from .controller import Controller, check_measurement
from .gains import TrackingGainRows, TrackingGains
from .kernels import tracking_command


class ComputedTorque(TrackingGainRows, Controller):
    """Computed torque (9) on the nominal trajectory :math:`q_r(t) = q_d(s(t))` (7).

    .. math::

        u = K^{-1}\\left[\\hat M(q)\\ddot q_0 + \\hat C(q,\\dot q)\\dot q + \\hat g(q)
            + \\hat F_v\\dot q + \\hat f_c(\\dot q)\\right],\\qquad
        \\ddot q_0 = q_d''\\dot s^2 + q_d'\\ddot s + K_v\\dot e_p + K_p e_p

    Pinocchio gives :math:`\\hat M` and :math:`\\hat C\\dot q + \\hat g` of the estimated
    model; the bracket is :math:`\\hat M\\ddot q_0` plus those, as RNEA would give it. The
    command is not limited here: the actuator saturates in the plant, as on a real arm.
    """

    name = "classical"

    def __init__(self, robot: Robot, reference: Reference, gains: TrackingGains | None = None,
                 rate: float = 1000.0) -> None:
        self._init_gains(gains, robot.dof)
        self._work = np.empty(robot.dof)  # scratch of the compiled step
        super().__init__(robot, reference, rate)

    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Command :math:`u` of (9)-(10) [command unit].

        Python evaluates the timing law and the path, Pinocchio
        :math:`\\hat C\\dot q + \\hat g` and :math:`\\hat M`; one compiled call,
        :func:`tsctl.control.kernels.tracking_command`, does the rest.
        """
        s, s_dot, s_ddot = self.reference.timing.evaluate(t)
        qd, dqd, ddqd = self.reference.path.evaluate(s)
        m, d = self.estimate, self.diagnostics
        check_measurement(q, v, self.dof)
        nle, M = m.dynamics_terms(q, v)  # Ĉq̇ + ĝ and M̂: RNEA at q̈ = 0, CRBA
        n = q.shape[0]
        u, v_ref = np.empty(n), np.empty(n)
        # q̈_0 = q_d'' ṡ² + q_d' s̈ + K_v ė_p + K_p e_p (10); u = K⁻¹ τ of (9), (27)-(28)
        tracking_command(q, v, qd, dqd, ddqd, s_dot, s_ddot, nle, M, self._gains,
                         m.kernel_model, u, v_ref, self._work)
        d.q_ref, d.v_ref = qd, v_ref
        d.sigma, d.sigma_dot = s, s_dot
        return u

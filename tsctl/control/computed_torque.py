"""Classical computed-torque tracking of the nominal trajectory, (9)-(10)."""

from __future__ import annotations

import numpy as np

from ..paths.kernels import PYTHON
from ..reference import Reference
from ..robot import Robot
from .controller import CompiledController, check_shapes, not_finite, path_into
from .gains import TrackingGainRows, TrackingGains
from .kernels import BAD_MEASUREMENT, classical_command


class ComputedTorque(TrackingGainRows, CompiledController):
    """Computed torque (9) on the nominal trajectory :math:`q_r(t) = q_d(s(t))` (7).

    .. math::

        u = K^{-1}\\left[\\hat M(q)\\ddot q_0 + \\hat C(q,\\dot q)\\dot q + \\hat g(q)
            + \\hat F_v\\dot q + \\hat f_c(\\dot q)\\right],\\qquad
        \\ddot q_0 = q_d''\\dot s^2 + q_d'\\ddot s + K_v\\dot e_p + K_p e_p

    Pinocchio gives :math:`\\hat M` and :math:`\\hat C\\dot q + \\hat g` of the estimated
    model; the bracket is :math:`\\hat M\\ddot q_0` plus those, as RNEA would give it. The
    command is not limited to :math:`u^{max}` here: the actuator saturates in the plant,
    as on a real arm. A torque-rate limit (:attr:`tsctl.Robot.torque_rate_limit`), which
    an arm's interface refuses to exceed rather than saturate, clips its change per step
    (:func:`tsctl.control.kernels.keep_command_rate`).

    Parameters
    ----------
    robot:
        The estimated model.
    reference:
        Path and timing law to follow.
    gains:
        :math:`K_p, K_v` of (10); default ``None``: the robot's own,
        :meth:`TrackingGains.for_robot` at ``rate``.
    rate:
        Control rate [Hz].
    """

    name = "classical"

    def __init__(self, robot: Robot, reference: Reference, gains: TrackingGains | None = None,
                 rate: float = 1000.0) -> None:
        self._init_gains(gains, robot, rate)
        super().__init__(robot, reference, rate)

    def _reset_state(self) -> None:
        """The base state, and no last command for the torque-rate limit."""
        super()._reset_state()
        self._reset_rows()

    def _step_into(self, t: float, q: np.ndarray, v: np.ndarray, u: np.ndarray,
                   q_ref: np.ndarray, v_ref: np.ndarray) -> None:
        """Command :math:`u` of (9)-(10) [command unit] into ``u``.

        Python evaluates the timing law, Pinocchio :math:`\\hat C\\dot q + \\hat g` and
        :math:`\\hat M`; one compiled call,
        :func:`tsctl.control.kernels.classical_command`, does the rest, the path included:
        :math:`\\ddot q_0 = q_d'' \\dot s^2 + q_d' \\ddot s + K_v \\dot e_p + K_p e_p`
        (10) and :math:`u = K^{-1}\\tau` of (9), (27)-(28).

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
            path_into(self._path, s, q_ref, self._work)
        m, d = self.estimate, self.diagnostics
        nle, M = m.dynamics_terms(q, v)  # Ĉq̇ + ĝ and M̂: RNEA at q̈ = 0, CRBA
        if classical_command(q, v, kind, self._path_data, s, s_dot, s_ddot, nle, M,
                             m.kernel_model, self._rows, u, q_ref, v_ref,
                             d.values) == BAD_MEASUREMENT:
            raise not_finite(q, v)
        d.q_ref, d.v_ref = q_ref, v_ref

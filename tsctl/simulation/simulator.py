"""Forward simulation of the true plant: Pinocchio ABA, saturation, friction, ZOH.

Plant model, per joint :math:`i`:

.. math::

    M(q)\\ddot q + C(q,\\dot q)\\dot q + g(q) = K\\,\\mathrm{sat}(u) - F_v\\dot q - f_c

The command :math:`u` is held over one control period (zero-order hold) and the plant
is integrated on ``substeps`` equal steps :math:`h` by semi-implicit (symplectic) Euler,
a first-order method:

.. math::

    \\dot q^+ = \\dot q + h\\,\\mathrm{ABA}(q, \\dot q, \\tau - F_v\\dot q - f_c), \\qquad
    q^+ = q + h\\dot q^+

Coulomb friction :math:`f_c` is implicit in :math:`\\dot q^+` (Moreau-Jean time
stepping, :mod:`tsctl.simulation.friction_solver`): a joint whose net torque is below
static friction stays exactly at rest, one that reverses crosses zero without chatter.
When no joint is near rest (every velocity keeps its sign over the step) the implicit
solution is the explicit one, and one ABA call is the whole step.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..robot import Robot
from .actuator import Actuator
from .engine import DEFAULT_VELOCITY_BOUND, PlantEngine
from .kernels import (
    BOUND,
    F_NEG,
    F_POS,
    GAIN,
    LIMIT,
    PLANT_ROWS,
    STEP_OK,
    STEP_REST,
    TAU_NET,
    VISCOUS,
    actuate,
    advance,
    implicit_advance,
)

__all__ = ["DEFAULT_VELOCITY_BOUND", "Simulator"]


class Simulator(PlantEngine):
    """The true plant integrated by Pinocchio's ABA, stepped one control period at a time.

    The ``"pinocchio"`` :class:`~tsctl.simulation.engine.PlantEngine`.

    Parameters
    ----------
    plant:
        The true robot (model, friction, K, limits).
    rate:
        Control rate [Hz]: :meth:`step` advances :math:`1/\\text{rate}` seconds.
    substeps:
        Integration steps per control period.
    velocity_bound:
        A joint speed beyond this [rad/s or m/s] stops the run with
        :class:`~tsctl.SimulationDiverged`. Default: 10x the URDF velocity limit,
        at least 50.
    """

    engine = "pinocchio"
    order = 1  # semi-implicit Euler

    def __init__(self, plant: Robot, rate: float = 1000.0, substeps: int = 1,
                 velocity_bound: float | np.ndarray | None = None) -> None:
        bound = self._setup(plant, rate, substeps, velocity_bound)
        self.plant = plant
        self.model = plant.model
        self.data = plant.model.createData()
        self.actuator = Actuator(plant.command_gain, plant.command_limit)
        self.friction = fr = plant.friction
        n = plant.dof
        # The kernels' constants, rows LIMIT, GAIN, VISCOUS, F_POS, F_NEG, BOUND.
        self._constants = np.empty((PLANT_ROWS, n))  # constants, then the work rows
        self._constants[LIMIT], self._constants[GAIN] = self.actuator.limit, self.actuator.gain
        self._constants[VISCOUS], self._constants[F_POS] = fr.viscous, fr.coulomb_positive
        self._constants[F_NEG] = fr.coulomb_negative
        self._constants[BOUND] = bound
        self.velocity_bound = self._constants[BOUND]  # a view: edits reach the kernels
        self._tau_net = self._constants[TAU_NET]  # ABA's torque (a view), rewritten every step
        self._pin_q = plant.pin_q if plant.continuous_joints else None
        self._substep = np.empty((2, 2, n))  # the states between substeps, two alternating
        self._n, self._shape = n, (n,)
        self._step_constants = (self.model, self.data, self._pin_q, self._constants,
                                self._tau_net)  # read by every step at once
        self.reset(plant.q_initial, np.zeros(plant.dof))

    def reset(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray,
              t: float = 0.0) -> None:
        """Set the state: joint values ``q``, velocities ``v``, time ``t`` [s].

        Parameters
        ----------
        q, v:
            Joint values (n,) [rad or m] and velocities [rad/s or m/s], finite.
        t:
            Time [s] of the state.
        """
        self.q, self.v = self._initial_state(q, v)
        self.t = float(t)
        self._f_warm = np.zeros(self._n)

    def step_into(self, u: np.ndarray, q_next: np.ndarray, v_next: np.ndarray,
                  u_applied: np.ndarray) -> None:
        """:meth:`step`, writing the new ``q, v`` and :math:`\\mathrm{sat}(u)` to the arrays given.

        Afterwards :attr:`q`, :attr:`v` and :attr:`u_applied` are the arrays given.

        Parameters
        ----------
        u:
            The command (n,) [command unit], held over the period.
        q_next, v_next, u_applied:
            (n,) float arrays, other than the current state's (:func:`tsctl.simulate`
            passes the rows of its record): the new ``q``, ``v`` and :math:`\\mathrm{sat}(u)`.
        """
        if not (type(u) is np.ndarray and u.shape == self._shape):
            u = self._as_command(u)
        q, v, h = self.q, self.v, self.h
        model, data, pin_q, plant, tau_net = self._step_constants
        actuate(u, v, plant, u_applied)
        self.u_applied = u_applied
        if self.substeps == 1:  # the common case, without the loop over substeps
            pq = q if pin_q is None else pin_q(q)
            state = advance(q, v, pin.aba(model, data, pq, v, tau_net), h, plant, q_next, v_next)
            if state == STEP_REST:  # a joint reaches or leaves rest: Coulomb implicit
                state = self._implicit(pq, q, v, q_next, v_next)
        else:
            for left in range(self.substeps - 1, -1, -1):  # substeps left after this one
                if left == 0:
                    q_out, v_out = q_next, v_next
                else:
                    q_out, v_out = self._substep[left % 2]
                pq = q if pin_q is None else pin_q(q)
                state = advance(q, v, pin.aba(model, data, pq, v, tau_net), h, plant, q_out,
                                v_out)
                if state == STEP_REST:
                    state = self._implicit(pq, q, v, q_out, v_out)
                q, v = q_out, v_out
        self.t += self.dt
        if state != STEP_OK:  # the state at the end of the period
            self._check_state(q_next, v_next, self.t)
        self.q, self.v = q_next, v_next

    def _implicit(self, pq: np.ndarray, q: np.ndarray, v: np.ndarray, q_next: np.ndarray,
                  v_next: np.ndarray) -> int:
        """Finish a substep with Coulomb friction implicit (``implicit_advance``)."""
        W = self.h * pin.computeMinverse(self.model, self.data, pq)
        return implicit_advance(W, q, v, self.h, self._constants, self._f_warm, q_next, v_next)

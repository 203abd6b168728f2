"""The estimated model, as the controllers see it.

The controllers reach the model only through :class:`EstimatedModel`: RNEA, CRBA and
friction of the estimate :math:`\\hat M, \\hat C\\dot q, \\hat g, \\hat F_v, \\hat f_c`.
Replacing its :attr:`robot`, or :meth:`EstimatedModel.set_parameters` (the adaptive
law of :mod:`tsctl.identification`), changes the model the next step uses.

An adaptive model changes in two halves, so that a real-time loop never waits for it:
:meth:`EstimatedModel.prepare_parameters` writes new parameters into a spare copy of
the Pinocchio model (on the model update's worker, while the loop steps on the model in
use) and :meth:`EstimatedModel.adopt` makes that copy the model in use (in the loop, at
a step boundary: a swap of references).

A prepared model may keep some joints on the estimate's own dynamics (``own_joints``):
row i of :math:`\\hat M`, of :math:`\\hat C\\dot q + \\hat g` and joint i's friction then
come from the estimate as given (:attr:`EstimatedModel.robot`), the other rows from the
new parameters. Each joint's torque is then predicted by the model that explains that
joint's recent measurements better (:mod:`tsctl.identification.adaptive`): an unknown
payload on a wrist's axis changes nothing on that joint, and a model identified from a
path that hardly moves it can be off there by more than the joint's feedback holds.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError
from ..robot import Robot
from ..robot.friction import Friction
from .kernels import COULOMB_NEGATIVE, COULOMB_POSITIVE, FEEDBACK_INERTIA, VISCOUS


class EstimatedModel:
    """Dynamics of the controller's estimate of the robot, via Pinocchio.

    Parameters
    ----------
    robot:
        The estimate (model, friction, command gain K).
    """

    def __init__(self, robot: Robot) -> None:
        self._owned = False
        self._spares: list[tuple[pin.Model, np.ndarray]] = []  # models and rows not in use
        self.robot = robot

    @property
    def robot(self) -> Robot:
        """The estimate; assigning a new one takes effect at the next call."""
        return self._robot

    @robot.setter
    def robot(self, robot: Robot) -> None:
        self._robot = robot
        self.model = robot.model.copy() if self._owned else robot.model
        self._spares = []
        self.data = robot.model.createData()
        self.inv_gain = 1.0 / robot.command_gain  # K^-1 of (28)
        self.friction = fr = robot.friction
        self.own_joints = np.zeros(robot.dof, dtype=bool)  # rows kept from the estimate
        self._own_rows_mask = self.own_joints[:, None]
        self._mixed = False
        self._own_data = robot.model.createData()
        self.pin_q = robot.pin_q
        self._continuous = robot.continuous_joints  # q needs Robot.pin_q for Pinocchio
        # Rows VISCOUS, COULOMB_POSITIVE, COULOMB_NEGATIVE, INV_GAIN, LIMIT of the
        # compiled steps (tsctl.control.kernels).
        # Then from FEEDBACK_INERTIA on, n rows: the inertia of the feedback law when the
        # model keeps some joints' rows of the estimate (NaN: M̂ itself).
        self.kernel_model = np.ascontiguousarray(np.vstack([
            fr.viscous, fr.coulomb_positive, fr.coulomb_negative, self.inv_gain,
            robot.command_limit, np.full((robot.dof, robot.dof), np.nan)]), dtype=float)

    def own_model(self) -> None:
        """Give the estimate its own copy of the Pinocchio model, now and on every new robot.

        Then :meth:`set_parameters` changes :attr:`model` (and :attr:`friction`) only:
        :attr:`robot` stays the estimate as given, and so does any plant built from it.
        """
        self._owned = True
        self.robot = self._robot

    def prepare_parameters(self, theta: np.ndarray, friction: Friction | None = None,
                           armature: np.ndarray | None = None,
                           own_joints: np.ndarray | None = None
                           ) -> tuple[pin.Model, np.ndarray, Friction, np.ndarray]:
        """A model with the parameters θ and ``friction``, not yet in use (for :meth:`adopt`).

        θ holds 10 dynamic parameters per body in Pinocchio's order (m, m·c, inertia
        about the joint frame; ``pin.Inertia.FromDynamicParameters``); ``friction`` and
        ``armature`` (n,) [kg·m²] ``None`` keep the current ones; ``own_joints`` (n,)
        bool: the joints whose rows stay the estimate's own (module doc; ``None``: none).
        Writes a spare copy of the model, never the one in use, so it may run on another
        thread while the loop steps. Call :meth:`own_model` first.
        """
        if not self._owned:
            raise ConfigError("call own_model() before changing the estimate's parameters")
        try:
            model, rows = self._spares.pop()
        except IndexError:  # a second buffer, made once
            model, rows = self.model.copy(), self.kernel_model.copy()
        for i in range(1, model.njoints):
            model.inertias[i] = pin.Inertia.FromDynamicParameters(theta[10 * i - 10:10 * i])
        model.armature = self.model.armature if armature is None else \
            np.asarray(armature, dtype=float)
        friction = self.friction if friction is None else friction
        rows[:] = self.kernel_model
        rows[FEEDBACK_INERTIA:] = np.nan  # M̂ itself, until a step of a mixed model writes it
        rows[VISCOUS] = friction.viscous
        rows[COULOMB_POSITIVE] = friction.coulomb_positive
        rows[COULOMB_NEGATIVE] = friction.coulomb_negative
        own = np.zeros(self.robot.dof, dtype=bool) if own_joints is None else \
            np.asarray(own_joints, dtype=bool).copy()
        if own.any():
            given = self.robot.friction
            rows[VISCOUS, own] = given.viscous[own]
            rows[COULOMB_POSITIVE, own] = given.coulomb_positive[own]
            rows[COULOMB_NEGATIVE, own] = given.coulomb_negative[own]
        return model, rows, friction, own

    def adopt(self, prepared: tuple[pin.Model, np.ndarray, Friction, np.ndarray]) -> None:
        """Use a model of :meth:`prepare_parameters` from the next call on (a swap).

        The model in use until now becomes the spare the next preparation writes.
        """
        model, rows, friction, own = prepared
        self._spares.append((self.model, self.kernel_model))
        self.model, self.kernel_model, self.friction = model, rows, friction
        self.own_joints = own
        self._own_rows_mask = own[:, None]
        self._mixed = bool(own.any())

    def _keep_own(self, out: np.ndarray, given: np.ndarray) -> None:
        """Overwrite the rows of :attr:`own_joints` in ``out`` with ``given``'s, in place.

        ``out`` and ``given`` are a vector or a matrix (its rows) of the same shape, the
        latter computed on the estimate as given (:attr:`robot`).
        """
        np.copyto(out, given, where=self.own_joints if out.ndim == 1 else self._own_rows_mask)

    def set_parameters(self, theta: np.ndarray, friction: Friction | None = None,
                       armature: np.ndarray | None = None) -> None:
        """Set every body's inertia from θ, and the friction and armature, now.

        :meth:`prepare_parameters` and :meth:`adopt` at once; takes effect at the next
        call of every method.
        """
        self.adopt(self.prepare_parameters(theta, friction, armature))

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """:math:`\\hat M(q) a + \\hat C(q,\\dot q)\\dot q + \\hat g(q)` by RNEA [N·m]."""
        pq = self.pin_q(q)
        tau = pin.rnea(self.model, self.data, pq, v, a)
        if self._mixed:
            tau = tau.copy()
            self._keep_own(tau, pin.rnea(self._robot.model, self._own_data, pq, v, a))
        return tau  # type: ignore[no-any-return]

    def dynamics_terms(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Inputs of a step: :math:`\\hat C(q,\\dot q)\\dot q + \\hat g(q)` and :math:`\\hat M(q)`.

        Pinocchio's ``nonLinearEffects`` and ``crba``; both arrays are views of the
        model's data, overwritten by the next call. The rows of :attr:`own_joints` are
        the estimate's own (then :math:`\\hat M` is not symmetric).
        """
        pq = self.pin_q(q) if self._continuous else q
        model, data = self.model, self.data
        nle, M = pin.nonLinearEffects(model, data, pq, v), pin.crba(model, data, pq)
        if self._mixed:  # in place, no new arrays: this is the control step's path
            given, od = self._robot.model, self._own_data
            self.kernel_model[FEEDBACK_INERTIA:] = M  # the identified M̂, symmetric
            self._keep_own(nle, pin.nonLinearEffects(given, od, pq, v))
            self._keep_own(M, pin.crba(given, od, pq))
        return nle, M

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """:math:`\\hat M(q)` by CRBA [kg·m²], symmetric unless :attr:`own_joints` has rows."""
        pq = self.pin_q(q)
        M = pin.crba(self.model, self.data, pq)
        if self._mixed:
            M = M.copy()
            self._keep_own(M, pin.crba(self._robot.model, self._own_data, pq))
        return M  # type: ignore[no-any-return]

    def friction_torque(self, v: np.ndarray) -> np.ndarray:
        """:math:`\\hat F_v \\dot q + \\hat f_c(\\dot q)` (32)-(33) [N·m]."""
        tau = self.friction.torque(v)
        if self._mixed:
            self._keep_own(tau, self._robot.friction.torque(v))
        return tau  # type: ignore[no-any-return]

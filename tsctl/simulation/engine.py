"""The plant engine: the one interface :func:`tsctl.simulate` steps the true plant through.

A plant engine holds the state :math:`q, \\dot q` of the true plant and advances it by
one control period :math:`\\Delta t = 1/\\text{rate}` with the command held (zero-order
hold), in ``substeps`` integration steps:

- :meth:`PlantEngine.reset` sets :math:`q, \\dot q` and the time;
- :meth:`PlantEngine.step_into` applies :math:`\\tau = K\\,\\mathrm{sat}(u)` for one
  period and writes the next state and the applied command :math:`\\mathrm{sat}(u)`
  into the arrays given (:meth:`PlantEngine.step` returns new ones);
- :attr:`PlantEngine.q`, :attr:`PlantEngine.v`, :attr:`PlantEngine.u_applied` are the
  state and the command of the last step.

Two engines ship: :class:`tsctl.simulation.Simulator` (Pinocchio's ABA,
``engine = "pinocchio"``) and :class:`tsctl.simulation.mujoco_engine.MujocoPlant`
(MuJoCo's ``mj_step``, ``engine = "mujoco"``, the extra ``tsctl[mujoco]``). The
controller side never sees which one runs.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..exceptions import ConfigError, SimulationDiverged
from ..robot import Robot

DEFAULT_VELOCITY_BOUND = 50.0  # [rad/s] floor of the divergence bound


class PlantEngine(ABC):
    """The true plant, stepped one control period at a time (module docstring).

    Attributes
    ----------
    engine:
        The engine's name: ``"pinocchio"`` or ``"mujoco"``.
    robot:
        The plant as tsctl describes it (joints, :math:`K`, :math:`u^{max}`, velocity
        and position limits): what the measurement chain and the results read.
    dt:
        Control period [s]; :meth:`step_into` advances the time by it.
    substeps:
        Integration steps per control period.
    velocity_bound:
        A joint speed beyond this [rad/s or m/s] stops the run with
        :class:`~tsctl.SimulationDiverged`.
    """

    engine = ""
    order = 1  # order of the integrator in the step h
    robot: Robot
    dt: float
    h: float
    substeps: int
    t: float
    q: np.ndarray
    v: np.ndarray
    u_applied: np.ndarray
    velocity_bound: np.ndarray

    def _setup(self, robot: Robot, rate: float, substeps: int,
               velocity_bound: float | np.ndarray | None) -> np.ndarray:
        """Check and set the common attributes; return the velocity bound per joint."""
        if not (math.isfinite(rate) and rate > 0):
            raise ConfigError(f"rate must be a finite number > 0 Hz, got {rate}")
        if not (isinstance(substeps, int) and substeps >= 1):
            raise ConfigError(f"substeps must be an integer >= 1, got {substeps!r}")
        self.robot = robot
        self.dt = 1.0 / rate
        self.substeps = substeps
        self.h = self.dt / substeps
        if velocity_bound is None:  # 10x the URDF velocity limit, at least 50
            limit = robot.velocity_limit
            limit = np.where(np.isfinite(limit) & (limit > 0), 10.0 * limit, 0.0)
            velocity_bound = np.maximum(limit, DEFAULT_VELOCITY_BOUND)
        return np.array(np.broadcast_to(np.asarray(velocity_bound, dtype=float),
                                        (robot.dof,)))

    @property
    def rate(self) -> float:
        """Control rate [Hz]."""
        return 1.0 / self.dt

    @property
    def command_limit(self) -> np.ndarray:
        """:math:`u^{max}` the plant applies [command unit]: a command beyond it saturates.

        The robot's, or lower where the engine's own model limits the torque more
        (:class:`~tsctl.simulation.mujoco_engine.MujocoPlant`).
        """
        return self.robot.command_limit

    @abstractmethod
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

    @abstractmethod
    def step_into(self, u: np.ndarray, q_next: np.ndarray, v_next: np.ndarray,
                  u_applied: np.ndarray) -> None:
        """Apply ``u`` for one period (ZOH); write the new ``q, v`` and the applied command.

        Afterwards :attr:`q`, :attr:`v` and :attr:`u_applied` are the arrays given.

        Parameters
        ----------
        u:
            The command (n,) [command unit], held over the period.
        q_next, v_next, u_applied:
            (n,) float arrays, other than the current state's (:func:`tsctl.simulate`
            passes the rows of its record): the new ``q``, ``v`` and :math:`\\mathrm{sat}(u)`.
        """

    def step(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Apply command ``u`` for one control period (ZOH); return the new ``q, v``.

        The applied command :math:`\\mathrm{sat}(u)` is available as
        :attr:`u_applied` afterwards. Each call returns new arrays.

        Parameters
        ----------
        u:
            The command (n,) [command unit]; a scalar applies to every joint.
        """
        n = self.robot.dof
        q_next, v_next = np.empty(n), np.empty(n)
        self.step_into(u, q_next, v_next, np.empty(n))
        return q_next, v_next

    def describe(self) -> dict[str, Any]:
        """What the results record of this plant: the engine and the model file."""
        urdf = self.robot.urdf_path
        return {"engine": self.engine, "model": None if urdf is None else str(urdf)}

    def _initial_state(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
        """``q, v`` as float arrays of one entry per joint, checked finite."""
        q = np.array(q, dtype=float).reshape(-1)
        v = np.array(v, dtype=float).reshape(-1)
        n = self.robot.dof
        if q.size != n or v.size != n:
            raise ConfigError(f"initial state needs {n} positions and velocities, got "
                              f"{q.size} and {v.size}")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise ConfigError("initial state must be finite")
        return q, v

    def _as_command(self, u: object) -> np.ndarray:
        """``u`` as a float array of one command per joint; a scalar applies to every joint."""
        n = self.robot.dof
        try:
            array = np.asarray(u, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(f"the command must be {n} numbers, got {u!r}") from None
        if array.ndim == 0:
            return np.full(n, float(array))
        if array.shape != (n,):
            raise ConfigError(f"the command must have one entry per joint ({n}), got shape "
                              f"{array.shape}")
        return array

    def _check_state(self, q: np.ndarray, v: np.ndarray, t: float) -> None:
        """Raise :class:`~tsctl.SimulationDiverged` if the state at ``t`` is not finite or fast."""
        if not (np.all(np.isfinite(v)) and np.all(np.isfinite(q))):
            raise SimulationDiverged(t, "the plant state is NaN or inf")
        bound = self.velocity_bound
        if np.any(np.abs(v) > bound):
            i = int(np.argmax(np.abs(v) / bound))
            raise SimulationDiverged(
                t, f"joint '{self.robot.joint_names[i]}' speed {abs(v[i]):.3g} exceeds "
                f"the bound {bound[i]:.3g}")

"""The MuJoCo plant engine: a compiled MuJoCo model stepped one control period at a time.

:class:`MujocoPlant` holds the torque :math:`\\tau = K\\,\\mathrm{sat}(u)` for one control
period in MuJoCo's ``qfrc_applied`` (which persists until overwritten: the zero-order
hold) and calls ``mj_step`` ``substeps`` times with ``opt.timestep`` = period /
substeps. The controlled joints are found by name; joint ``i`` of the robot is MuJoCo's
``qpos[jnt_qposadr]``, ``qvel[jnt_dofadr]``. Every model gets the flags:

- ``mjDSBL_CONTACT``: tsctl's plant is the free arm (no self-collision, no floor);
- ``mjDSBL_LIMIT``: no joint-limit constraint, as in tsctl's Pinocchio plant (a run that
  leaves the limits is reported by :class:`~tsctl.exceptions.PositionLimitWarning`);
- ``mjDSBL_AUTORESET``: a diverging state stays NaN (MuJoCo would reset it silently),
  so that :class:`~tsctl.SimulationDiverged` reports it.

Builders: :func:`tsctl.simulation.mujoco_engine.urdf_plant` (tsctl's plant, its URDF
compiled by MuJoCo) and :func:`tsctl.simulation.mujoco_engine.mjcf_plant` (an MJCF).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ...exceptions import SimulationDiverged
from ...robot import Robot
from ..engine import PlantEngine
from .kernels import BOUND, GAIN, HIGH, LIMIT, LOW, OFFSET, ROWS, STEP_OK, drive, read_state

INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}
"""MuJoCo's integrators by name (``opt.integrator``)."""

FLAGS = (mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_LIMIT
         | mujoco.mjtDisableBit.mjDSBL_AUTORESET)
"""The flags every plant model gets (module docstring)."""


def integrator_name(model: mujoco.MjModel) -> str:
    """The name of the model's integrator."""
    return next(k for k, v in INTEGRATORS.items() if int(v) == int(model.opt.integrator))


class MujocoPlant(PlantEngine):
    """The ``"mujoco"`` :class:`~tsctl.simulation.engine.PlantEngine` (module docstring).

    Parameters
    ----------
    model:
        The compiled model, every joint but the controlled ones welded or free.
    robot:
        The plant as tsctl describes it: joints (in the order of :math:`q`),
        :math:`K`, :math:`u^{max}`, velocity and position limits.
    joints:
        The model's joint of each of the robot's joints, in the robot's order.
    rate:
        Control rate [Hz].
    substeps:
        ``mj_step`` calls per control period.
    low, high:
        The model's own torque bounds per joint [N·m or N] (default none), applied
        after :math:`K\\,\\mathrm{sat}(u)`.
    offset:
        A constant torque per joint added to the command [N·m or N] (default 0).
    velocity_bound:
        A joint speed beyond this [rad/s or m/s] stops the run
        (:class:`~tsctl.SimulationDiverged`); default as the Pinocchio plant's.
    info:
        What :meth:`describe` reports besides the engine, the model file and the limits.
    """

    engine = "mujoco"

    def __init__(self, model: mujoco.MjModel, robot: Robot, joints: Sequence[str], *,
                 rate: float = 1000.0, substeps: int = 1, low: np.ndarray | None = None,
                 high: np.ndarray | None = None, offset: np.ndarray | None = None,
                 velocity_bound: float | np.ndarray | None = None,
                 info: Mapping[str, Any] | None = None) -> None:
        bound = self._setup(robot, rate, substeps, velocity_bound)
        self.model, self.data = model, mujoco.MjData(model)
        self.joints = tuple(joints)
        ids = np.array([model.joint(name).id for name in self.joints], dtype=np.int64)
        self._qadr = np.ascontiguousarray(model.jnt_qposadr[ids], dtype=np.int64)
        self._vadr = np.ascontiguousarray(model.jnt_dofadr[ids], dtype=np.int64)
        model.opt.timestep = self.h
        model.opt.disableflags |= FLAGS
        n = robot.dof
        self._constants = np.zeros((ROWS, n))
        c = self._constants
        c[LIMIT], c[GAIN], c[BOUND] = robot.command_limit, robot.command_gain, bound
        c[LOW] = -np.inf if low is None else low
        c[HIGH] = np.inf if high is None else high
        if offset is not None:
            c[OFFSET] = offset
        self.velocity_bound = c[BOUND]  # a view: edits reach the kernels
        self._arrays = (self.data.qpos, self.data.qvel, self.data.qfrc_applied)  # views
        self._shape = (n,)
        self._mj_step = (mujoco.mj_step, self.model, self.data)
        self._substeps = range(self.substeps)
        self.info = dict(info or {})
        self.u_applied = np.zeros(n)
        self.reset(robot.q_initial, np.zeros(n))

    @property
    def torque_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The model's own torque bounds per joint [N·m or N] (``-inf``, ``inf``: none)."""
        return self._constants[LOW].copy(), self._constants[HIGH].copy()

    @property
    def command_limit(self) -> np.ndarray:
        """:math:`u^{max}`, lowered where the model's torque bounds are below :math:`K u^{max}`."""
        low, high = self.torque_bounds
        model_limit = np.minimum(-low, high) / self.robot.command_gain
        return np.minimum(self.robot.command_limit, model_limit)

    def reset(self, q: Sequence[float] | np.ndarray, v: Sequence[float] | np.ndarray,
              t: float = 0.0) -> None:
        """Set the state: joint values ``q``, velocities ``v``, time ``t`` [s].

        The model's data is reset first (``mj_resetData``): no force is held over.
        """
        q, v = self._initial_state(q, v)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self._qadr], d.qvel[self._vadr] = q, v
        d.time = float(t)
        mujoco.mj_forward(m, d)
        self.q, self.v, self.t = q, v, float(t)

    def step_into(self, u: np.ndarray, q_next: np.ndarray, v_next: np.ndarray,
                  u_applied: np.ndarray) -> None:
        """Apply ``u`` for one period: ``substeps`` ``mj_step`` calls with the torque held.

        See :meth:`tsctl.simulation.engine.PlantEngine.step_into`.
        """
        if not (type(u) is np.ndarray and u.shape == self._shape):
            u = self._as_command(u)
        qpos, qvel, qfrc = self._arrays
        if drive(u, self._constants, self._vadr, qfrc, u_applied) != STEP_OK:
            raise SimulationDiverged(self.t + self.dt, "the command is NaN")
        step, model, data = self._mj_step
        for _ in self._substeps:  # mj_step's own nstep argument costs more than the loop
            step(model, data)
        state = read_state(qpos, qvel, self._qadr, self._vadr, self._constants, q_next, v_next)
        self.t += self.dt
        self.u_applied = u_applied
        if state != STEP_OK:
            self._check_state(q_next, v_next, self.t)
        self.q, self.v = q_next, v_next

    def describe(self) -> dict[str, Any]:
        """The engine, the model file, the integrator, the joints and the model's limits."""
        low, high = self.torque_bounds
        limits = {name: [_finite(lo), _finite(hi)] for name, lo, hi in
                  zip(self.robot.joint_names, low, high, strict=True)
                  if np.isfinite(lo) or np.isfinite(hi)}
        vadr = self._vadr
        m = self.model
        return {"engine": self.engine, **self.info,
                "integrator": integrator_name(m), "gravity": [float(g) for g in m.opt.gravity],
                "joints": dict(zip(self.robot.joint_names, self.joints, strict=True)),
                "torque_limits": limits,
                "armature": [float(x) for x in m.dof_armature[vadr]],
                "damping": [float(x) for x in m.dof_damping[vadr]],
                "frictionloss": [float(x) for x in m.dof_frictionloss[vadr]]}


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def model_file(path: object) -> str:
    """The model file as results name it: its absolute path."""
    return str(Path(str(path)).expanduser().absolute())

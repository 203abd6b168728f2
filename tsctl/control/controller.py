"""The controller interface: one :meth:`Controller.step` per control period."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from ..exceptions import ConfigError
from ..reference import Reference, check_gravity_margin
from ..robot import Robot
from .model import EstimatedModel


class Diagnostics:
    """What a controller computed at its last step (overwritten every step).

    Attributes mirror the recorded signals of :class:`tsctl.Result`: ``q_ref``,
    ``v_ref`` (arrays), ``sigma``, ``sigma_dot``, ``c``, ``c_dot``, ``c_ddot``,
    ``c_ddot_min``, ``c_ddot_max``, ``r`` (floats) and ``crossed`` (bool), each the
    value used to compute the last command.
    """

    __slots__ = ("q_ref", "v_ref", "sigma", "sigma_dot", "c", "c_dot", "c_ddot",
                 "c_ddot_min", "c_ddot_max", "r", "crossed")

    def __init__(self, n: int) -> None:
        self.q_ref = np.zeros(n)
        self.v_ref = np.zeros(n)
        self.sigma = self.sigma_dot = self.c_ddot = self.c_dot = 0.0
        self.c = self.r = 1.0
        self.c_ddot_min, self.c_ddot_max = -np.inf, np.inf
        self.crossed = False


class Controller(ABC):
    """A tracking controller sampled at a fixed period.

    Parameters
    ----------
    robot:
        The estimated model (see :mod:`tsctl.model_error` for the plant's).
    reference:
        Path and timing law to follow.
    rate:
        Control rate [Hz]; the period :math:`\\Delta t = 1/\\text{rate}` is fixed.
    """

    name: str = "controller"

    def __init__(self, robot: Robot, reference: Reference, rate: float = 1000.0) -> None:
        if not (np.isfinite(rate) and rate > 0):
            raise ConfigError(f"control rate must be a finite number > 0 Hz, got {rate}")
        reference.check_robot(robot)
        check_gravity_margin(robot, reference)  # (3): warns, naming joint and s
        self.estimate = EstimatedModel(robot)
        self.reference = reference
        self.rate = float(rate)
        self.dt = 1.0 / self.rate
        self.reset()

    def reset(self) -> None:
        """Return the controller's state to :math:`c = 1, \\dot c = 0, r = 1` (22)-(25)."""
        self.c, self.c_dot, self.r = 1.0, 0.0, 1.0
        self.diagnostics = Diagnostics(self.estimate.robot.dof)

    @property
    def finished(self) -> bool:
        """Whether the reference has reached the end :math:`s_f` of a finite path."""
        return self.diagnostics.sigma >= self.reference.s_end

    @abstractmethod
    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Command :math:`u` [command unit] for time ``t`` [s] and measured ``q``, ``v``."""

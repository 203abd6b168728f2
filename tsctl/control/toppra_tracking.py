r"""The offline baseline: a TOPP-RA time-optimal timing, tracked by computed torque (9)-(10).

A user who does not scale online plans the fastest torque-feasible timing law
:math:`s^*(t)` of the path with the *estimated* model, keeping a margin below the
limits, then tracks :math:`q_d(s^*(t))` with the classical controller. Nothing reacts
at run time: if the plant differs from the model, the actuator saturates.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ConfigError
from ..planning import Plan, plan_toppra
from ..reference import Reference
from ..robot import Robot
from ..robot.limits import resolve_velocity_limit
from .computed_torque import ComputedTorque
from .gains import TrackingGains


class ToppraTracking(ComputedTorque):
    r"""Computed torque (9)-(10) on :math:`q_d(s^*(t))`, :math:`s^*` planned by TOPP-RA.

    On construction the path of ``reference`` is re-timed by
    :func:`tsctl.planning.plan_toppra` with the estimated model and the limits
    :math:`\mu K u^{max}` (:math:`\mu` = ``margin``); the given timing law only
    supplies :math:`s_0` (and :math:`s_f` of a finite path). The planned motion starts
    and ends at rest; on a periodic path it starts at rest and then repeats the
    time-optimal period forever. From then on the controller is
    :class:`~tsctl.control.ComputedTorque` on the planned reference.

    Parameters
    ----------
    robot:
        The estimated model, used both to plan and to compute the torque.
    reference:
        The task: path :math:`q_d(s)`, start :math:`s_0` and (finite path) end
        :math:`s_f` of its timing law.
    gains:
        :math:`K_p, K_v` of (10); default the paper's (41)-(42).
    rate:
        Control rate [Hz].
    margin:
        :math:`\mu \in (0, 1]`, fraction of the limits the plan may use.
    segments, cycles:
        Planner grid and periodic window, see :func:`tsctl.planning.plan_toppra`.
    velocity_limit:
        Joint speed limits the plan keeps (``True``: the robot's; default ``None``:
        torque limits only), see :func:`tsctl.planning.plan_toppra`.

    Attributes
    ----------
    plan:
        The :class:`tsctl.planning.Plan`, with its grid and velocity profile.
    planning_time:
        Wall-clock time [s] the planning took (not part of any control step).
    task:
        The reference as given (``reference`` is the planned one).
    """

    name = "toppra"

    def __init__(self, robot: Robot, reference: Reference, gains: TrackingGains | None = None,
                 rate: float = 1000.0, margin: float = 0.9, segments: int = 200,
                 cycles: int = 4, velocity_limit: bool | float | np.ndarray | None = None
                 ) -> None:
        reference.check_robot(robot)
        path = reference.path
        s_end = None if path.periodic else reference.s_end
        if s_end is not None and not s_end > reference.timing.s_start:
            raise ConfigError("the task does not advance: s_f <= s_0")
        self.velocity_limit = resolve_velocity_limit(robot, velocity_limit)
        self.plan: Plan = plan_toppra(robot, path, reference.timing.s_start, s_end,
                                      margin=margin, segments=segments, cycles=cycles,
                                      velocity_limit=self.velocity_limit)
        self.planning_time = self.plan.planning_time
        self.margin = float(margin)
        self.task = reference
        super().__init__(robot, Reference(path, self.plan.timing), gains, rate)

"""What a run on a robot records, and the :class:`~tsctl.Result` and statistics made of it.

:class:`Record` preallocates one row per period for every signal, so that the loop
allocates nothing; :func:`build_result` turns the rows recorded into a
:class:`~tsctl.Result` like the one :func:`tsctl.simulate` returns, and
:func:`loop_statistics` summarises the loop's timing (``info["loop"]``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._version import __version__
from ..control import Controller
from ..planning.viable import time_optimum
from ..result import Result
from ..robot.units import joint_kinds

VECTORS = ("q", "v", "q_ref", "v_ref", "u", "u_applied", "tau_sent", "gravity", "tau_measured")
HARDWARE = ("time", "period", "compute", "missed", "tau_sent", "gravity", "tau_measured")
"""The signals kept in :attr:`tsctl.Result.hardware`."""


class Record:
    """The rows of a run on a robot: ``rows`` periods of ``n`` joints and ``scalars``.

    Attributes: the (rows, n) arrays of :data:`VECTORS`, ``saturated`` and
    ``rate_limited`` (bool), ``scalars`` (the controller's diagnostics), and per period
    ``time`` [s, robot clock], ``period`` and ``compute`` [s, wall clock], ``missed``;
    ``steps`` is the number of rows written.
    """

    def __init__(self, n: int, rows: int, scalars: int) -> None:
        self.rows, self.steps = rows, 0
        for name in VECTORS:
            setattr(self, name, np.zeros((rows, n)))
        self.saturated = np.zeros((rows, n), dtype=bool)
        self.rate_limited = np.zeros((rows, n), dtype=bool)
        self.scalars = np.zeros((rows, scalars))
        self.time, self.period, self.compute = (np.zeros(rows) for _ in range(3))
        self.missed = np.zeros(rows, dtype=np.int64)

    q: np.ndarray
    v: np.ndarray
    q_ref: np.ndarray
    v_ref: np.ndarray
    u: np.ndarray
    u_applied: np.ndarray
    tau_sent: np.ndarray
    gravity: np.ndarray
    tau_measured: np.ndarray


def loop_statistics(period: np.ndarray, compute: np.ndarray, missed: np.ndarray,
                    rate: float) -> dict[str, Any]:
    """The loop's timing: period and compute time (median, p99, max [ms]), missed periods.

    ``period``: wall time between consecutive states (the first is left out);
    ``compute``: from a state to its command sent (the last step is left out: its command
    ends the motion and waits for the robot's answer); ``missed``: periods the robot
    reported lost before each state. ``late_steps``: steps whose compute time exceeded one
    period (the deadline).
    """
    def stats(x: np.ndarray) -> dict[str, float | None]:
        if x.size == 0:
            return {"median": None, "p99": None, "max": None}
        ms = 1e3 * x
        return {"median": float(np.median(ms)), "p99": float(np.percentile(ms, 99)),
                "max": float(ms.max())}

    steps = int(period.size)
    compute = compute[:-1]
    compute = compute[compute > 0]  # 0: a step whose command was not computed (a stop)
    return {"steps": steps, "period_ms": stats(period[1:]), "compute_ms": stats(compute),
            "missed_periods": int(missed.sum()), "largest_gap_periods": int(missed.max(initial=0)),
            "late_steps": int((compute > 1.0 / rate).sum())}


def build_result(controller: Controller, record: Record, m: int, finished: bool,
                 info: dict[str, Any], optimum: bool = True) -> Result:
    """The :class:`~tsctl.Result` of the first ``m`` rows of ``record``.

    ``u_applied`` is the command the arm applied, read back one period late
    (``tau_J_d``) with the gravity added; the last step's, never echoed, is the one sent.
    ``optimum``: store the path's time-optimal traversal (``optimum_ratio``); a failure
    to compute it leaves it unknown (NaN) and says why in ``info["optimum_error"]``: the
    recorded steps are never lost to it.
    """
    robot, reference, r = controller.estimate.robot, controller.reference, record
    m = max(m, 1)
    r.u_applied[m - 1] = (r.tau_sent[m - 1] + r.gravity[m - 1]) / robot.command_gain
    names = controller.diagnostics.SCALARS
    arrays: dict[str, Any] = {name: getattr(r, name)[:m].copy() for name in
                              ("q", "v", "q_ref", "v_ref", "u", "u_applied")}
    arrays.update({name: r.scalars[:m, i].copy() for i, name in enumerate(names)
                   if name != "crossed"})
    speed = best = math.nan
    if optimum:
        try:
            speed, best = time_optimum(robot, reference.path, reference.timing.s_start,
                                       reference.s_end, velocity_limit=controller.velocity_limit)
        except Exception as error:  # the record is kept whatever the planner does
            info = {**info, "optimum_error": f"{type(error).__name__}: {error}"}
    loop = loop_statistics(r.period[:m], r.compute[:m], r.missed[:m], controller.rate)
    lower, upper = robot.position_limits
    meta = {"tsctl": __version__, "substeps": 1, "plant": "robot", "robot_spec": robot.spec,
            "tool_frame": robot.tool_frame, "joint_kinds": list(joint_kinds(robot.model)),
            "hardware": True, "loop": loop, **info}
    return Result(
        t=np.arange(m) * controller.dt, saturated=r.saturated[:m].copy(),
        crossed=r.scalars[:m, names.index("crossed")] != 0.0, **arrays,
        rate_limited=r.rate_limited[:m].copy(),
        hardware={name: getattr(r, name)[:m].copy() for name in HARDWARE},
        controller=controller.name, robot=robot.name, joint_names=robot.joint_names,
        command_limit=tuple(float(x) for x in robot.command_limit),
        command_unit=robot.command_unit,
        velocity_limit=tuple(float(x) for x in robot.velocity_limit),
        position_limits=(tuple(float(x) for x in lower), tuple(float(x) for x in upper)),
        rate=controller.rate, s_start=reference.timing.s_start, s_end=reference.s_end,
        s_nominal_final=reference.timing.evaluate((m - 1) * controller.dt)[0],
        nominal_time=reference.nominal_duration, finished=finished,
        optimum_mean_speed=speed, optimum_time=best, info=meta,
        adaptation={} if controller.adaptation is None else controller.adaptation.record(),
    )

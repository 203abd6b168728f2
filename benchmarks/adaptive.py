"""The adaptive look-ahead step (``--adapt``) on the Panda, call by call."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from tsctl import simulate
from tsctl.control import LookaheadController, TrackingGains
from tsctl.model_error import ModelError, make_plant
from tsctl.paths import Circle
from tsctl.reference import Reference
from tsctl.robot import load_robot
from tsctl.timing import PaperTiming

from .cases import QUICK, Settings
from .steps import controller_floor
from .timing import machine, time_each_call


def adaptive_report(settings: Settings) -> dict[str, Any]:
    """The adaptive look-ahead step on the Panda (``--adapt``), call by call.

    The states, and the commands the actuator applied, of a closed-loop run of
    ``lookahead --adapt`` on a torque-limited circle with an unknown 3 kg payload are
    replayed: each call is ``step_into(t, q, v, ...)`` then ``read_back(t, q, v, u_applied)``, so
    the identifier's sample (every 5th call) and its model update with the viable-set
    refresh (every 50th) fall on the calls they fell on in the run. Reported: median,
    p99 and max of the calls, their mean (the cost amortised), the floor (RNEA + CRBA at
    the same states) and the update alone.
    """
    from tsctl.identification import AdaptationOptions

    robot = load_robot("panda")
    plant = make_plant(robot, ModelError(payload_mass=3.0))
    reference = Reference(Circle(center=robot.q_initial, radius=0.4, speed=12.0,
                                 joints=(0, 2)), PaperTiming())
    gains = TrackingGains(kp=400.0, kv=40.0)

    def make() -> LookaheadController:
        controller = LookaheadController(robot, reference, gains=gains)
        controller.adapt(AdaptationOptions())
        return controller

    steps = 2000 if settings is QUICK else 5000
    result = simulate(make(), plant, duration=steps / 1000.0)
    ts, qs, vs, ua = list(result.t), list(result.q), list(result.v), list(result.u_applied)
    controller, pqs = make(), [robot.pin_q(q) for q in qs]
    u, q_ref, v_ref = np.empty((3, robot.dof))

    def step(k: int) -> None:
        j = k % steps
        if j == 0:
            controller.reset()
        controller.step_into(ts[j], qs[j], vs[j], u, q_ref, v_ref)
        controller.read_back(ts[j], qs[j], vs[j], ua[j])

    def update(k: int) -> None:
        controller.adaptation.update(ts[-1])

    calls = time_each_call(step, steps - 1)
    out: dict[str, Any] = {"machine": machine(), "steps": steps, "step": calls,
                           "floor": time_each_call(controller_floor(robot, pqs, vs), steps - 1),
                           "update": time_each_call(update, 50)}
    clock = time.perf_counter_ns
    controller.reset()
    start = clock()
    for k in range(steps):
        step(k)
    out["mean_ns"] = (clock() - start) / steps
    out["floor_ratio"] = calls["median_ns"] / out["floor"]["median_ns"]
    return out

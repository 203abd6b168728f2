"""The time-scaling state c stays bounded: the reference never runs backwards (issue 16, 5).

Before :func:`tsctl.control.scaling_bounds.forward_floor`, a torque bound active while
the reference ran backwards (σ̇ < 0) made σ̈ ≈ −(q_d''/q_d')σ̇², which blows up in finite
time: on ``tests/data/weak_shoulder.urdf`` c reached −1e32 at 0.94 s and the run ended in
"simulation diverged ... the plant state is NaN".
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import tsctl
from tsctl.control.scaling_bounds import forward_floor
from tsctl.paths import Circle
from tsctl.timing import PaperTiming

WEAK = Path(__file__).parent / "data" / "weak_shoulder.urdf"


@pytest.fixture(scope="module")
def weak_run() -> tsctl.Result:
    """1.2 s of the weak-shoulder arm on a circle its shoulder cannot hold against gravity."""
    robot = tsctl.load_robot(WEAK, torque_limits={"shoulder": 1.0, "elbow": 5.0})
    reference = tsctl.Reference(Circle(center=(1.5, 1.0), radius=0.5, speed=2.0),
                                PaperTiming())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tsctl.exceptions.AssumptionWarning)
        controller = tsctl.TimeScalingController(robot, reference)
    return tsctl.simulate(controller, robot, duration=1.2)


def test_c_stays_bounded_where_gravity_exceeds_the_limit(weak_run: tsctl.Result) -> None:
    """The run ends; c stays in (0, 1]; the path speed never turns negative."""
    assert weak_run.t[-1] == pytest.approx(1.199)
    assert np.all(np.isfinite(weak_run.c)) and weak_run.c.min() > 0.0
    assert weak_run.c.max() <= 1.0 + 1e-9
    assert weak_run.sigma_dot.min() > -1e-9
    assert weak_run.metrics().backward_fraction == 0.0  # rounding (1e-16) is not counted
    assert weak_run.crossed.any()  # the floor held where the bounds asked for reversal


@pytest.mark.parametrize("s, s_dot, s_ddot, c, c_dot", [
    (1.0, 0.0, 2.0, 1.0, -3.0), (2.5, 1.2, -0.4, 0.7, -40.0), (1.0, 0.3, 0.0, 0.2, 0.5)])
def test_forward_floor_stops_the_path_in_one_step(s: float, s_dot: float, s_ddot: float,
                                                  c: float, c_dot: float) -> None:
    """At c̈ = floor, σ̇ of the next step is 0 for a timing law quadratic over the step."""
    dt = 1e-3
    floor = forward_floor(s, s_dot, s_ddot, c, c_dot, dt)
    c_next = c + dt * c_dot + 0.5 * dt * dt * floor  # (22)
    c_dot_next = c_dot + dt * floor  # (23)
    s_next, s_dot_next = s + dt * s_dot + 0.5 * dt * dt * s_ddot, s_dot + dt * s_ddot
    assert c_dot_next * s_next + c_next * s_dot_next == pytest.approx(0.0, abs=1e-12)

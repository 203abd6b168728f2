"""Finite tasks end: sigma reaches s_f and the arm comes to rest, even after saturation."""

import numpy as np
from scenarios import robot

import tsctl
from tsctl.paths import PointToPoint, Spline
from tsctl.timing import RestToRest


def saturating_task():
    r = robot("citedi_2dof")
    ref = tsctl.Reference(PointToPoint([1.0, 0.0], [-1.0, 1.5]), RestToRest(1.0, 2.0, 0.5))
    plant = tsctl.make_plant(r, tsctl.ModelError(mass_scale=1.2))
    return r, ref, plant


def test_saturating_point_to_point_completes():
    """A point-to-point move that needs more than the limits ends at the goal, at rest."""
    r, ref, plant = saturating_task()
    classical = tsctl.simulate(tsctl.ComputedTorque(r, ref), plant)
    assert classical.saturated.any(), "the task must need more torque than available"
    res = tsctl.simulate(tsctl.TimeScalingController(r, ref), plant)
    m = res.metrics()
    assert res.finished and m.finished
    assert res.c.min() < 0.95  # it slowed down
    assert res.sigma[-1] == ref.s_end
    assert np.abs(res.v[-1]).max() < 1e-2
    assert np.linalg.norm(res.q[-1] - [-1.0, 1.5]) < 0.05  # static friction leaves mm-level
    assert m.time_ratio > 1.0  # slower than nominal, as the limits demand


def test_time_scaling_stays_admissible_on_the_finite_task():
    """On the saturating point-to-point task, u stays admissible wherever bounds hold."""
    r, ref, plant = saturating_task()
    res = tsctl.simulate(tsctl.TimeScalingController(r, ref), plant)
    ok = ~res.crossed
    assert np.all(np.abs(res.u[ok]) <= r.command_limit * (1 + 1e-9))


def test_spline_task_on_ur5_completes():
    """A spline through waypoints on UR5 under gravity ends at its last waypoint."""
    r = robot("ur5")
    q0 = r.q_initial
    pts = np.array([q0, q0 + [0.3, -0.2, 0.3, 0, 0, 0], q0 + [0.6, 0.1, 0.2, 0.2, 0, 0]])
    ref = tsctl.Reference(Spline(pts, 1.0, 2.0), RestToRest(1.0, 2.0, 2.0))
    res = tsctl.simulate(tsctl.TimeScalingController(r, ref))
    assert res.finished
    assert np.abs(res.q[-1] - pts[-1]).max() < 5e-3


def test_reference_never_runs_ahead_of_a_finite_timing_law():
    """While a finite timing law runs, c <= 1, so the reference cannot reach s_f early.

    Where braking needs more torque than the limits give, it saturates instead of
    arriving still moving.
    """
    r = robot("citedi_2dof")
    points = [[1.0, 0.0], [0.2, 1.0], [-0.8, 0.4], [-0.6, -0.8]]
    ref = tsctl.Reference(Spline(points, 1.0, 2.0), RestToRest(1.0, 2.0, 1.2))
    plant = tsctl.make_plant(r, tsctl.ModelError(mass_scale=1.2))
    res = tsctl.simulate(tsctl.TimeScalingController(r, ref), plant)
    timed = res.t < 1.2
    assert res.c[timed].max() <= 1.0 + 1e-12
    assert res.metrics().finish_time >= 1.2 - 1e-9
    assert res.finished

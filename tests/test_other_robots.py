"""The same controllers, unchanged, on 6- and 7-DOF arms under gravity."""

from pathlib import Path

import numpy as np
import pytest
from scenarios import circle_for, robot

import tsctl
from tsctl.exceptions import SimulationDiverged

CASES = {"panda": (1, 3), "ur5": (1, 2)}


@pytest.mark.parametrize("name", sorted(CASES))
def test_exact_model_tracks_a_circle_under_gravity(name):
    """With the exact model, a circle in two joints is tracked to 1e-2 rad, no saturation.

    No command reaches the torque limits. Panda's torque-rate limit clips the classical
    command where the paper's timing law (39) steps its s̈ at t = 1 s (a torque step the
    rate limit spreads over a few periods); time-scaling keeps it by its bound on c̈.
    """
    r = robot(name)
    for cls in (tsctl.ComputedTorque, tsctl.TimeScalingController):
        res = tsctl.simulate(cls(r, circle_for(r, CASES[name])), duration=4.0)
        assert res.error_norm.max() < 1e-2, (name, cls.name, res.error_norm.max())
        assert not (np.abs(res.u) > np.array(res.command_limit) * (1 + 1e-9)).any()
        clipped = res.t[res.saturated.any(axis=1)]
        assert clipped.size == 0 or (cls is tsctl.ComputedTorque and np.all(
            np.abs(clipped - 1.0) <= 0.01)), (name, cls.name, clipped)


@pytest.mark.parametrize("name", sorted(CASES))
def test_time_scaling_slows_down_under_tight_limits(name):
    """Under tight limits c drops below 1 and time-scaling beats the classical controller.

    The loaded joints' limits are cut to 60 % of their nominal peak (kept above the
    start's gravity load and 30 % of the URDF limit). The classical controller saturates;
    on Panda it loses the wrist and diverges.
    """
    r = robot(name)
    ref = circle_for(r, CASES[name], radius=0.4, speed=6.0)
    nominal = tsctl.simulate(tsctl.ComputedTorque(r, ref), duration=4.0)
    peak = np.abs(nominal.u).max(axis=0)
    floor = np.maximum(1.2 * np.abs(nominal.u[0]), 0.3 * r.command_limit)
    tight = r.replace(command_limit=np.minimum(r.command_limit, np.maximum(0.6 * peak, floor)))
    ts = tsctl.simulate(tsctl.TimeScalingController(tight, ref), duration=4.0).metrics(last=2.0)
    assert ts.c_final < 0.95
    try:
        ct = tsctl.simulate(tsctl.ComputedTorque(tight, ref), duration=4.0).metrics(last=2.0)
    except SimulationDiverged:
        return
    assert max(ct.saturation_fraction) > 0.05
    assert ts.rms_error < ct.rms_error, (ts.rms_error, ct.rms_error)


def test_robot_from_urdf_file_path():
    """A robot given as a URDF file path runs the same controllers."""
    from example_robot_data.robots_loader import ROBOTS

    urdf = Path(ROBOTS["ur5"]().df_path)
    r = tsctl.load_robot(urdf)
    assert r.dof == 6
    ref = circle_for(r, (1, 2))
    res = tsctl.simulate(tsctl.TimeScalingController(r, ref), duration=3.0)
    assert res.error_norm.max() < 1e-2

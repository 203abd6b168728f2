"""The paper's experiment (section 5.2) on the 2-DOF arm, plant masses +20 %."""

from functools import cache

import numpy as np
import pytest
from scenarios import PAPER_GAINS, paper_reference, robot

import tsctl


@cache
def run(controller: str) -> tsctl.Result:
    r = robot("citedi_2dof")
    plant = tsctl.make_plant(r, tsctl.ModelError(mass_scale=1.2))
    cls = tsctl.control.CONTROLLERS[controller]
    return tsctl.simulate(cls(r, paper_reference(), gains=PAPER_GAINS), plant, duration=10.0)


def test_classical_saturates_both_joints():
    """The classical controller saturates both joints for a large part of the run."""
    m = run("classical").metrics()
    assert min(m.saturation_fraction) > 0.2, m.saturation_fraction
    assert m.both_saturated_fraction > 0.2, m.both_saturated_fraction


def test_time_scaling_cuts_the_error_by_four():
    """Time-scaling keeps the last-3-s RMS error to at most a quarter of the classical."""
    ts = run("time-scaling").metrics(last=3.0).rms_error
    ct = run("classical").metrics(last=3.0).rms_error
    assert ts <= 0.25 * ct, (ts, ct)


def test_c_settles_between_0_6_and_0_9():
    """C settles between 0.6 and 0.9 (the paper reports 0.72) and stops moving."""
    res = run("time-scaling")
    late = res.c[res.t >= 7.0]
    assert 0.6 < late.min() and late.max() < 0.9, (late.min(), late.max())
    assert abs(res.c[-1] - res.r[-1]) < 0.05


def test_time_scaling_commands_stay_admissible_when_bounds_do_not_cross():
    """Every step without crossing has |u| <= u_max; steps that cross are recorded."""
    res = run("time-scaling")
    ok = ~res.crossed
    assert np.all(np.abs(res.u[ok]) <= 2.0 * (1 + 1e-9))
    assert not res.saturated[ok].any()
    assert res.saturated[res.crossed].any(axis=1).mean() > 0.5


@pytest.mark.parametrize("controller", ["classical", "time-scaling"])
def test_runs_are_deterministic(controller):
    """A run is a pure function of its inputs: repeating it gives identical arrays."""
    r = robot("citedi_2dof")
    plant = tsctl.make_plant(r, tsctl.ModelError(mass_scale=1.2))
    cls = tsctl.control.CONTROLLERS[controller]
    again = tsctl.simulate(cls(r, paper_reference(), gains=PAPER_GAINS), plant, duration=10.0)
    np.testing.assert_array_equal(again.q, run(controller).q)

import warnings

import numpy as np
import pytest
from scenarios import robot

import tsctl
from tsctl.exceptions import AssumptionWarning, ConfigError, PathError
from tsctl.paths import Circle, CustomPath, PointToPoint
from tsctl.reference import check_gravity_margin
from tsctl.timing import ConstantSpeed, CustomTiming, PaperTiming, RestToRest


def test_s0_must_be_positive():
    """A timing law starting at s0 <= 0 is refused, citing (6)."""
    with pytest.raises(PathError, match=r"s0 > 0 \(6\)"):
        tsctl.Reference(Circle(), PaperTiming(s_start=0.0))
    with pytest.raises(PathError, match="s0 > 0"):
        tsctl.Reference(Circle(), PaperTiming(s_start=-1.0))


def test_timing_must_increase():
    """A decreasing timing law is refused with the time where it decreases."""
    law = CustomTiming(lambda t: 2.0 - 0.1 * t, lambda t: -0.1, lambda t: 0.0, t_end=3.0)
    with pytest.raises(PathError, match="strictly increasing"):
        tsctl.Reference(PointToPoint([0, 0], [1, 1], 1.0, 3.0), law)


def test_vanishing_path_derivative_is_refused():
    """dq_d/ds = 0 somewhere on the path is refused, naming s, citing (4)."""
    path = CustomPath(lambda s: np.array([(s - 1.5) ** 2, 0.0]),
                      lambda s: np.array([2 * (s - 1.5), 0.0]),
                      lambda s: np.array([2.0, 0.0]), 1.0, 2.0)
    with pytest.raises(PathError, match=r"vanishes at s = 1\.5"):
        tsctl.Reference(path, RestToRest(1.0, 2.0, 1.0))


def test_finite_path_needs_a_finite_timing_law():
    """A point-to-point path with the never-ending law (39) is refused."""
    with pytest.raises(PathError, match="never stops"):
        tsctl.Reference(PointToPoint([0, 0], [1, 1]), PaperTiming())
    with pytest.raises(PathError, match="beyond the path"):
        tsctl.Reference(PointToPoint([0, 0], [1, 1], 1.0, 2.0), ConstantSpeed(1.0, 1.0, 3.0))


def test_dimension_must_match_robot():
    """A path of the wrong dimension is refused when a controller is built."""
    ref = tsctl.Reference(Circle(center=[0, 0, 0]), PaperTiming())
    with pytest.raises(ConfigError, match="path has 3 joints but citedi_2dof controls 2"):
        tsctl.TimeScalingController(robot("citedi_2dof"), ref)


def test_gravity_margin_warns_where_assumption_3_fails():
    """With torque limits below gravity, (3) fails and the warning names joint and s."""
    ur5 = tsctl.load_robot("ur5", torque_limits={"shoulder_lift_joint": 1.0})
    ref = tsctl.Reference(Circle(center=ur5.q_initial + [0, -1.0, 0, 0, 0, 0], radius=0.2,
                                 joints=(1, 2)), PaperTiming())
    with pytest.warns(AssumptionWarning, match="joint 'shoulder_lift_joint'.*at s = "):
        messages = check_gravity_margin(ur5, ref)
    assert len(messages) == 1


def test_gravity_margin_silent_when_it_holds():
    """The horizontal paper arm (g = 0) satisfies (3): no warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert check_gravity_margin(robot("citedi_2dof"), tsctl.Reference(Circle(),
                                                                         PaperTiming())) == []


def test_wrong_custom_derivatives_are_refused():
    """A custom path whose dq_d/ds is not the derivative of q_d is refused, naming s."""
    path = CustomPath(lambda s: np.array([np.sin(s), s]), lambda s: np.array([np.sin(s), 1.0]),
                      lambda s: np.array([np.cos(s), 0.0]), 1.0, 2.0)
    with pytest.raises(PathError, match=r"dq_d/ds of the path disagrees .* at s = "):
        tsctl.Reference(path, RestToRest(1.0, 2.0, 1.0))
    path = CustomPath(lambda s: np.array([np.sin(s), s]), lambda s: np.array([np.cos(s), 1.0]),
                      lambda s: np.array([np.sin(s), 0.0]), 1.0, 2.0)
    with pytest.raises(PathError, match=r"d²q_d/ds² of the path disagrees"):
        tsctl.Reference(path, RestToRest(1.0, 2.0, 1.0))

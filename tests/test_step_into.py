"""The steps that write into given arrays, and the paths the compiled steps evaluate.

``tsctl.simulate`` calls ``Controller.step_into`` and ``Simulator.step_into`` with the
rows of its record; these tests hold them to the allocating ``step`` they stand for, and
the compiled path evaluation to the paths' own definitions.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scenarios import circle_for, paper_reference, paths, robot

import tsctl
from tsctl.exceptions import ConfigError
from tsctl.paths import Circle, CustomPath, PointToPoint, Spline
from tsctl.paths.kernels import CIRCLE, CUBIC, PYTHON, SEGMENT
from tsctl.simulation import Simulator
from tsctl.timing import PaperTiming, RestToRest

CONTROLLERS = (tsctl.ComputedTorque, tsctl.TimeScalingController, tsctl.LookaheadController)


def _replay(controller_cls, r: tsctl.Robot, reference: tsctl.Reference, steps: int = 300):
    """States of a short closed-loop run, to feed both step forms."""
    res = tsctl.simulate(controller_cls(r, reference), r, duration=steps / 1000.0)
    return res.t, res.q, res.v


@pytest.mark.parametrize("cls", CONTROLLERS)
@pytest.mark.parametrize("name", ["citedi_2dof", "ur5"])
def test_step_into_equals_step(cls, name):
    """Same command, reference, scalars and state, step by step, bit for bit."""
    r = robot(name)
    reference = paper_reference() if name == "citedi_2dof" else circle_for(r, (1, 2))
    ts, qs, vs = _replay(cls, r, reference)
    a, b = cls(r, reference), cls(r, reference)
    u, q_ref, v_ref = np.empty((3, r.dof))
    for t, q, v in zip(ts, qs, vs, strict=True):
        expected = a.step(t, q, v)
        b.step_into(t, q, v, u, q_ref, v_ref)
        np.testing.assert_array_equal(u, expected)
        np.testing.assert_array_equal(q_ref, a.diagnostics.q_ref)
        np.testing.assert_array_equal(v_ref, a.diagnostics.v_ref)
        np.testing.assert_array_equal(b.diagnostics.values, a.diagnostics.values)
        np.testing.assert_array_equal(b.state, a.state)
    assert b.diagnostics.q_ref is q_ref and b.diagnostics.v_ref is v_ref


def test_simulate_records_what_step_computes():
    """The record simulate writes in place is the sequence of step's outputs."""
    r = robot("citedi_2dof")
    res = tsctl.simulate(tsctl.TimeScalingController(r, paper_reference()), r, duration=0.4)
    ctl = tsctl.TimeScalingController(r, paper_reference())
    for k in range(len(res.t)):
        u = ctl.step(res.t[k], res.q[k], res.v[k])
        d = ctl.diagnostics
        np.testing.assert_array_equal(res.u[k], u)
        np.testing.assert_array_equal(res.q_ref[k], d.q_ref)
        assert (res.c[k], res.c_ddot_min[k], res.crossed[k]) == (d.c, d.c_ddot_min, d.crossed)
    again = tsctl.simulate(ctl, r, duration=0.4)
    d = ctl.diagnostics
    assert d.c == again.c[-1]  # the last step's, in arrays of their own (not the record's)
    np.testing.assert_array_equal(d.q_ref, again.q_ref[-1])
    assert d.values.base is None and d.q_ref.base is None and d.v_ref.base is None


class _Slower(tsctl.TimeScalingController):
    """A user's subclass that changes step(): half the command."""

    name = "slower"

    def step(self, t, q, v):  # type: ignore[no-untyped-def]
        return 0.5 * super().step(t, q, v)


class _StepOnly(tsctl.control.Controller):
    """A controller written against the documented interface only: step()."""

    name = "step-only"

    def __init__(self, r: tsctl.Robot, reference: tsctl.Reference, out: object = None) -> None:
        super().__init__(r, reference)
        self.out = out

    def step(self, t, q, v):  # type: ignore[no-untyped-def]
        d = self.diagnostics
        d.q_ref, d.v_ref = q + 1.0, v - 1.0
        d.sigma = t
        return np.full(self.dof, 0.1) if self.out is None else self.out


class _Halve:
    """A mixin that halves the command of the controller after it in the MRO."""

    def step(self, t, q, v):  # type: ignore[no-untyped-def]
        return 0.5 * super().step(t, q, v)  # type: ignore[misc]


class _HalvedTimeScaling(_Halve, tsctl.TimeScalingController):
    name = "halved"


class _QuarterInto(tsctl.TimeScalingController):
    """A step_into of its own: a quarter of the command."""

    def step_into(self, t, q, v, u, q_ref, v_ref):  # type: ignore[no-untyped-def]
        super().step_into(t, q, v, u, q_ref, v_ref)
        u *= 0.25


class _DoubledQuarter(_QuarterInto):
    def step(self, t, q, v):  # type: ignore[no-untyped-def]
        return 2.0 * super().step(t, q, v)


class _Counting(tsctl.control.Controller):
    """A controller that keeps a count in its diagnostics from step to step."""

    name = "counting"

    def step(self, t, q, v):  # type: ignore[no-untyped-def]
        d = self.diagnostics
        d.r += 1.0  # reads the previous step's r
        d.q_ref, d.v_ref = q.copy(), v.copy()
        return np.zeros(self.dof)


def test_every_way_of_redefining_the_step_reaches_simulate():
    """A mixin's step, a step_into of one's own, and a step over that: simulate and step agree."""
    r = robot("citedi_2dof")
    base = tsctl.simulate(tsctl.TimeScalingController(r, paper_reference()), r, duration=0.01)
    q0, v0 = base.q[0], base.v[0]
    for cls, factor in ((_HalvedTimeScaling, 0.5), (_QuarterInto, 0.25), (_DoubledQuarter, 0.5)):
        res = tsctl.simulate(cls(r, paper_reference()), r, duration=0.01)
        np.testing.assert_allclose(res.u[0], factor * base.u[0], rtol=1e-15, err_msg=cls.__name__)
        np.testing.assert_allclose(cls(r, paper_reference()).step(0.0, q0, v0),
                                   factor * base.u[0], rtol=1e-15, err_msg=cls.__name__)


def test_a_step_run_through_step_finds_the_last_steps_scalars():
    """As outside simulate: d.r counts 2, 3, 4, ... (r starts at 1 after reset())."""
    r = robot("citedi_2dof")
    res = tsctl.simulate(_Counting(r, paper_reference()), r, duration=0.005)
    np.testing.assert_array_equal(res.r, [2.0, 3.0, 4.0, 5.0, 6.0])


def test_a_redefined_step_is_what_simulate_runs():
    """A subclass overriding step() is honoured; one implementing step() alone works."""
    r = robot("citedi_2dof")
    base = tsctl.simulate(tsctl.TimeScalingController(r, paper_reference()), r, duration=0.05)
    slower = tsctl.simulate(_Slower(r, paper_reference()), r, duration=0.05)
    np.testing.assert_array_equal(slower.u[0], 0.5 * base.u[0])
    res = tsctl.simulate(_StepOnly(r, paper_reference()), r, duration=0.02)
    np.testing.assert_array_equal(res.u, 0.1)
    np.testing.assert_array_equal(res.q_ref, res.q + 1.0)
    np.testing.assert_array_equal(res.sigma, res.t)
    np.testing.assert_array_equal(res.c, 1.0)  # never written: the value after reset()


@pytest.mark.parametrize("out", [np.zeros(3), "fast", np.zeros((2, 2))])
def test_a_bad_command_from_step_is_a_config_error(out):
    r = robot("citedi_2dof")
    with pytest.raises(ConfigError, match="step-only controller's command must be 2 numbers"):
        tsctl.simulate(_StepOnly(r, paper_reference(), out), r, duration=0.01)


@pytest.mark.parametrize("bad", [np.array([np.nan, 0.0]), np.array([0.0, np.inf])])
@pytest.mark.parametrize("cls", CONTROLLERS)
def test_a_non_finite_measurement_is_refused_and_changes_nothing(cls, bad):
    r = robot("citedi_2dof")
    ctl = cls(r, paper_reference())
    state, values = ctl.state.copy(), ctl.diagnostics.values.copy()
    u, q_ref, v_ref = np.empty((3, 2))
    with pytest.raises(ConfigError, match="q and v must be finite"):
        ctl.step_into(0.1, np.array([1.0, 0.0]), bad, u, q_ref, v_ref)
    np.testing.assert_array_equal(ctl.state, state)
    np.testing.assert_array_equal(ctl.diagnostics.values, values)


@pytest.mark.parametrize("substeps", [1, 2, 3])
def test_simulator_step_into_equals_step(substeps):
    """Including Coulomb friction's implicit steps (the 2-DOF arm starts at rest)."""
    r = robot("citedi_2dof")
    a, b = Simulator(r, substeps=substeps), Simulator(r, substeps=substeps)
    rng = np.random.default_rng(3)
    q_next, v_next, u_applied = np.empty((3, 2))
    for u in rng.normal(0.0, 1.5, (200, 2)):
        q, v = a.step(u)
        b.step_into(u, q_next, v_next, u_applied)
        np.testing.assert_array_equal(q_next, q)
        np.testing.assert_array_equal(v_next, v)
        np.testing.assert_array_equal(u_applied, a.u_applied)
        q_next, v_next = np.empty((2, 2))  # the next state may not be the current one


def test_each_shipped_path_has_a_compiled_kind():
    kinds = {name: p.kernel_kind for name, p in paths().items()}
    assert kinds == {"circle": CIRCLE, "point-to-point": SEGMENT, "spline": CUBIC,
                     "custom": PYTHON}


def test_compiled_circle_and_segment_are_their_formulas():
    """Circle and segment against their definitions, at many s."""
    c = Circle(center=[0.1, -0.2, 0.3], radius=0.7, speed=3.0, joints=(2, 0), s_ref=0.4)
    p = PointToPoint([1.0, 2.0, -1.0], [0.0, 2.5, 1.0], 0.5, 3.0)
    for s in np.linspace(-1.0, 4.0, 41):
        angle = 3.0 * (s - 0.4)
        q, dq, ddq = c.evaluate(s)
        np.testing.assert_allclose(q, [0.1 + 0.7 * math.sin(angle), -0.2,
                                       0.3 + 0.7 * math.cos(angle)], rtol=0, atol=1e-15)
        np.testing.assert_allclose(dq, [2.1 * math.cos(angle), 0.0, -2.1 * math.sin(angle)],
                                   rtol=0, atol=1e-14)
        np.testing.assert_allclose(ddq, [-6.3 * math.sin(angle), 0.0, -6.3 * math.cos(angle)],
                                   rtol=0, atol=1e-14)
        slope = np.array([-1.0, 0.5, 2.0]) / 2.5
        q, dq, ddq = p.evaluate(s)
        np.testing.assert_allclose(q, np.array([1.0, 2.0, -1.0]) + (s - 0.5) * slope,
                                   rtol=0, atol=1e-15)
        np.testing.assert_array_equal(dq, slope)
        np.testing.assert_array_equal(ddq, 0.0)


def test_compiled_spline_is_scipy_inside_and_outside_the_knots():
    spline = Spline([[1.0, 0.0], [0.2, 1.0], [-0.8, 0.4], [-0.6, -0.8]], 1.0, 2.0)
    s = np.linspace(0.8, 2.2, 57)  # beyond both ends: scipy's extrapolation
    q, dq, ddq = spline.derivatives(s)  # scipy
    for k, x in enumerate(s):
        for got, want in zip(spline.evaluate(x), (q[k], dq[k], ddq[k]), strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13)


def test_a_custom_path_runs_as_the_compiled_one():
    """The same circle as a CustomPath (evaluated in Python) gives the same run."""
    r = robot("citedi_2dof")
    c = Circle()
    custom = CustomPath(lambda s: c.evaluate(s)[0], lambda s: c.evaluate(s)[1],
                        lambda s: c.evaluate(s)[2], 0.0, math.inf)
    custom.period = 2.0 * math.pi / c.speed  # type: ignore[attr-defined]  # for lookahead
    for cls in CONTROLLERS:
        a = tsctl.simulate(cls(r, tsctl.Reference(c, PaperTiming())), r, duration=0.5)
        b = tsctl.simulate(cls(r, tsctl.Reference(custom, PaperTiming())), r, duration=0.5)
        np.testing.assert_array_equal(a.u, b.u)
        np.testing.assert_array_equal(a.q_ref, b.q_ref)


def test_the_hold_at_the_end_of_a_finite_path_is_at_rest_on_q_d_s_f():
    """Time scaling past s_f: u is computed torque on q_d(s_f) with zero reference speed."""
    r = robot("citedi_2dof")
    path = PointToPoint([0.0, 0.0], [0.6, -0.4], 1.0, 2.0)
    ctl = tsctl.TimeScalingController(r, tsctl.Reference(path, RestToRest(1.0, 2.0, 1.0)))
    res = tsctl.simulate(ctl, r, duration=3.0)
    held = res.sigma >= 2.0
    assert held.any() and res.finished
    np.testing.assert_array_equal(res.q_ref[held], np.tile([0.6, -0.4], (held.sum(), 1)))
    np.testing.assert_array_equal(res.v_ref[held], 0.0)
    assert np.all(res.c_ddot[held] == 0.0) and not res.crossed[held].any()
    assert np.all(np.isinf(res.c_ddot_min[held]))


class _ShiftedCircle(Circle):
    """A circle subclass with an evaluate of its own: 0.1 rad added to q_d."""

    def evaluate(self, s: float):  # type: ignore[no-untyped-def]
        q, dq, ddq = super().evaluate(s)
        return q + 0.1, dq, ddq


def test_a_path_subclass_with_its_own_evaluate_is_evaluated_in_python():
    path = _ShiftedCircle()
    assert path.kernel_kind == PYTHON and Circle().kernel_kind == CIRCLE
    q, _, _ = path.derivatives(np.array([1.0, 1.5]))
    np.testing.assert_allclose(q, Circle().derivatives(np.array([1.0, 1.5]))[0] + 0.1)
    r = robot("citedi_2dof")
    res = tsctl.simulate(tsctl.ComputedTorque(r, tsctl.Reference(path, PaperTiming())), r,
                         duration=0.01)
    np.testing.assert_allclose(res.q_ref[0], [1.1, 0.1])


def test_an_unknown_path_kind_is_refused():
    path = Circle()
    reference = tsctl.Reference(path, PaperTiming())
    path._kind = 9  # type: ignore[attr-defined]
    with pytest.raises(ConfigError, match="kernel_kind 9"):
        tsctl.TimeScalingController(robot("citedi_2dof"), reference)
    with pytest.raises(ValueError, match="unknown path kind"):
        path.evaluate(1.0)  # never uninitialised numbers


def test_a_finite_custom_path_holds_its_end_as_the_compiled_one():
    """The hold at s_f through a path evaluated in Python (min(c s, s_f))."""
    r = robot("citedi_2dof")
    seg = PointToPoint([0.0, 0.0], [0.6, -0.4], 1.0, 2.0)
    custom = CustomPath(lambda s: seg.evaluate(s)[0], lambda s: seg.evaluate(s)[1],
                        lambda s: seg.evaluate(s)[2], 1.0, 2.0)
    runs = [tsctl.simulate(tsctl.TimeScalingController(r, tsctl.Reference(p, RestToRest(
        1.0, 2.0, 0.6))), r, duration=1.5) for p in (seg, custom)]
    assert (runs[0].sigma >= 2.0).any()
    for key in ("u", "q_ref", "v_ref", "c", "c_ddot_min"):
        np.testing.assert_array_equal(getattr(runs[0], key), getattr(runs[1], key))


def test_the_observed_controller_steps_into_as_it_steps():
    from tsctl.estimation import ObserverOptions, observed

    r = robot("citedi_2dof")
    a = observed(tsctl.TimeScalingController(r, paper_reference()), ObserverOptions())
    b = observed(tsctl.TimeScalingController(r, paper_reference()), ObserverOptions())
    ts, qs, vs = _replay(tsctl.TimeScalingController, r, paper_reference(), 100)
    u = np.empty(2)
    for t, q, v in zip(ts, qs, vs, strict=True):
        expected = a.step(t, q, v)
        b.step_into(t, q, v, u, np.empty(2), np.empty(2))
        np.testing.assert_array_equal(u, expected)


@pytest.mark.parametrize("cls", CONTROLLERS)
def test_an_infinite_angle_of_a_continuous_joint_is_a_config_error(cls):
    """Pinocchio's (cos q, sin q) of an infinite q is NaN, and the step refuses it."""
    r = robot("kinova")
    assert r.model.nq != r.dof  # continuous joints
    ctl = cls(r, circle_for(r, (1, 2)))
    q = r.q_initial.copy()
    q[0] = np.inf
    with pytest.raises(ConfigError, match="q and v must be finite"):
        ctl.step(0.1, q, np.zeros(r.dof))

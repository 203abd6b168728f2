import numpy as np
import pytest
from scenarios import paths

from tsctl.exceptions import PathError
from tsctl.paths import Circle, PointToPoint, Spline, check_derivatives


@pytest.mark.parametrize("name", sorted(paths()))
def test_derivatives_match_finite_differences(name):
    """dq_d/ds and d²q_d/ds² of every path match central differences to 1e-6."""
    path = paths()[name]
    end = path.s_end if np.isfinite(path.s_end) else path.s_start + 5.0
    s = np.linspace(max(path.s_start, 0.1) + 1e-3, end - 1e-3, 37)
    err1, err2 = check_derivatives(path, s)
    assert err1 < 1e-6, f"{name}: dq/ds error {err1}"
    assert err2 < 1e-5, f"{name}: d2q/ds2 error {err2}"


@pytest.mark.parametrize("name", sorted(paths()))
def test_vectorised_evaluation_matches_scalar(name):
    """positions() and derivatives() agree with evaluate() point by point."""
    path = paths()[name]
    s = np.linspace(1.0, 2.0, 7)
    q, dq, ddq = path.derivatives(s)
    for k, x in enumerate(s):
        ref = path.evaluate(float(x))
        np.testing.assert_allclose(q[k], ref[0], err_msg=name)
        np.testing.assert_allclose(dq[k], ref[1], err_msg=name)
        np.testing.assert_allclose(ddq[k], ref[2], err_msg=name)
    np.testing.assert_allclose(path.positions(s), q)


def test_paper_circle():
    """The default circle is the paper's: q_d(1) = (1, 0), radius 1 rad, v0 = 7.5."""
    c = Circle()
    q, dq, ddq = c.evaluate(1.0)
    np.testing.assert_allclose(q, [1.0, 0.0])
    np.testing.assert_allclose(dq, [0.0, 7.5])
    np.testing.assert_allclose(ddq, [-56.25, 0.0])
    s = 1.0 + np.linspace(0, 1, 11)
    assert np.allclose(np.linalg.norm(c.positions(s), axis=1), 1.0)


def test_circle_holds_other_joints():
    """Joints outside the circle's pair stay at the centre with zero derivatives."""
    c = Circle(center=[0.1, 0.2, 0.3, 0.4], joints=(1, 3), radius=0.5)
    q, dq, ddq = c.evaluate(1.3)
    assert q[0] == 0.1 and q[2] == 0.3 and dq[0] == dq[2] == ddq[0] == ddq[2] == 0.0


def test_compiled_spline_step_matches_scipy():
    """The compiled Spline.evaluate equals scipy's spline and derivatives, even outside."""
    rng = np.random.default_rng(3)
    spline = Spline(rng.normal(size=(6, 3)), 1.0, 3.0)
    scipy_spline = spline._q
    for s in np.concatenate([rng.uniform(0.5, 3.5, 300), spline.knots]):
        for order, value in enumerate(spline.evaluate(float(s))):
            expected = scipy_spline(s, order)
            assert np.allclose(value, expected, rtol=1e-12, atol=1e-12), (s, order)


def test_spline_passes_through_waypoints():
    """The spline interpolates its waypoints at its knots."""
    pts = np.array([[0.0, 0.0], [1.0, 0.5], [1.5, -0.5], [2.0, 0.0]])
    sp = Spline(pts, 1.0, 2.0)
    np.testing.assert_allclose(sp.positions(sp.knots), pts, atol=1e-12)
    assert sp.knots[0] == 1.0 and sp.knots[-1] == 2.0


@pytest.mark.parametrize("make, match", [
    (lambda: PointToPoint([0, 0], [0, 0]), "same"),
    (lambda: PointToPoint([0, 0], [0, 0, 1]), "joints"),
    (lambda: PointToPoint([0, 0], [1, 1], 2.0, 1.0), "s_end > s_start"),
    (lambda: Spline([[0, 0]]), "m >= 2"),
    (lambda: Spline([[0, 0], [0, 0], [1, 1]]), "equal"),
    (lambda: Spline([[0, np.nan], [1, 1]]), "finite"),
    (lambda: Circle(radius=-1.0), "radius"),
    (lambda: Circle(joints=(0, 0)), "distinct"),
])
def test_bad_paths_are_refused(make, match):
    """Invalid path parameters raise PathError with a message that says why."""
    with pytest.raises(PathError, match=match):
        make()

"""The viable set: its boundary is controllable, it is maximal, and its optimum is toppra's."""

import math
import warnings

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scenarios import paper_reference, robot

import tsctl
from tsctl.exceptions import ConfigError
from tsctl.paths import Circle, PointToPoint
from tsctl.planning import ViableSet, model_parameters, time_optimum
from tsctl.planning import viable_kernels as vk


def torque_row(r: tsctl.Robot, path, sigma: float, x: float) -> tuple[np.ndarray, np.ndarray]:
    """The torque tau0 + m sigma_ddot at (sigma, sigma_dot = sqrt x), RNEA + Friction.torque."""
    model, data = r.model, r.model.createData()
    q, dq, ddq = path.evaluate(sigma)
    pq, v, zero = r.pin_q(q), dq * math.sqrt(x), np.zeros(r.dof)
    tau0 = pin.rnea(model, data, pq, v, ddq * x) + r.friction.torque(v)  # at sigma_ddot = 0
    m_dq = pin.rnea(model, data, pq, zero, dq) - pin.rnea(model, data, pq, zero, zero)
    return tau0, m_dq


def least_excess(tau0, m_dq, limit, lo: float, hi: float) -> float:
    """The min over sigma_ddot in [lo, hi] of max_i (|tau_i| - limit_i) / limit_i (<= 0: fine).

    The function is convex and piecewise linear in sigma_ddot: its minimum is at an end or
    where some joint meets a limit.
    """
    if lo > hi:
        return math.inf
    candidates = [lo, hi]
    for i in np.flatnonzero(m_dq != 0):
        candidates += [(sign * limit[i] - tau0[i]) / m_dq[i] for sign in (1, -1)]
    return min(float(np.max((np.abs(tau0 + m_dq * u) - limit) / limit))
               for u in candidates if lo <= u <= hi)


def boundary_excess(r, path, vs: ViableSet) -> np.ndarray:
    """Per grid point (but the last): the least torque excess of a step that stays inside.

    From the boundary state (sigma_k, sqrt X_k), over the sigma_ddot that keep
    0 <= x_{k+1} <= X_{k+1}: the relative amount by which the best one exceeds the limits.
    """
    X, delta = vs.x_max, vs.delta
    limit = vs.margin * r.torque_limit
    out = []
    for k in range(len(vs.grid) - 1):
        tau0, m_dq = torque_row(r, path, vs.grid[k], X[k])
        out.append(least_excess(tau0, m_dq, limit, -X[k] / (2 * delta),
                                (X[k + 1] - X[k]) / (2 * delta)))
    return np.array(out)


def random_path(draw, r: tsctl.Robot):
    """A circle or a point-to-point move in two joints of ``r``, near its initial pose."""
    joints = tuple(sorted(draw(st.sampled_from([(0, 1), (1, 3), (0, 2)] if r.dof > 3
                                                else [(0, 1)]))))
    if draw(st.booleans()):
        center = np.array(r.q_initial, dtype=float)
        return Circle(center=center, radius=draw(st.floats(0.1, 1.0)),
                      speed=draw(st.floats(1.0, 8.0)), joints=joints)
    start = np.array(r.q_initial, dtype=float)
    goal = start.copy()
    goal[list(joints)] += [draw(st.floats(-1.5, 1.5)), draw(st.floats(-1.5, 1.5))]
    assume(np.linalg.norm(goal - start) > 0.1)
    return PointToPoint(start, goal)


def viscous_scaled(r: tsctl.Robot, scale: float) -> tsctl.Robot:
    """``r`` with its viscous friction times ``scale`` (Coulomb unchanged)."""
    f = r.friction
    return r.replace(friction=tsctl.Friction(f.viscous * scale, f.coulomb_positive,
                                             f.coulomb_negative))


@st.composite
def cases(draw):
    r = robot(draw(st.sampled_from(["citedi_2dof", "panda"])))
    model = tsctl.make_plant(r, tsctl.ModelError(mass_scale=draw(st.floats(0.8, 1.3))))
    if r.name == "citedi_2dof":  # with a viscous term that dominates at speed too
        model = viscous_scaled(model, draw(st.sampled_from([1.0, 150.0])))
    return model, random_path(draw, r), draw(st.floats(0.5, 1.0))


def check_boundary(case) -> None:
    """The worst torque excess of the best inside step from the set's boundary is <= 1e-9."""
    model, path, mu = case
    vs = ViableSet(model, path, 1.0, 2.0 if not path.periodic else None, margin=mu,
                   points=200)
    assume(vs.feasible)
    excess = boundary_excess(model, path, vs)
    assert excess.max() <= 1e-9, (path, mu, excess.max(), int(excess.argmax()))


@settings(max_examples=12, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(cases())
def test_boundary_states_have_an_admissible_step_inside(case):
    """From every boundary state of a fine grid, some admissible sigma_ddot stays inside.

    Checked against Pinocchio's RNEA and the friction model directly (exact viscous and
    Coulomb term), not the regressor rows the set was computed from: the best step that
    stays inside exceeds no torque limit by more than 1e-9 of it.
    """
    check_boundary(case)


@st.composite
def high_viscosity_cases(draw):
    """The paper's arm with 100-200 times its viscous friction, random path and margin."""
    r = robot("citedi_2dof")
    model = tsctl.make_plant(r, tsctl.ModelError(mass_scale=draw(st.floats(0.8, 1.3))))
    model = viscous_scaled(model, draw(st.floats(100.0, 200.0)))
    return model, random_path(draw, r), draw(st.floats(0.5, 1.0))


@settings(max_examples=6, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(high_viscosity_cases())
def test_boundary_states_have_an_admissible_step_inside_at_high_viscosity(case):
    """As above where the viscous term dominates: the tangent bound stays conservative."""
    check_boundary(case)


@pytest.mark.parametrize("scale", [140.0, 200.0])
def test_high_viscosity_keeps_every_point_where_rest_is_admissible(scale):
    """A viscous term far above the paper's (x140, x200) leaves the circle viable.

    Rest is admissible everywhere (the viscous term vanishes there), so no point may be
    marked infeasible; the boundary is still controllable (exact RNEA check), the
    controller builds without a warning and the optimum exists.
    """
    r = viscous_scaled(robot("citedi_2dof"), scale)
    path = paper_reference().path
    vs = ViableSet(r, path, 1.0, points=200)
    assert vs.feasible and vs.x_max.min() > 0.0
    assert boundary_excess(r, path, vs).max() <= 1e-9
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tsctl.LookaheadController(r, paper_reference(), points=200)
    assert math.isfinite(time_optimum(r, path, 1.0)[0])


def test_boundary_is_maximal_without_friction():
    """Without friction the bound is exact: just above the boundary no step stays inside."""
    r = robot("citedi_2dof").replace(friction=tsctl.Friction.zero(2))
    path = paper_reference().path
    vs = ViableSet(r, path, 1.0, margin=0.9, points=120)
    X, delta, limit = vs.x_max, vs.delta, 0.9 * r.torque_limit
    for k in range(len(vs.grid) - 1):
        x = X[k] * (1 + 1e-6) + 1e-12
        tau0, m_dq = torque_row(r, path, vs.grid[k], x)
        excess = least_excess(tau0, m_dq, limit, -x / (2 * delta), (X[k + 1] - x) / (2 * delta))
        assert excess > 0, (k, excess)


def test_finite_set_ends_at_rest_and_periodic_set_closes():
    """A finite path's set is 0 at s_f; a periodic one's repeats after one period."""
    r = robot("citedi_2dof")
    finite = ViableSet(r, PointToPoint([1.0, 0.0], [-1.0, 1.5]), 1.0, 2.0, points=100)
    assert finite.x_max[-1] == 0.0 and finite.x_max[:-1].min() > 0.0
    periodic = ViableSet(r, paper_reference().path, 1.0, points=100)
    lap = np.empty_like(periodic.x_max)  # one more lap around the loop from X_0
    vk.backward_pass(periodic.x_max[0], *periodic._pass_args, lap, np.zeros((vk.WORK_ROWS, 3)))
    np.testing.assert_allclose(lap, periodic.x_max, rtol=1e-10)  # the fixed point
    assert np.all(periodic.x_max <= periodic.x_mvc * (1 + 1e-12))
    assert periodic.x_max.min() < 0.9 * periodic.x_mvc.max()  # the pass did something


def test_refresh_equals_a_new_set_and_calls_no_dynamics(monkeypatch):
    """refresh(theta) of a heavier plant equals the set built from that plant, without RNEA."""
    r = robot("panda")
    path = Circle(center=r.q_initial, radius=0.3, speed=3.0, joints=(1, 3))
    heavy = tsctl.make_plant(r, tsctl.ModelError(mass_scale=1.2))
    heavy = heavy.replace(friction=heavy.friction.scaled(3.0))
    expected = ViableSet(heavy, path, 1.0, margin=0.8, points=150).x_max
    vs = ViableSet(r, path, 1.0, margin=0.95, points=150)
    theta = model_parameters(heavy)

    def forbidden(*args, **kwargs):
        raise AssertionError("refresh called Pinocchio")

    for name in ("rnea", "computeJointTorqueRegressor", "crba", "nonLinearEffects"):
        monkeypatch.setattr(pin, name, forbidden)
    assert vs.refresh(theta, 0.8)
    np.testing.assert_allclose(vs.x_max, expected, rtol=1e-9)


def test_velocity_limit_caps_the_set():
    """With joint speed limits, |q_d'| sigma_dot <= v_max on the whole set; without, unchanged."""
    r = robot("citedi_2dof")
    path = paper_reference().path
    free = ViableSet(r, path, 1.0, points=100)
    v_max = np.array([3.0, 4.0])
    capped = ViableSet(r, path, 1.0, points=100, velocity_limit=v_max)
    dq = path.derivatives(capped.grid)[1]
    assert np.all(np.abs(dq) * np.sqrt(capped.x_max)[:, None] <= v_max * (1 + 1e-9))
    assert np.all(capped.x_max <= free.x_max)
    assert capped.x_max.max() < free.x_max.max()
    none = ViableSet(r, path, 1.0, points=100, velocity_limit=None)
    np.testing.assert_array_equal(none.x_max, free.x_max)


def test_bad_inputs_are_config_errors():
    """Margin, grid and parameter vector are checked with one-line errors."""
    r = robot("citedi_2dof")
    path = paper_reference().path
    with pytest.raises(ConfigError, match="margin"):
        ViableSet(r, path, 1.0, margin=1.5)
    with pytest.raises(ConfigError, match="points"):
        ViableSet(r, path, 1.0, points=3)
    vs = ViableSet(r, path, 1.0, points=50)
    with pytest.raises(ConfigError, match="theta"):
        vs.refresh(np.zeros(3))
    for spec in ("abc", [1.0, 2.0, 3.0], [0.0, 1.0], [math.nan, 1.0]):
        with pytest.raises(ConfigError, match="velocity limit"):
            ViableSet(r, path, 1.0, points=50, velocity_limit=spec)


def test_non_finite_inputs_are_config_errors_and_nan_rows_admit_nothing():
    """NaN or infinite s_start or theta: one-line ConfigError; a NaN row: no feasible x."""
    r = robot("citedi_2dof")
    path = paper_reference().path
    for s0 in (math.nan, math.inf, "one"):
        with pytest.raises(ConfigError, match="s_start"):
            ViableSet(r, path, s0, points=50)
    vs = ViableSet(r, path, 1.0, points=50)
    for bad in (math.nan, math.inf):
        theta = model_parameters(r)
        theta[3] = bad
        with pytest.raises(ConfigError, match="finite"):
            vs.refresh(theta)
    a, work = np.ones(2), np.zeros((vk.WORK_ROWS, 3))
    work[:4, :2] = [[1.0, 1.0], [1.0, 1.0], [1.0, 1.0], [-1.0, -1.0]]  # |u + x| <= 1
    assert vk._lp(a, work, math.inf, 0.01, 10.0) == 10.0
    for row in range(4):
        w = work.copy()
        w[row, 1] = math.nan
        assert vk._lp(a, w, math.inf, 0.01, 10.0) == vk.INFEASIBLE, row
    nan_a = np.array([1.0, math.nan])
    assert vk._lp(nan_a, work.copy(), math.inf, 0.01, 10.0) == vk.INFEASIBLE


def test_path_of_another_robot_is_a_config_error():
    """A 7-joint path on the 2-joint arm: ConfigError from the set, NaN from the optimum."""
    r, panda = robot("citedi_2dof"), robot("panda")
    path = Circle(center=panda.q_initial, radius=0.3, speed=3.0, joints=(1, 3))
    with pytest.raises(ConfigError, match="joints"):
        ViableSet(r, path, 1.0, points=50)
    assert all(math.isnan(x) for x in time_optimum(r, path, 1.0))


@pytest.mark.parametrize("task", ["circle", "point-to-point"])
def test_optimum_matches_toppra_within_one_percent(task):
    """The optimum of the set (mu = 1) is toppra's time-optimal timing within 1 %."""
    pytest.importorskip("toppra")
    from tsctl.planning import plan_toppra

    r = robot("citedi_2dof")
    if task == "circle":
        path = paper_reference().path
        speed, _ = time_optimum(r, path, 1.0)
        plan = plan_toppra(r, path, 1.0, margin=1.0, segments=400)
        assert speed == pytest.approx(plan.mean_speed, rel=0.01), (speed, plan.mean_speed)
    else:
        path = PointToPoint([1.0, 0.0], [-1.0, 1.5])
        _, duration = time_optimum(r, path, 1.0, 2.0)
        plan = plan_toppra(r, path, 1.0, 2.0, margin=1.0, segments=400)
        assert duration == pytest.approx(plan.duration, rel=0.01), (duration, plan.duration)


def test_receding_horizon_refreshes_only_its_window():
    """A windowed refresh recomputes [sigma, sigma + h] only, at rest at its end."""
    r = robot("citedi_2dof")
    path = PointToPoint([1.0, 0.0], [-1.0, 1.5])
    vs = ViableSet(r, path, 1.0, 2.0, points=201)
    full = vs.x_max.copy()
    heavy = model_parameters(tsctl.make_plant(r, tsctl.ModelError(mass_scale=1.2)))
    vs.refresh(heavy, window=(1.3, 0.2))
    k0, k1 = 60, 60 + 2 + 40  # sigma_k = 1 + k / 200
    np.testing.assert_array_equal(vs.x_max[:k0], full[:k0])
    np.testing.assert_array_equal(vs.x_max[k1:], full[k1:])
    assert vs.x_max[k1 - 1] == 0.0  # at rest at the horizon's end
    whole = ViableSet(tsctl.make_plant(r, tsctl.ModelError(mass_scale=1.2)), path, 1.0, 2.0,
                      points=201).x_max
    assert np.all(vs.x_max[k0:k1] <= whole[k0:k1] * (1 + 1e-12))
    vs.refresh(heavy, window=(1.3, 1.0))  # the window reaches s_f: the whole pass there
    np.testing.assert_allclose(vs.x_max[k0:], whole[k0:], rtol=1e-12)


@pytest.mark.filterwarnings("ignore:assumption \\(3\\) fails")
def test_rest_at_the_end_only_where_admissible():
    """A finite path that ends where gravity alone exceeds a limit: X = -1 there, not 0."""
    r = robot("panda")
    start = np.array(r.q_initial, dtype=float)
    goal = start + np.eye(7)[1] * 0.8  # shoulder forward: more gravity torque
    model, data, zero = r.model, r.model.createData(), np.zeros(7)
    g0, g1 = (np.abs(pin.rnea(model, data, q, zero, zero)) for q in (start, goal))
    fc = np.maximum(r.friction.coulomb_positive, r.friction.coulomb_negative)
    limit = 2.0 * np.maximum(g0, g1) + fc + 1.0
    limit[1] = 0.5 * (g0[1] + g1[1]) + fc[1]  # enough at the start, not at the goal
    assert g1[1] > g0[1]
    weak = r.replace(command_limit=limit / r.command_gain)
    vs = ViableSet(weak, PointToPoint(start, goal), 1.0, 2.0, margin=1.0, points=100)
    assert vs.x_max[-1] == vk.INFEASIBLE and not vs.feasible
    assert vs.x_max[0] > 0.0


def test_fixed_set_from_rnea_equals_the_regressor_set():
    """fixed=True (RNEA rows, no regressor) gives the same set; it takes no new parameters."""
    r = robot("panda")
    path = Circle(center=r.q_initial, radius=0.3, speed=3.0, joints=(1, 3))
    a = ViableSet(r, path, 1.0, margin=0.9, points=120)
    b = ViableSet(r, path, 1.0, margin=0.9, points=120, fixed=True)
    np.testing.assert_allclose(b.x_max, a.x_max, rtol=1e-10)
    with pytest.raises(ConfigError, match="fixed"):
        b.refresh(model_parameters(r))


@pytest.mark.filterwarnings("ignore:assumption \\(3\\) fails", "ignore:joint .* left its range")
def test_points_without_admissible_motion_are_marked_and_cut_the_pass():
    """Where gravity alone exceeds a limit the set is -1; elsewhere it is still computed."""
    r = robot("panda")
    weak = r.replace(command_limit=np.where(np.arange(7) == 3, 3.0, r.command_limit))
    path = Circle(center=r.q_initial, radius=0.3, speed=2.0, joints=(1, 3))
    vs = ViableSet(weak, path, 1.0, points=120)
    bad = vs.x_max < 0
    assert not vs.feasible and bad.any() and not bad.all()
    assert np.all(vs.x_max[bad] == -1.0) and np.all(vs.x_max[~bad] > 0)
    assert math.isnan(time_optimum(weak, path, 1.0)[0])
    with pytest.warns(UserWarning, match="not viable"):
        ctl = tsctl.LookaheadController(weak, tsctl.Reference(path, tsctl.timing.PaperTiming()))
    res = tsctl.simulate(ctl, duration=0.3)  # runs; the actuator saturates where it must
    assert res.t.size == 300 and np.all(np.isfinite(res.u))


@pytest.mark.parametrize("name, joints", [("panda", (1, 3)), ("citedi_2dof", (0, 1))])
def test_regressor_rows_include_the_armature(name, joints):
    """The regressor leaves out the armature; the set's rows add diag(a) q', diag(a) q''.

    With armature, the regressor-based set equals the RNEA-based one (RNEA includes the
    armature), and it is smaller than the set without armature.
    """
    plain = robot(name)
    geared = tsctl.load_robot(name, armature=0.3 if name == "panda" else 0.02)
    path = Circle(center=plain.q_initial, radius=0.3, speed=3.0, joints=joints)
    a = ViableSet(geared, path, 1.0, margin=0.9, points=120)
    b = ViableSet(geared, path, 1.0, margin=0.9, points=120, fixed=True)
    np.testing.assert_allclose(b.x_max, a.x_max, rtol=1e-10)
    rows_a = a.rows(model_parameters(geared))
    for k in (0, 1):
        np.testing.assert_allclose(rows_a[k], b._rows[k], rtol=1e-10, atol=1e-12)
    light = ViableSet(plain, path, 1.0, margin=0.9, points=120)
    assert np.all(a.x_max <= light.x_max * (1 + 1e-9)) and np.any(a.x_max < light.x_max)
    a.refresh(model_parameters(geared))  # a refresh keeps the armature
    np.testing.assert_allclose(a.x_max, b.x_max, rtol=1e-10)


def test_rows_kept_from_the_estimate_follow_the_adopted_model():
    """With own_joints, those joints' rows are the robot's own, the others the new θ's.

    As the adopted model that keeps them (EstimatedModel.prepare_parameters), so that
    the look-ahead bound and the step's torque bounds use one model; the set is the one
    of those mixed rows.
    """
    r = robot("panda")
    path = Circle(center=r.q_initial, radius=0.3, speed=3.0, joints=(1, 3))
    vs = ViableSet(r, path, 1.0, margin=0.9, points=120)
    given = model_parameters(r)
    heavy = given.copy()
    heavy[:70] *= 1.6
    own = np.zeros(7, dtype=bool)
    own[[3, 6]] = True
    want_given = tuple(x.copy() for x in vs.rows(given))
    want_heavy = tuple(x.copy() for x in vs.rows(heavy))
    plan = vs.prepare(heavy, 0.9, own_joints=own)
    for got, g, h in zip(plan.rows, want_given, want_heavy, strict=True):
        np.testing.assert_array_equal(got[:, own], g[:, own])
        np.testing.assert_array_equal(got[:, ~own], h[:, ~own])
    plain = vs.prepare(heavy, 0.9)
    assert not np.array_equal(plan.x_max, plain.x_max)
    vs.adopt(plan)
    assert vs.x_max is plan.x_max


def test_interpolate_is_piecewise_linear_on_the_grid_points():
    """The viable set's X(sigma) is piecewise linear through X_k at s0 + k delta.

    With the slope of its segment; X_0 before s0, 0 from the end on (finite), modulo the
    period (periodic), and no bound (inf, 0) on a segment with an infeasible end.
    Oracle: numpy.interp on the same grid.
    """
    from tsctl.planning.viable_kernels import interpolate

    X = np.array([0.0, 1.0, 4.0, 9.0, 16.0, 25.0])
    s0, delta = 1.0, 0.5
    grid = s0 + delta * np.arange(X.size)
    for k in range(X.size - 1):
        for frac in (0.0, 0.25, 0.5, 0.999):
            sigma = s0 + (k + frac) * delta
            x, slope = interpolate(X, s0, delta, False, sigma)
            assert x == pytest.approx(np.interp(sigma, grid, X), abs=1e-12), (k, frac)
            assert slope == pytest.approx((X[k + 1] - X[k]) / delta), (k, frac)
    rng = np.random.default_rng(2)
    for sigma in rng.uniform(s0, grid[-1], 200):
        assert interpolate(X, s0, delta, False, sigma)[0] == pytest.approx(
            np.interp(sigma, grid, X), abs=1e-12)
    assert interpolate(X, s0, delta, False, s0 - 0.3) == (0.0, 2.0)  # X_0, first slope
    assert interpolate(X, s0, delta, False, grid[-1]) == (0.0, 0.0)  # at rest at the end
    assert interpolate(X, s0, delta, False, grid[-1] + 1.0) == (0.0, 0.0)
    period = grid[-1] - s0
    for sigma in (s0 + 0.3 * delta, s0 + 3.6 * delta):
        for turns in (-2, 1, 3):
            wrapped = interpolate(X, s0, delta, True, sigma + turns * period)
            assert wrapped[0] == pytest.approx(np.interp(sigma, grid, X), abs=1e-9)
    holed = X.copy()
    holed[2] = -1.0  # infeasible point: its two segments give no bound
    for sigma in (s0 + 1.5 * delta, s0 + 2.5 * delta):
        assert interpolate(holed, s0, delta, False, sigma) == (math.inf, 0.0)
    assert interpolate(holed, s0, delta, False, s0 + 3.5 * delta)[0] == pytest.approx(12.5)

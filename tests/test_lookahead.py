"""The look-ahead controller: never crosses the bounds, at near-optimal speed."""

import math
from types import ModuleType

import numpy as np
import pinocchio as pin
import pytest
from scenarios import PAPER_GAINS, circle_for, load_script, paper_reference, robot

import tsctl
from tsctl.control import CONTROLLERS, LookaheadController
from tsctl.control.lookahead_kernels import (
    forward_floor,
    lookahead_bound,
    select_path_acceleration,
)
from tsctl.exceptions import ConfigError

PAPER_PLANT_ERROR = tsctl.ModelError(mass_scale=1.2)


def _reproduction() -> ModuleType:
    """scripts/reproduce_paper.py as a module: the acceptance tasks are defined there."""
    return load_script("reproduce_paper")


REPRODUCTION = _reproduction()


def saturating_point_to_point() -> tsctl.Reference:
    """The paper's arm, the 0.4-s move that saturates the classical controller."""
    return REPRODUCTION.point_to_point(0.4)


def tight_circle(name: str) -> tuple[tsctl.Robot, tsctl.Reference]:
    """A torque-limited circle of ``name`` (the reproduction script's construction)."""
    return REPRODUCTION.tight_circle(robot(name))


@pytest.fixture(scope="module")
def paper_exact():
    r = robot("citedi_2dof")
    return tsctl.simulate(LookaheadController(r, paper_reference(), gains=PAPER_GAINS),
                          duration=10.0)


@pytest.fixture(scope="module")
def paper_plus_20():
    r = robot("citedi_2dof")
    plant = tsctl.make_plant(r, PAPER_PLANT_ERROR)
    return {cls.name: tsctl.simulate(cls(r, paper_reference(), gains=PAPER_GAINS), plant,
                                     duration=10.0)
            for cls in (LookaheadController, tsctl.TimeScalingController)}


def test_registered_and_exported():
    """`lookahead` is a controller name of the registry and of the public API."""
    assert CONTROLLERS["lookahead"] is LookaheadController
    assert tsctl.LookaheadController is LookaheadController


@pytest.mark.parametrize("name", ["classical", "time-scaling", "lookahead"])
def test_bad_measurements_are_one_line_config_errors(name):
    """A q of the wrong joint count, or a NaN in q or v: a one-line ConfigError."""
    r = robot("citedi_2dof")
    ctl = CONTROLLERS[name](r, paper_reference())
    good = np.array([0.9, 0.2])
    for q, v, text in ((np.zeros(3), np.zeros(3), "2 joints"), (good, np.zeros(1), "2 joints"),
                       (np.array([math.nan, 0.2]), np.zeros(2), "finite"),
                       (good, np.array([0.0, math.inf]), "finite")):
        with pytest.raises(ConfigError, match=text) as info:
            ctl.step(0.1, q, v)
        assert "\n" not in str(info.value)
    assert np.all(np.isfinite(ctl.step(0.1, good, np.zeros(2))))


def test_not_viable_warning_without_infeasible_points():
    """The warning of a set that is not viable names no range when no point is -1."""
    from tsctl.control.lookahead import _warn_not_viable

    vs = tsctl.planning.ViableSet(robot("citedi_2dof"), paper_reference().path, 1.0,
                                  points=50)
    with pytest.warns(UserWarning, match="on 0 of 50 grid points: not even rest"):
        _warn_not_viable(vs, "arm")


def test_bad_velocity_limit_is_a_config_error():
    """velocity_limit that is no number per joint: a ConfigError, as for time-scaling."""
    r = robot("citedi_2dof")
    for spec in ("abc", [1.0, 2.0, 3.0], -1.0):
        with pytest.raises(ConfigError, match="velocity limit"):
            LookaheadController(r, paper_reference(), points=50, velocity_limit=spec)
    ctl = LookaheadController(r, paper_reference(), points=50, velocity_limit=True)
    np.testing.assert_array_equal(ctl.velocity_limit, r.velocity_limit)


def test_selection_keeps_torque_bounds_first():
    """Inside [min, min(max, look-ahead)] when possible; the torque bound wins a conflict."""
    assert select_path_acceleration(5.0, -1.0, 2.0, 3.0) == (2.0, False, False)
    assert select_path_acceleration(5.0, -1.0, 4.0, 3.0) == (3.0, False, False)
    assert select_path_acceleration(-5.0, -1.0, 4.0, 3.0) == (-1.0, False, False)
    assert select_path_acceleration(5.0, -1.0, 4.0, -2.0) == (-1.0, False, True)
    a, crossed, conflict = select_path_acceleration(5.0, 1.0, -1.0, -50.0)  # bounds crossed
    assert crossed and conflict and a == 1.0  # as (26): min(target, lower bound)
    assert select_path_acceleration(0.5, 1.0, -1.0, 3.0) == (0.5, True, False)


def test_forward_floor_flags_a_step_above_the_torque_bound():
    """sigma_dot stays >= 0; where that needs more than the upper bound, the step is flagged."""
    assert forward_floor(-5.0, 1e-3, 1e-3, 10.0) == (-1.0, False)  # floor -1 within bounds
    assert forward_floor(-5.0, 1e-3, 1e-3, -2.0) == (-1.0, True)  # floor -1 above max -2
    assert forward_floor(3.0, 1e-3, 1e-3, -2.0) == (3.0, False)  # no floor: as selected


def test_receding_horizon_slides_when_updates_stop():
    """One windowed model update, then none: sigma still reaches s_f (the window slides)."""
    r = robot("citedi_2dof")
    ref = saturating_point_to_point()
    ctl = LookaheadController(r, ref, horizon=0.3)
    ctl.reset()
    ctl.model_updated(tsctl.planning.model_parameters(r), 0.95)  # window [1, 1.3], X = 0 there
    assert ctl.viable.window_end == pytest.approx(1.3, abs=0.01)
    states = []
    for k in range(1500):  # the arm on the reference: q = q_d(sigma), v = q_d' sigma_dot
        qd, dqd, _ = ref.path.evaluate(ctl.state[3])
        ctl.step(k * ctl.dt, qd, dqd * ctl.state[4])
        states.append(ctl.state[3:5].copy())
    sigma, sigma_dot = np.array(states).T
    assert ctl.finished, ctl.state[3]
    # no braking to rest at the first window's end: the run without any update keeps
    # sigma_dot >= 1.97 there; a window that never slides brings it to 0.03
    assert sigma_dot[(sigma > 1.1) & (sigma < 1.9)].min() > 1.0


@pytest.mark.parametrize("sigma_dot", [0.0, 0.3, 2.0])
def test_lookahead_bound_puts_the_next_state_on_the_boundary(sigma_dot):
    """With the bound held one period, the next state lies in the set; a bit more leaves it.

    The set's boundary X(sigma) is read with numpy.interp on the grid points (not with the
    kernel's own interpolation, which the bound uses): X_k at sigma_0 + k Delta, linear
    between, 0 from the end on.
    """
    X = np.array([4.0, 3.5, 3.0, 2.0, 1.0, 0.0])
    grid = np.array([1.0, 0.01, 0.0])  # sigma_0, Delta, finite
    points = 1.0 + 0.01 * np.arange(X.size)

    def boundary(s: float) -> float:
        return float(np.interp(s, points, X, right=0.0))

    dt, sigma = 1e-3, 1.022
    x_now = min(sigma_dot**2, boundary(sigma))
    sd = math.sqrt(x_now)
    bound = lookahead_bound(sigma, sd, dt, X, grid, 1.0)
    for a, inside in ((bound, True), (bound + 1e-3 * max(1.0, abs(bound)), False)):
        nxt = sigma + sd * dt + 0.5 * a * dt * dt
        gap = (sd + a * dt) ** 2 - boundary(nxt)
        assert (gap <= 1e-12) == inside, (a, gap)


def test_command_is_computed_torque_with_the_chosen_path_acceleration():
    """The command is computed torque (17) with the sigma_ddot the step chose.

    u = K^-1 [RNEA(q, q_dot, q_d' sigma_ddot + q_d'' sigma_dot^2 + Kv e_dot + Kp e) + f].
    """
    r = robot("citedi_2dof")
    ctl = LookaheadController(r, paper_reference(), gains=PAPER_GAINS)
    q, v = np.array([0.9, 0.2]), np.array([0.3, -0.4])
    ctl.state[3:5] = 1.3, 0.8  # sigma, sigma_dot
    u = ctl.step(1.5, q, v)
    d = ctl.diagnostics
    s, s_dot, s_ddot = ctl.reference.timing.evaluate(1.5)
    c, c_dot = d.sigma / s, (d.sigma_dot - d.sigma / s * s_dot) / s
    sigma_ddot = d.c_ddot * s + 2 * c_dot * s_dot + c * s_ddot  # (13)
    qd, dqd, ddqd = ctl.reference.path.evaluate(1.3)
    a = (dqd * sigma_ddot + ddqd * 0.8**2 + 3.5 * (dqd * 0.8 - v) + 70.0 * (qd - q))
    tau = pin.rnea(r.model, r.model.createData(), q, v, a) + r.friction.torque(v)
    np.testing.assert_allclose(u, tau / r.command_gain, rtol=1e-10)
    dt = ctl.dt  # the state advanced with that sigma_ddot held over the period
    assert ctl.state[3] == pytest.approx(1.3 + 0.8 * dt + 0.5 * sigma_ddot * dt**2, rel=1e-14)
    assert ctl.state[4] == pytest.approx(0.8 + sigma_ddot * dt, rel=1e-14)
    assert d.c_ddot_min <= d.c_ddot <= d.c_ddot_max
    assert np.all(np.abs(u) <= r.command_limit * (1 + 1e-12))


def test_model_update_refreshes_the_viable_set():
    """The adaptation hook recomputes the set for the new parameters and margin."""
    r = robot("citedi_2dof")
    ctl = LookaheadController(r, paper_reference())
    before = ctl.viable.x_max.copy()
    heavy = tsctl.make_plant(r, PAPER_PLANT_ERROR)
    ctl.model_updated(tsctl.planning.model_parameters(heavy), 0.8)
    assert ctl.margin == 0.8 and np.all(ctl.viable.x_max < before)
    ctl.reset()  # a new run starts from the model the controller was built with
    assert ctl.margin == 0.95
    np.testing.assert_array_equal(ctl.viable.x_max, before)


@pytest.mark.slow
def test_paper_circle_exact_model(paper_exact):
    """Paper's circle, exact model: no crossing, no saturation, on the path, >= 0.95 optimum."""
    m = paper_exact.metrics(last=3.0)
    assert m.crossed_steps == 0 and not paper_exact.saturated.any()
    assert m.conflict_steps == 0
    assert m.rms_error <= 0.005, m.rms_error
    assert m.optimum_ratio >= 0.95, m.optimum_ratio
    assert_reported_coordinates_integrate(paper_exact)


def assert_reported_coordinates_integrate(res):
    """sigma, sigma_dot, c, c_dot, c_ddot of a run agree with each other step to step.

    sigma_ddot from the reported c_ddot by (13) must advance sigma and sigma_dot exactly
    as the step integrates them (held over the period), and c_{k+1} - c_k must be the
    trapezoid of the reported c_dot (O(dt^3)).
    """
    dt, timing = res.t[1] - res.t[0], tsctl.timing.PaperTiming()
    s, s_dot, s_ddot = np.array([timing.evaluate(t) for t in res.t]).T
    sigma_ddot = res.c_ddot * s + 2 * res.c_dot * s_dot + res.c * s_ddot  # (13)
    np.testing.assert_allclose(res.sigma[1:], res.sigma[:-1] + dt * res.sigma_dot[:-1]
                               + 0.5 * dt**2 * sigma_ddot[:-1], rtol=1e-12)
    np.testing.assert_allclose(res.sigma_dot[1:], res.sigma_dot[:-1] + dt * sigma_ddot[:-1],
                               rtol=1e-9, atol=1e-12)
    trapezoid = 0.5 * dt * (res.c_dot[1:] + res.c_dot[:-1])
    assert np.abs(np.diff(res.c) - trapezoid).max() <= 1e-8


@pytest.mark.slow
def test_paper_circle_plant_plus_20_guard(paper_plus_20):
    """Plant +20 %, no identification: completes, error and saturation <= 1.25x time-scaling's."""
    la, ts = paper_plus_20["lookahead"], paper_plus_20["time-scaling"]
    ml, mt = la.metrics(), ts.metrics()
    assert la.t.size == ts.t.size == 10000
    assert ml.rms_error <= 1.25 * mt.rms_error, (ml.rms_error, mt.rms_error)
    sat_l, sat_t = la.saturated.any(axis=1).mean(), ts.saturated.any(axis=1).mean()
    assert sat_l <= 1.25 * sat_t, (sat_l, sat_t)
    assert la.r.min() < 1.0  # the robustness loop shrank the set


@pytest.mark.slow
def test_saturating_point_to_point_finishes_at_rest():
    """Exact model: sigma ends at s_f, the arm within 1e-3 rad of the goal, unsaturated, fast.

    Gains 200 / 20: with the paper's 70 / 3.5 static friction holds the arm 2e-3 rad off.
    """
    r = robot("citedi_2dof")
    ref = saturating_point_to_point()
    assert tsctl.simulate(tsctl.ComputedTorque(r, ref), duration=1.0).saturated.any()
    res = tsctl.simulate(LookaheadController(r, ref, gains=REPRODUCTION.P2P_GAINS))
    m = res.metrics()
    assert res.finished and res.sigma[-1] == ref.s_end
    assert np.abs(res.q[-1] - np.array([-1.0, 1.5])).max() <= 1e-3
    assert not res.saturated.any() and m.crossed_steps == 0
    assert m.optimum_ratio >= 0.9, m.optimum_ratio


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:joint .* left its range")  # the classical check run
@pytest.mark.parametrize("name", ["panda", "ur5"])
def test_torque_limited_circles_of_other_arms(name):
    """Panda and UR5 circles that the nominal timing makes torque-limited: unsaturated, on path.

    No command reaches the torque limits. Panda's torque-rate limit (1000 N·m/s) binds
    through the path itself where the torque its curvature needs at the run's speed
    changes faster than that: a clip there, in at most 0.5 % of the steps.
    """
    tight, ref = tight_circle(name)
    assert tsctl.simulate(tsctl.ComputedTorque(tight, ref), duration=2.0).saturated.any()
    res = tsctl.simulate(LookaheadController(tight, ref), duration=4.0)
    assert not (np.abs(res.u) > np.array(res.command_limit) * (1 + 1e-9)).any()
    clipped = np.zeros_like(res.saturated) if res.rate_limited is None else res.rate_limited
    np.testing.assert_array_equal(res.saturated, clipped)
    assert res.metrics().rate_limited_steps <= 0.005 * res.t.size, res.metrics()
    assert res.metrics().rms_error <= 0.005, res.metrics().rms_error


@pytest.mark.slow
def test_phase_plane_figure(paper_exact, tmp_path):
    """The phase-plane figure draws the viable sets and the run, modulo the period."""
    pytest.importorskip("matplotlib")
    from tsctl.plots import plot_phase_plane, viable_sets

    sets = viable_sets(robot("citedi_2dof"), paper_reference(), 0.95)
    assert list(sets) == ["viable set, μ = 1", "viable set, μ = 0.95"]
    assert np.all(sets["viable set, μ = 0.95"].x_max <= sets["viable set, μ = 1"].x_max)
    out = plot_phase_plane({"lookahead": paper_exact}, sets, tmp_path / "phase.png")
    assert out.stat().st_size > 10_000


@pytest.mark.slow
def test_velocity_limit_caps_the_joint_speeds():
    """With joint speed limits at half the free run's peak, the arm keeps to them (1 %)."""
    r = robot("panda")
    ref = circle_for(r, (1, 3), radius=0.4, speed=6.0)
    free = tsctl.simulate(LookaheadController(r, ref), duration=4.0)
    peak = np.abs(free.v).max(axis=0)
    v_max = np.where(peak > 0.05, 0.5 * peak, np.inf)
    res = tsctl.simulate(LookaheadController(r, ref, velocity_limit=v_max), duration=4.0)
    moving = np.isfinite(v_max)
    assert np.all(np.abs(res.v).max(axis=0)[moving] <= 1.01 * v_max[moving])
    assert not res.saturated.any() and res.metrics().rms_error < 0.005


@pytest.mark.slow
def test_result_files_keep_conflicts_and_the_optimum(paper_exact, tmp_path):
    """Saved and loaded, a look-ahead result keeps its conflict flags and optimum ratio."""
    npz, js = paper_exact.save(tmp_path / "lookahead.npz", metrics_window=3.0)
    back = tsctl.Result.load(npz)
    np.testing.assert_array_equal(back.conflict, paper_exact.conflict)
    assert back.optimum_mean_speed == paper_exact.optimum_mean_speed > 0
    assert back.metrics(3.0).optimum_ratio == paper_exact.metrics(3.0).optimum_ratio
    assert '"optimum_ratio"' in js.read_text() and '"conflict_steps": 0' in js.read_text()

"""TOPP-RA planning (tsctl.planning) and the planned-and-tracked baseline controller."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

import tsctl
from tsctl.control.toppra_tracking import ToppraTracking
from tsctl.exceptions import ConfigError, MissingExtra, PathError
from tsctl.paths import Circle, PointToPoint
from tsctl.planning import PlannedTiming, plan_toppra, planned_torques, torque_rows
from tsctl.robot.friction import Friction
from tsctl.timing import PaperTiming, RestToRest

pytest.importorskip("toppra")

FINE = 10  # samples per planner segment in the fine-grid checks


@pytest.fixture(scope="module")
def citedi() -> tsctl.Robot:
    return tsctl.load_robot("citedi_2dof")


@pytest.fixture(scope="module")
def panda() -> tsctl.Robot:
    return tsctl.load_robot("panda")


def _task(name: str, robot: tsctl.Robot):
    if name == "paper-circle":
        return Circle(), None
    if name == "paper-p2p":
        return PointToPoint((-1.0, 0.5), (1.5, -1.0)), 2.0
    return Circle(center=robot.q_initial, radius=0.4, speed=12.0, joints=(0, 2)), None


def _fine_times(timing: PlannedTiming) -> np.ndarray:
    """Return times over the first part and two cycles, FINE or more per segment."""
    step = np.min(np.diff(timing.lead.t)) / FINE
    if timing.cycle is not None:
        step = min(step, np.min(np.diff(timing.cycle.t)) / FINE)
    end = timing.lead.duration + 2 * (timing.cycle_time or 0.0)
    return np.arange(0.0, end + step, step)


@pytest.mark.parametrize("margin", [0.9, 1.0])
@pytest.mark.parametrize("case", ["paper-circle", "paper-p2p", "panda-circle"])
def test_planned_torque_within_limits_on_fine_grid(case, margin, citedi, panda):
    """With the exact model, RNEA + friction along the plan stays within mu*K*u_max.

    Checked at ten times per planner segment (between toppra's grid points too), with
    a 0.2 % allowance for the curvature of the path inside one segment; and a plan is
    time-optimal, so some joint reaches 99 % of its margin-limited torque.
    """
    robot = panda if case == "panda-circle" else citedi
    path, s_end = _task(case, robot)
    plan = plan_toppra(robot, path, 1.0, s_end, margin=margin)
    t = _fine_times(plan.timing)
    tau = planned_torques(robot, path, plan.timing, t)
    ratio = np.abs(tau) / (margin * robot.torque_limit)
    worst = np.unravel_index(np.argmax(ratio), ratio.shape)
    assert ratio.max() <= 1.002, (
        f"{case}, margin {margin}: |tau|/limit = {ratio.max():.5f} on joint {worst[1]} at "
        f"t = {t[worst[0]]:.4f} s")
    assert ratio.max() >= 0.99, f"{case}: the plan never uses its limits ({ratio.max():.3f})"
    if margin < 1.0:
        assert np.all(np.abs(tau) < robot.torque_limit), f"{case}: a true limit is exceeded"


def test_margin_scales_speed_by_its_square_root(citedi):
    """Without gravity and friction tau is homogeneous in (s_ddot, s_dot^2): s_dot ~ sqrt(mu)."""
    robot = citedi.replace(friction=Friction.zero(2))
    full = plan_toppra(robot, Circle(), 1.0, margin=1.0)
    half = plan_toppra(robot, Circle(), 1.0, margin=0.5)
    assert half.mean_speed / full.mean_speed == pytest.approx(math.sqrt(0.5), rel=1e-4)


def test_finite_plan_starts_and_ends_at_rest_and_matches_finite_differences(citedi):
    """A finite plan goes from s0 to s_f at rest; its s_dot and s_ddot are derivatives of s."""
    path, s_end = _task("paper-p2p", citedi)
    timing = plan_toppra(citedi, path, 1.0, s_end).timing
    assert timing.evaluate(0.0)[:2] == (1.0, 0.0)
    assert timing.evaluate(timing.t_end) == (2.0, 0.0, 0.0)
    h = 1e-6
    for t in np.linspace(0.01, timing.t_end - 0.01, 37):
        s_lo, sd_lo, _ = timing.evaluate(t - h)
        s_hi, sd_hi, _ = timing.evaluate(t + h)
        _, sd, sdd = timing.evaluate(t)
        assert (s_hi - s_lo) / (2 * h) == pytest.approx(sd, abs=1e-6), f"s_dot at t = {t}"
        knot = np.min(np.abs(timing.lead.t - t)) < 2 * h  # s_ddot jumps at grid points
        if not knot:
            assert (sd_hi - sd_lo) / (2 * h) == pytest.approx(sdd, abs=1e-5), f"at t = {t}"


def test_periodic_plan_repeats_its_cycle(citedi):
    """After the first part the planned circle repeats one lap: s gains 2*pi/v0 per cycle."""
    timing = plan_toppra(citedi, Circle(), 1.0).timing
    period, lap = 2 * math.pi / 7.5, timing.cycle_time
    for t in timing.lead.duration + np.array([0.0, 0.123, 0.5, 0.77]):
        s0, sd0, _ = timing.evaluate(t)
        s1, sd1, _ = timing.evaluate(t + 3 * lap)
        assert s1 - s0 == pytest.approx(3 * period, abs=1e-9)
        assert sd1 == pytest.approx(sd0, abs=1e-9)
    assert timing.cycle_mean_speed == pytest.approx(period / lap)


def test_coulomb_rows_take_both_signs_where_joint_velocity_reverses(citedi):
    """Where dq_d/ds changes sign, the upper row carries +f_c+ and the lower row -f_c-."""
    path = Circle()  # joint 0 velocity -r v0 sin(v0 (s - 1)) reverses at s = 1
    grid = np.linspace(0.9, 1.1, 21)  # grid point 10 is s = 1
    limit = citedi.torque_limit
    _, _, c, g = torque_rows(citedi, path, grid, limit)
    fc = citedi.friction
    assert c[10, 0] == pytest.approx(fc.coulomb_positive[0])  # g = 0: horizontal arm
    assert c[10, 2] == pytest.approx(-fc.coulomb_negative[0])
    assert c[15, 0] == c[15, 2] == pytest.approx(-fc.coulomb_negative[0])  # q1_dot < 0
    assert c[5, 0] == c[5, 2] == pytest.approx(fc.coulomb_positive[0])  # q1_dot > 0
    np.testing.assert_allclose(g, np.concatenate((limit, limit)))


def test_viscous_rows_bound_the_exact_torque(citedi):
    """The tangent rows bound a u + b x + c + F_v q_d' sqrt(x) from the side of each limit."""
    rng = np.random.default_rng(7)
    path, grid = Circle(), np.linspace(1.0, 2.0, 41)
    x_hat = rng.uniform(0.0, 2.0, grid.size)
    a, b, c, _ = torque_rows(citedi, path, grid, citedi.torque_limit, x_hat)
    a0, b0, c0, _ = torque_rows(citedi, path, grid, citedi.torque_limit, None)
    viscous = citedi.friction.viscous * path.derivatives(grid)[1]
    n = citedi.dof
    for _ in range(50):
        u, x = rng.uniform(-5, 5), rng.uniform(0, 3)
        exact_up = a0[:, :n] * u + b0[:, :n] * x + c0[:, :n] + viscous * math.sqrt(x)
        exact_lo = a0[:, n:] * u + b0[:, n:] * x + c0[:, n:] + viscous * math.sqrt(x)
        assert np.all(a[:, :n] * u + b[:, :n] * x + c[:, :n] >= exact_up - 1e-12)
        assert np.all(a[:, n:] * u + b[:, n:] * x + c[:, n:] <= exact_lo + 1e-12)


def test_tracking_the_plan_with_the_exact_model_stays_unsaturated(citedi):
    """ToppraTracking on the exact plant: no saturation, error < 1e-2 rad, same Result fields.

    The command stays within 1 % of the planned 90 % of u_max (the feedback, with the
    paper's gains, adds the rest).
    """
    ref = tsctl.Reference(Circle(), PaperTiming())
    ctl = ToppraTracking(citedi, ref, gains=tsctl.TrackingGains())
    res = tsctl.simulate(ctl, duration=3.0)
    m = res.metrics()
    assert ctl.name == res.controller == "toppra"
    assert ctl.planning_time > 0 and ctl.task is ref
    assert not res.saturated.any()
    assert m.max_error < 1e-2, f"max error {m.max_error:.3g} rad"
    assert max(m.max_abs_u) <= 0.9 * 2.0 * 1.01
    other = tsctl.simulate(tsctl.ComputedTorque(citedi, ref), duration=0.01)
    assert other.metrics().to_dict().keys() == m.to_dict().keys()


def test_tracking_a_finite_plan_finishes_at_the_planned_time(citedi):
    """On a point-to-point task sigma reaches s_f at the plan's t_f and the arm settles there."""
    path, _ = _task("paper-p2p", citedi)
    ctl = ToppraTracking(citedi, tsctl.Reference(path, RestToRest(1.0, 2.0, 1.0)))
    res = tsctl.simulate(ctl)
    m = res.metrics()
    assert res.finished
    assert m.finish_time == pytest.approx(ctl.plan.duration, abs=2e-3)
    assert np.linalg.norm(res.q[-1] - path.q_goal) < 1e-2


def test_bad_inputs_raise_tsctl_errors(citedi):
    """Bad margin, segments or path joint count: ConfigError; a weak limit: PathError."""
    with pytest.raises(ConfigError, match="margin"):
        plan_toppra(citedi, Circle(), 1.0, margin=1.5)
    with pytest.raises(ConfigError, match="path has 3 joints but citedi_2dof controls 2"):
        plan_toppra(citedi, Circle(center=np.zeros(3), joints=(0, 1)), 1.0)
    with pytest.raises(ConfigError, match="segments"):
        plan_toppra(citedi, Circle(), 1.0, segments=2)
    weak = citedi.replace(command_limit=np.array([0.01, 2.0]))  # below Coulomb f_c+
    with pytest.raises(PathError, match="TOPP-RA"):
        plan_toppra(weak, Circle(), 1.0)


def test_missing_toppra_names_the_extra(citedi, monkeypatch):
    """Without toppra installed, planning raises MissingExtra naming the 'toppra' extra."""
    monkeypatch.setitem(sys.modules, "toppra", None)
    with pytest.raises(MissingExtra, match=r"tsctl\[toppra\]"):
        plan_toppra(citedi, Circle(), 1.0)


@pytest.mark.parametrize("move", [1e-2, 1e-4, 1e-6])
def test_a_tiny_move_is_planned_at_its_bang_bang_time(citedi, move):
    """A move of `move` rad of joint 1 takes 2 sqrt(d / a_max), as bang-bang says.

    Without friction, on the horizontal arm (g = 0), along a straight joint-space line
    from q = 0 (q2 stays 0, so M is constant and the velocity terms are of order d),
    the fastest motion accelerates at a_max = min_i mu tau_i / |M_i1| half way and
    brakes the other half. With friction and the joint speed limits the plan is
    feasible too, within 0.1 % of that time.
    """
    import pinocchio as pin

    bare = citedi.replace(friction=Friction.zero(2))
    M = pin.crba(bare.model, bare.model.createData(), np.zeros(2))
    a_max = min(0.9 * bare.torque_limit[i] / abs(M[i, 0]) for i in range(2))
    path = PointToPoint((0.0, 0.0), (move, 0.0))
    plan = plan_toppra(bare, path, 1.0, 2.0)
    assert plan.duration == pytest.approx(2.0 * math.sqrt(move / a_max), rel=1e-3)
    full = plan_toppra(citedi, path, 1.0, 2.0, velocity_limit=True)
    tau = planned_torques(citedi, path, full.timing, np.linspace(0.0, full.duration, 2001))
    assert np.max(np.abs(tau) / (0.9 * citedi.torque_limit)) <= 1.002
    assert full.duration == pytest.approx(2.0 * math.sqrt(move / a_max), rel=2e-3)


def test_a_planner_that_finds_no_timing_fails_that_controller_only(tmp_path, capsys):
    """TOPP-RA's failure is one controller's failure: the others run and keep their files."""
    import json

    from tsctl.cli import main

    out = tmp_path / "o"
    code = main(["run", "--controller", "classical,toppra", "--toppra-margin", "1e-300",
                 "--duration", "0.5", "--no-figures", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 1, captured.err
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["controllers"]) == ["classical"]
    assert "TOPP-RA" in summary["failed"]["toppra"]
    assert (out / "classical.npz").is_file() and not (out / "toppra.npz").exists()
    assert "FAILED: toppra" in captured.out

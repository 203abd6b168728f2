"""Joint speed limits in the time-scaling bounds, the TOPP-RA baseline and the metrics."""

from __future__ import annotations

import numpy as np
import pytest

import tsctl
from tsctl.control.scaling_bounds import limit_by_velocity, velocity_scaling_bounds
from tsctl.exceptions import ConfigError
from tsctl.paths import Circle
from tsctl.robot.limits import resolve_velocity_limit
from tsctl.robot.presets import PRESET_NAMES
from tsctl.timing import PaperTiming

DURATION = 4.0  # [s]


@pytest.fixture(scope="module")
def panda() -> tsctl.Robot:
    """Panda without its torque-rate limit: the speed limits alone.

    The rate limit has its own tests (test_controllers.py); with it, the time-scaling run
    without speed limits below, at 2.7x the limits, leaves the path and diverges.
    """
    return tsctl.load_robot("panda").replace(torque_rate_limit=None)


@pytest.fixture(scope="module")
def fast_circle(panda: tsctl.Robot) -> tsctl.Reference:
    """Shoulder and elbow circle whose nominal timing needs 2.7x Panda's 2.175 rad/s."""
    path = Circle(center=panda.q_initial, radius=0.4, speed=12.0, joints=(1, 3))
    return tsctl.Reference(path, PaperTiming())


@pytest.fixture(scope="module")
def runs(panda: tsctl.Robot, fast_circle: tsctl.Reference) -> dict[str, tsctl.Result]:
    from tsctl.control import LookaheadController

    out = {str(limit): tsctl.simulate(
        tsctl.TimeScalingController(panda, fast_circle, velocity_limit=limit),
        duration=DURATION) for limit in (None, True)}
    out["lookahead"] = tsctl.simulate(
        LookaheadController(panda, fast_circle, velocity_limit=panda.velocity_limit),
        duration=DURATION)
    return out


def next_path_speed(c_ddot: float, s: float, s_dot: float, s_ddot: float, c: float,
                    c_dot: float, dt: float) -> float:
    """σ̇ one period ahead, from (22)-(23) with c̈ held and s of constant s̈."""
    c_next = c + dt * c_dot + 0.5 * dt * dt * c_ddot
    c_dot_next = c_dot + dt * c_ddot
    s_next = s + dt * s_dot + 0.5 * dt * dt * s_ddot
    return c_dot_next * s_next + c_next * (s_dot + dt * s_ddot)


def test_velocity_bounds_put_the_next_speed_on_the_limit() -> None:
    """At c̈ = hi (lo) the next step's |q_d' σ̇| equals v_max of the tightest joint."""
    rng = np.random.default_rng(1)
    for _ in range(50):
        dqd = rng.normal(size=3)
        v_max = rng.uniform(0.5, 3.0, size=3)
        s, s_dot, s_ddot = rng.uniform(0.5, 5), rng.uniform(0, 2), rng.normal()
        c, c_dot, dt = rng.uniform(0.5, 1.2), rng.normal(0, 0.2), 1e-3
        lo, hi = velocity_scaling_bounds(dqd, v_max, s, s_dot, s_ddot, c, c_dot, dt)
        w = np.min(v_max / np.abs(dqd))
        assert next_path_speed(hi, s, s_dot, s_ddot, c, c_dot, dt) == pytest.approx(w)
        assert next_path_speed(lo, s, s_dot, s_ddot, c, c_dot, dt) == pytest.approx(-w)


def test_unlimited_joints_leave_the_bounds_open() -> None:
    lo, hi = velocity_scaling_bounds(np.array([1.0, 0.0]), np.array([np.inf, 2.0]),
                                     1.0, 1.0, 0.0, 1.0, 0.0, 1e-3)
    assert (lo, hi) == (-np.inf, np.inf)


@pytest.mark.parametrize("torque, speed, expected", [
    ((-5.0, 5.0), (-np.inf, np.inf), (-5.0, 5.0)),  # inactive: unchanged
    ((-5.0, 5.0), (-2.0, 3.0), (-2.0, 3.0)),  # intersection
    ((-5.0, 5.0), (-9.0, -7.0), (-5.0, -5.0)),  # braking short of the limit: hardest braking
    ((-5.0, 5.0), (7.0, 9.0), (5.0, 5.0)),  # torque cannot reach it: the torque bound
    ((3.0, 1.0), (-np.inf, np.inf), (3.0, 1.0)),  # crossed torque bounds stay crossed
])
def test_torque_limits_win_over_speed_limits(torque, speed, expected) -> None:  # type: ignore[no-untyped-def]
    assert limit_by_velocity(*torque, *speed) == expected


def test_limits_that_never_bind_change_nothing() -> None:
    """On the paper's arm (20 rad/s in its URDF) enforcing the limits is bit-identical."""
    arm = tsctl.load_robot("citedi_2dof")
    ref = tsctl.Reference(Circle(), PaperTiming())
    a = tsctl.simulate(tsctl.TimeScalingController(arm, ref), duration=1.0)
    b = tsctl.simulate(tsctl.TimeScalingController(arm, ref, velocity_limit=True), duration=1.0)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.c_ddot_max, b.c_ddot_max)


def test_time_scaling_keeps_panda_within_its_speed_limits(runs) -> None:  # type: ignore[no-untyped-def]
    """Unlimited, the circle reaches > 2x the limit; limited, max |q̇_i|/v_max,i <= 1.01."""
    free, limited = runs["None"].metrics(), runs["True"].metrics()
    assert free.max_velocity_ratio > 2.0
    assert limited.max_velocity_ratio <= 1.01
    assert limited.progress > 0.2  # it still moves along the path


def test_lookahead_keeps_panda_within_its_speed_limits(runs) -> None:  # type: ignore[no-untyped-def]
    """The look-ahead controller with the speed-capped viable set: max ratio <= 1.01."""
    m = runs["lookahead"].metrics()
    assert m.max_velocity_ratio <= 1.01
    assert m.progress > 0.2


@pytest.mark.slow
def test_toppra_baseline_plans_within_the_speed_limits(panda, fast_circle) -> None:  # type: ignore[no-untyped-def]
    """The planned timing keeps |q_d'(s) ṡ| <= v_max (1 % between grid points).

    Tracking it adds the tracking error's speed: the closed loop reached 1.016 x the limit
    when this was written (the plan keeps no speed margin).
    """
    from tsctl.control.toppra_tracking import ToppraTracking

    controller = ToppraTracking(panda, fast_circle, velocity_limit=True, segments=100)
    timing, path = controller.plan.timing, fast_circle.path
    worst = 0.0
    for t in np.linspace(0.0, 3.0, 3001):
        s, s_dot, _ = timing.evaluate(float(t))
        worst = max(worst, float(np.max(np.abs(path.evaluate(s)[1] * s_dot)
                                        / panda.velocity_limit)))
    assert 0.9 < worst <= 1.01


def test_metrics_report_speed_and_range(runs, panda) -> None:  # type: ignore[no-untyped-def]
    """max_velocity_ratio is max |q̇|/v_max; a default path stays in the joint range."""
    res = runs["True"]
    expected = np.max(np.abs(res.v).max(axis=0) / panda.velocity_limit)
    assert res.metrics().max_velocity_ratio == pytest.approx(expected)
    assert max(res.metrics().position_excess) == 0.0
    assert res.position_limit_messages() == []


def test_leaving_the_range_warns(panda, fast_circle) -> None:  # type: ignore[no-untyped-def]
    """A joint pushed outside its URDF range gives a PositionLimitWarning naming it."""
    lower, upper = panda.position_limits
    narrow = panda.model.copy()
    narrow.upperPositionLimit[3] = panda.q_initial[3] + 0.1  # the circle goes 0.4 past it
    robot = panda.replace(model=narrow)
    with pytest.warns(tsctl.exceptions.PositionLimitWarning, match="panda_joint4"):
        res = tsctl.simulate(tsctl.ComputedTorque(robot, fast_circle), duration=0.5)
    assert res.metrics().position_excess[3] > 0.1


@pytest.mark.parametrize("spec", [0.0, -1.0, [1.0, 2.0], "fast"])
def test_bad_velocity_limit_is_a_one_line_error(panda, spec) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ConfigError) as info:
        resolve_velocity_limit(panda, spec)
    assert "\n" not in str(info.value)


def test_sidecar_and_load_override(panda) -> None:  # type: ignore[no-untyped-def]
    """load_robot(velocity_limits=...) overrides the URDF; a bad one is a one-line error."""
    slow = tsctl.load_robot("panda", velocity_limits={"panda_joint2": 1.0})
    assert slow.velocity_limit[1] == 1.0 and slow.velocity_limit[0] == panda.velocity_limit[0]
    with pytest.raises(tsctl.exceptions.TsctlError):
        tsctl.load_robot("panda", velocity_limits=-1.0)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(PRESET_NAMES))
@pytest.mark.parametrize("kind", ["circle", "point-to-point"])
def test_default_paths_stay_inside_the_joint_range(name: str, kind: str) -> None:
    """The default circle and move of every shipped robot keep q_d(s) inside the URDF range."""
    from tsctl.scenario.build import build_reference
    from tsctl.scenario.defaults import resolve
    from tsctl.scenario.spec import PathSpec, RobotSpec, Scenario

    robot = tsctl.load_robot(name)
    scenario = resolve(Scenario(robot=RobotSpec(name), path=PathSpec(kind)), robot)
    reference = build_reference(scenario, robot)
    path, s0 = reference.path, reference.timing.s_start
    end = reference.s_end if np.isfinite(reference.s_end) else s0 + 2 * np.pi / path.speed
    q = path.derivatives(np.linspace(s0, end, 721))[0]
    lower, upper = robot.position_limits
    assert np.all(q >= lower - 1e-12) and np.all(q <= upper + 1e-12), name


def test_limits_survive_save_and_load(runs, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """velocity_limit and position_limits (infinite entries too) round-trip through .npz."""
    import dataclasses

    res = runs["True"]
    lower, upper = res.position_limits
    res = dataclasses.replace(res, position_limits=((-np.inf,) + lower[1:],
                                                    upper[:-1] + (np.inf,)))
    back = tsctl.Result.load(res.save(tmp_path / "run")[0])
    assert back.velocity_limit == res.velocity_limit
    assert back.position_limits == res.position_limits
    assert back.metrics().max_velocity_ratio == res.metrics().max_velocity_ratio


# Scenario runs (tsctl run): the limits are kept by default --------------------------------

SCENARIO_DURATION = 1.6  # [s]: the paper's timing reaches its final speed at 1 s


@pytest.fixture(scope="module")
def panda_scenario_runs() -> dict[str, dict[str, tsctl.Result]]:
    """Panda's default circle (nominal speeds 2.2x its limits), limits on and off.

    On (the default) and off on the exact plant (``--plant-mass-scale 1``), and on on
    the default +20 % plant. The classical run, the torque-only reference, is made
    without Panda's torque-rate limit: clipped to 1000 N·m/s, its saturating computed
    torque diverges on this circle (wrist joint 6 past the simulator's 50 rad/s bound).
    """
    from tsctl.scenario import Scenario, apply_overrides, run_scenario

    default = apply_overrides(Scenario.paper(), {
        "robot.spec": "panda", "run.duration": SCENARIO_DURATION,
        "run.controllers": ["time-scaling", "lookahead"]})
    assert default.velocity_limits  # the default
    exact = apply_overrides(default, {"model_error.mass_scale": 1.0})
    off = apply_overrides(exact, {"run.velocity_limits": False,
                                  "run.controllers": ["time-scaling"]})
    classical = apply_overrides(exact, {"run.controllers": ["classical"],
                                        "robot.torque_rate_limit": 1e9})  # none reached
    return {"on": {**run_scenario(classical), **run_scenario(exact)}, "off": run_scenario(off),
            "default": run_scenario(default)}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["time-scaling", "lookahead"])
def test_default_scenario_keeps_panda_within_its_speed_limits(panda_scenario_runs,
                                                              name: str) -> None:
    """Run as ``tsctl run --robot panda --plant-mass-scale 1``: max |q̇_i|/v_max,i <= 1.01.

    With the default plant (+20 % masses) and the paper's gains (41)-(42) the reference
    keeps the limits (max |q_d' σ̇|/v_max <= 1.01), but the tracking error adds to the
    speed of the arm: 1.38 (time-scaling) when this was written (docs/simulation.md).
    """
    m = panda_scenario_runs["on"][name].metrics()
    assert m.max_velocity_ratio <= 1.01, (name, m.max_velocity_ratio)
    assert m.progress > 0.2, name
    res = panda_scenario_runs["default"][name]
    reference = np.max(np.abs(res.v_ref) / np.array(res.velocity_limit))
    assert reference <= 1.01, (name, reference)
    assert res.metrics().max_velocity_ratio < 1.6, name  # unlimited: 2.2


@pytest.mark.slow
def test_no_velocity_limits_turns_them_off(panda_scenario_runs) -> None:
    """run.velocity_limits = false: the time-scaling law is the paper's, past the limits."""
    on = panda_scenario_runs["on"]["time-scaling"]
    off = panda_scenario_runs["off"]["time-scaling"]
    assert off.metrics().max_velocity_ratio > 1.5
    assert on.metrics().max_velocity_ratio <= 1.01
    assert panda_scenario_runs["on"]["classical"].metrics().max_velocity_ratio > 1.5


@pytest.mark.slow
def test_the_optimum_keeps_the_limits_the_controller_keeps(panda_scenario_runs) -> None:
    """optimum_ratio compares with the optimum under the controller's own limits.

    The classical controller keeps none: its optimum is the torque-only one, faster than
    the speed-limited optimum of the time-scaling and look-ahead runs; the time-scaling
    run without limits has the torque-only optimum too.
    """
    on, off = panda_scenario_runs["on"], panda_scenario_runs["off"]
    torque_only = on["classical"].optimum_mean_speed
    assert off["time-scaling"].optimum_mean_speed == torque_only
    for name in ("time-scaling", "lookahead"):
        assert on[name].optimum_mean_speed < 0.9 * torque_only, name
    assert on["time-scaling"].optimum_mean_speed == on["lookahead"].optimum_mean_speed


def test_optimum_with_speed_limits_is_no_faster(panda, fast_circle) -> None:  # type: ignore[no-untyped-def]
    """time_optimum with v_max: mean speed <= the torque-only optimum (here 0.52 of it)."""
    from tsctl.planning.viable import time_optimum

    args = (panda, fast_circle.path, fast_circle.timing.s_start)
    free, _ = time_optimum(*args)
    limited, _ = time_optimum(*args, velocity_limit=panda.velocity_limit)
    assert 0.0 < limited < 0.6 * free
    loose, _ = time_optimum(*args, velocity_limit=100.0 * panda.velocity_limit)
    assert loose == free  # limits that never bind change nothing


def test_controllers_expose_the_limits_they_keep(panda, fast_circle) -> None:  # type: ignore[no-untyped-def]
    """Controller.velocity_limit: None for classical, the robot's with velocity_limit=True."""
    assert tsctl.ComputedTorque(panda, fast_circle).velocity_limit is None
    assert tsctl.TimeScalingController(panda, fast_circle).velocity_limit is None
    limited = tsctl.TimeScalingController(panda, fast_circle, velocity_limit=True)
    assert np.array_equal(limited.velocity_limit, panda.velocity_limit)


def test_scenario_key_and_option() -> None:
    """run.velocity_limits defaults to true, is written only when false; --no-velocity-limits."""
    from tsctl.cli import build_parser
    from tsctl.scenario import Scenario, from_dict

    assert Scenario().velocity_limits and Scenario.paper().velocity_limits
    assert "velocity_limits" not in Scenario.paper().to_dict()["run"]
    off = Scenario.paper().replace(velocity_limits=False)
    assert off.to_dict()["run"]["velocity_limits"] is False
    assert from_dict(off.to_dict()) == off
    args = build_parser().parse_args(["run", "--no-velocity-limits"])
    assert getattr(args, "run.velocity_limits") is False
    assert not hasattr(build_parser().parse_args(["run"]), "run.velocity_limits")


def test_paper_scenario_is_unchanged_by_its_limits() -> None:
    """The paper's arm (20 rad/s limits that never bind): limits on or off, bit-identical."""
    from tsctl.scenario import Scenario, apply_overrides, run_scenario

    on = apply_overrides(Scenario.paper(), {"run.duration": 1.0})
    off = on.replace(velocity_limits=False)
    a, b = run_scenario(on), run_scenario(off)
    for name in on.controllers:
        assert np.array_equal(a[name].q, b[name].q), name
        assert np.array_equal(a[name].u, b[name].u), name
        assert a[name].optimum_mean_speed == b[name].optimum_mean_speed, name

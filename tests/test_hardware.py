"""tsctl.hardware: the 1 kHz libfranka loop, against franky-sim and on its own.

The tests marked ``slow`` drive franky-sim (tests/franky.py), a MuJoCo FR3 behind
libfranka's protocol, through the real pylibfranka client, on 127.0.0.1 only; they are
skipped, saying why, where pylibfranka or franky-sim cannot be installed. The loop's
statistics are printed (``pytest -s``), never asserted.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from franky import HOST, franky_server, machine_lock, need_franka, port_open

import tsctl
from benchmarks.robot_loop import GOAL, Q0, scenario_data
from tsctl.cli import main
from tsctl.control import ComputedTorque, LookaheadController, TimeScalingController
from tsctl.exceptions import ConfigError, MissingExtra, StartRefused
from tsctl.hardware import ARMS, LoopOptions, arm_limits, check_scenario, check_start
from tsctl.hardware.kernels import first_outside, shape_command
from tsctl.hardware.limits import START_TOLERANCE
from tsctl.hardware.record import loop_statistics
from tsctl.paths import Circle, PointToPoint
from tsctl.result import Result
from tsctl.scenario import Scenario, apply_overrides, from_dict, load_estimate
from tsctl.simulation import Simulator
from tsctl.timing import Braked, PaperTiming, RestToRest

FRANKA_TAU = np.array([87.0] * 4 + [12.0] * 3)  # [N·m]
RATE = 1000.0  # [N·m/s] Franka's torque-rate limit
CONTROLLERS = ["classical", "time-scaling", "lookahead"]
TSCTL = [sys.executable, "-m", "tsctl"]


def scenario_file(folder: Path, kind: str, **run: object) -> Path:
    """The robot scenario ``kind`` (benchmarks.robot_loop.scenario_data) as a file."""
    file = folder / f"{kind}.toml"
    file.write_text(from_dict(scenario_data(kind, **run)).to_toml())
    return file


def load_run(folder: Path) -> dict[str, Result]:
    """The results of a folder by controller name, approaches left out."""
    names = json.loads((folder / "summary.json").read_text())["controllers"]
    return {n: Result.load(folder / f"{n}.npz") for n in names if not n.startswith("approach")}


def report(name: str, result: Result) -> None:
    """Print the loop statistics of a run (reported, not asserted)."""
    loop = result.info["loop"]
    print(f"\n{name}: period ms {loop['period_ms']}, compute ms {loop['compute_ms']}, "
          f"missed {loop['missed_periods']}, late {loop['late_steps']}, steps {loop['steps']}")


def check_commands(name: str, result: Result) -> None:
    """The commands sent stayed within 87/12 N·m and changed at most 1000 N·m/s."""
    sent = result.hardware["tau_sent"]
    assert np.all(np.abs(sent) <= FRANKA_TAU), f"{name}: a command beyond 87/12 N·m"
    step = np.abs(np.diff(sent, axis=0)).max()
    assert step <= RATE / result.rate * (1 + 1e-9), f"{name}: |dtau| = {step} N·m in one period"
    echoed = result.u_applied - result.hardware["gravity"]  # the arm's own tau_J_d
    assert np.all(np.abs(echoed[:-1]) <= FRANKA_TAU + 1e-3), f"{name}: the arm applied more"


@pytest.mark.slow
def test_slow_move_reaches_its_goal_with_every_controller(tmp_path: Path) -> None:
    """A slow move completes under classical, time-scaling and lookahead, within the limits.

    No ControlException, every command within 87/12 N·m and 1 N·m per period, the goal
    reached within the simulated run's final error plus the start tolerance (the band
    the arm's static friction leaves, which the approach is held to), and the folder
    replays.
    """
    file = scenario_file(tmp_path, "move")
    sim = tmp_path / "sim"
    assert main(["run", str(file), "--simulate", "--out", str(sim), "-q", "--no-figures"]) == 0
    simulated = load_run(sim)
    out = tmp_path / "robot"
    with franky_server():
        assert main(["run", str(file), "--out", str(out), "-q"]) == 0
    results = load_run(out)
    assert list(results) == CONTROLLERS
    for name, result in results.items():
        report(name, result)
        assert result.info["stop"]["kind"] == "done" and result.finished, name
        check_commands(name, result)
        tolerance = np.abs(simulated[name].q[-1] - GOAL).max() + START_TOLERANCE
        error = np.abs(result.q[-1] - GOAL).max()
        print(f"{name}: goal error {error:.4g} rad (tolerance {tolerance:.4g})")
        assert error < tolerance, f"{name} ended {error:.4g} rad from its goal"
    html = tmp_path / "robot.html"
    assert main(["play", str(out), "--html", str(html), "--no-page-check", "-q"]) == 0
    assert html.stat().st_size > 10_000 and (out / "figures" / "errors.png").is_file()


@pytest.mark.slow
def test_torque_limited_circle_with_every_controller(tmp_path: Path) -> None:
    """A circle at the scenario's torque limits completes under all three controllers.

    The classical controller saturates on it; the time-scaling and look-ahead ones slow
    the path down instead (c < 1) and saturate less. Every command stays within
    87/12 N·m and 1 N·m per period, and each run stops on its path at rest.
    """
    file = scenario_file(tmp_path, "circle")
    out = tmp_path / "robot"
    with franky_server():
        assert main(["run", str(file), "--out", str(out), "-q", "--no-figures"]) == 0
    results = load_run(out)
    sat = {}
    for name, result in results.items():
        report(name, result)
        stop = result.info["stop"]
        assert stop["kind"] == "end" and stop["how"] == "path", (name, stop)
        check_commands(name, result)
        assert np.abs(result.v[-1]).max() < 0.05, f"{name} still moves at the end"
        sat[name] = max(result.metrics().saturation_fraction)
    print(f"\nsaturated fraction: {sat}")
    assert sat["classical"] > 0.05
    for name in ("time-scaling", "lookahead"):
        assert sat[name] < sat["classical"] and results[name].c.min() < 0.99, name
    assert Result.load(out / "lookahead.npz").hardware["tau_sent"].shape[1] == 7


def _start(cmd: list[str]) -> subprocess.Popen[str]:
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})


def _wait_running(proc: subprocess.Popen[str], timeout: float = 90.0) -> list[str]:
    """Read stderr until the run of a controller has started; return the lines read."""
    assert proc.stderr is not None
    lines, started = [], time.monotonic()
    while time.monotonic() - started < timeout:
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        if "running time-scaling" in line:
            return lines
    proc.kill()
    raise AssertionError("the run did not start:\n" + "".join(lines))


@pytest.mark.slow
def test_ctrl_c_brings_the_arm_to_rest_on_its_path_and_keeps_the_steps(tmp_path: Path) -> None:
    """SIGINT to ``tsctl run --robot-host``: the arm brakes on its path, the steps are on disk.

    Exit code 130, one line on stderr naming the folder; the result says it was
    interrupted and stopped on its path, with the arm at rest within the stop time.
    """
    file = scenario_file(tmp_path, "circle", controllers=["time-scaling"], duration=30.0)
    out = tmp_path / "robot"
    with franky_server():
        proc = _start(TSCTL + ["run", str(file), "--out", str(out), "-v", "--no-figures"])
        _wait_running(proc)
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    last = [x for x in stderr.splitlines() if not x.startswith("tsctl: info")]
    assert len(last) == 1 and "interrupted (Ctrl-C)" in last[0] and str(out) in last[0], stderr
    result = Result.load(out / "time-scaling.npz")
    stop = result.info["stop"]
    assert stop["kind"] == "interrupted" and stop["how"] == "path"
    assert result.t[-1] - stop["time"] < 0.5 + LoopOptions().rest_timeout
    assert np.abs(result.v[-1]).max() < 0.05 and abs(result.sigma_dot[-1]) < 0.05
    check_commands("time-scaling", result)
    report("interrupted", result)


@pytest.mark.slow
def test_a_killed_server_ends_the_run_with_its_steps_on_disk(tmp_path: Path) -> None:
    """A robot that goes away mid-run: a one-line error, exit 1, the steps kept."""
    file = scenario_file(tmp_path, "circle", controllers=["time-scaling"], duration=30.0)
    out = tmp_path / "robot"
    with franky_server() as server:
        proc = _start(TSCTL + ["run", str(file), "--out", str(out), "-v", "--no-figures"])
        _wait_running(proc)
        time.sleep(1.0)
        server.kill()
        stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 1, stderr
    last = [x for x in stderr.splitlines() if not x.startswith("tsctl: info")]
    assert len(last) == 1 and "connection to the robot" in last[0] and "lost" in last[0], stderr
    result = Result.load(out / "time-scaling.npz")
    assert result.info["stop"]["kind"] == "network" and result.t.size > 100


def _away(folder: Path, approach: bool) -> Path:
    """The move backwards: it starts at GOAL, 0.3 rad from where franky-sim starts the arm."""
    data = tsctl.scenario.from_toml(scenario_file(folder, "move")).to_dict()
    data["hardware"]["approach"] = approach
    data["run"]["controllers"] = ["time-scaling"]
    data["path"]["start"], data["path"]["goal"] = GOAL, Q0
    file = folder / f"away-{approach}.toml"
    file.write_text(from_dict(data).to_toml())
    return file


class _Preempting(ComputedTorque):
    """The classical controller; at t = 0.5 s it calls the robot's own stop, as Desk would."""

    arm: object = None

    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        if abs(t - 0.5) < 1e-9:
            self.arm.robot.stop()  # type: ignore[attr-defined]
        return super().step(t, q, v)


@pytest.mark.slow
def test_a_control_exception_ends_the_run_with_its_steps() -> None:
    """A ControlException of libfranka mid-run ("Move command preempted"): the steps are kept.

    The result says the robot stopped the motion, with libfranka's message, and ends at
    the step the exception came after; nothing is sent afterwards.
    """
    from tsctl.hardware import connect, run_on_robot

    model = load_estimate(from_dict(scenario_data("move")))
    reference = tsctl.Reference(PointToPoint(Q0, GOAL), RestToRest(1.0, 2.0, 1.5))
    controller = _Preempting(model, reference, tsctl.TrackingGains(400.0, 40.0))
    with franky_server():
        arm = connect(HOST, "ignore")
        controller.arm = arm
        try:
            result = run_on_robot(controller, arm)
        finally:
            arm.close()
    stop = result.info["stop"]
    assert stop["kind"] == "control" and "preempted" in stop["message"], stop
    assert stop["how"] == "robot" and 400 < result.t.size < 600, (stop, result.t.size)
    check_commands("preempted", result)


class _Stalling(ComputedTorque):
    """The classical controller; its step at t = 0.3 s takes 60 ms (a stalled loop)."""

    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        if abs(t - 0.3) < 1e-9:
            time.sleep(0.06)
        return super().step(t, q, v)


@pytest.mark.slow
def test_missed_periods_stop_the_run_on_its_path() -> None:
    """A 60 ms stall (about 60 missed periods, limit 20): the run brakes on its path to rest."""
    from tsctl.hardware import connect, run_on_robot

    model = load_estimate(from_dict(scenario_data("move")))
    reference = tsctl.Reference(PointToPoint(Q0, GOAL), RestToRest(1.0, 2.0, 1.5))
    controller = _Stalling(model, reference, tsctl.TrackingGains(400.0, 40.0))
    with franky_server():
        arm = connect(HOST, "ignore")
        try:
            result = run_on_robot(controller, arm, options=LoopOptions(missed_limit=20))
        finally:
            arm.close()
    stop = result.info["stop"]
    report("stalled", result)
    assert stop["kind"] == "deadline" and stop["how"] == "path", stop
    assert 0.3 < stop["time"] < 0.5 and result.hardware["missed"].max() > 20
    assert np.abs(result.v[-1]).max() < 0.05 and not result.finished
    check_commands("stalled", result)


@pytest.mark.slow
def test_dry_run_and_the_start_check_move_nothing(tmp_path: Path) -> None:
    """``--dry-run`` reads one state and reports; a start 0.3 rad away is refused, no motion.

    The dry run says the arm would approach first, and that the FR3 preset's gravity
    agrees with the one the arm adds (the robot's model) within 1e-3 N·m. Without
    --approach the run exits 2 with one line naming the joint. The arm has not moved.
    """
    need_franka()
    import pylibfranka as pf

    with franky_server():
        dry = subprocess.run(TSCTL + ["run", str(_away(tmp_path, True)), "--dry-run", "--json"],
                             capture_output=True, text=True, timeout=120)
        refused = subprocess.run(TSCTL + ["run", str(_away(tmp_path, False)), "--out",
                                          str(tmp_path / "no")],
                                 capture_output=True, text=True, timeout=120)
        robot = pf.Robot(HOST, pf.RealtimeConfig.kIgnore)
        q = np.array(robot.read_once().q)
        del robot
    assert dry.returncode == 0, dry.stderr
    found = json.loads(dry.stdout)
    print("\ndry run:", found)
    assert found["ok"] and found["gravity_gap"] < 1e-3
    assert found["start_distance"] == pytest.approx(0.3, abs=1e-3)
    assert any("approach the path's start" in note for note in found["notes"])
    assert refused.returncode == 2, refused.stderr
    lines = refused.stderr.strip().splitlines()
    assert len(lines) == 1 and "joint 'joint1'" in lines[0] and "--approach" in lines[0], lines
    assert not (tmp_path / "no").exists() and np.abs(q - Q0).max() < 1e-3


@pytest.mark.slow
def test_a_refusal_between_runs_keeps_the_runs_before(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    """The second run refused (its approach ends off a 1e-4 rad tolerance): the first is kept."""
    file = scenario_file(tmp_path, "move", controllers=["classical", "time-scaling"])
    out = tmp_path / "robot"
    with franky_server():
        code = main(["run", str(file), "--out", str(out), "-q", "--no-figures",
                     "--start-tolerance", "1e-4"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "the approach ended there" in err[0], err
    assert f"were written to {out}" in err[0]
    assert set(load_run(out)) == {"classical"} and (out / "approach-time-scaling.npz").is_file()


@pytest.mark.slow
def test_adaptive_run_on_the_robot(tmp_path: Path) -> None:
    """``--adapt`` as it is today runs the move to its end; its loop statistics are reported."""
    file = scenario_file(tmp_path, "move", controllers=["time-scaling"])
    out = tmp_path / "robot"
    with franky_server():
        assert main(["run", str(file), "--out", str(out), "-q", "--no-figures", "--adapt"]) == 0
    result = load_run(out)["time-scaling"]
    report("time-scaling --adapt", result)
    assert result.info["stop"]["kind"] == "done" and result.adaptation
    check_commands("time-scaling --adapt", result)


def test_no_robot_on_the_port_is_a_one_line_error(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    """Nothing listening on 127.0.0.1:1337: exit 1 at once, one line, no folder written."""
    need_franka()
    file = scenario_file(tmp_path, "move")
    with machine_lock():
        if port_open():
            pytest.skip("a server listens on 127.0.0.1:1337; this test needs the port closed")
        started = time.monotonic()
        code = main(["run", str(file), "--out", str(tmp_path / "no")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and "cannot connect to the robot at 127.0.0.1" in err[0]
    assert time.monotonic() - started < 30 and not (tmp_path / "no").exists()


# --- without a robot -------------------------------------------------------------------


def test_a_missing_pylibfranka_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    """Connecting without pylibfranka raises MissingExtra naming tsctl[franka]."""
    from tsctl.hardware import connect

    monkeypatch.setitem(sys.modules, "pylibfranka", None)
    with pytest.raises(MissingExtra, match=r"tsctl\[franka\]"):
        connect(HOST)


def test_braked_timing_law_comes_to_rest_smoothly() -> None:
    """Braked: s, ṡ, s̈ agree with finite differences; ṡ and s̈ are 0 at t_b + T, continuous."""
    base = PaperTiming(s_start=1.0, ramp_time=1.0, speed=1.0)
    law = Braked(base, 0.7, 0.5)
    h = 1e-6
    for t in np.linspace(0.0, 2.0, 41):
        s, ds, dds = law.evaluate(t)
        assert abs((law.evaluate(t + h)[0] - law.evaluate(t - h)[0]) / (2 * h) - ds) < 1e-6
        assert abs((law.evaluate(t + h)[1] - law.evaluate(t - h)[1]) / (2 * h) - dds) < 1e-4
    assert law.evaluate(0.7 - 1e-9) == pytest.approx(base.evaluate(0.7), abs=1e-6)
    assert law.evaluate(1.2)[1:] == pytest.approx((0.0, 0.0), abs=1e-12)
    assert law.evaluate(5.0)[0] == pytest.approx(base.evaluate(0.95)[0]) == law.s_end
    before, after = law.evaluate(0.7 - 1e-7)[2], law.evaluate(0.7 + 1e-7)[2]
    assert abs(before - after) < 1e-4  # no step in s̈: no torque step at the stop
    with pytest.raises(ConfigError):
        Braked(base, 0.7, 0.0)


@pytest.mark.parametrize("cls", [ComputedTorque, TimeScalingController, LookaheadController])
def test_brake_stops_the_simulated_arm_on_its_path(cls: type) -> None:
    """Controller.brake on a torque-limited circle: σ̇ → 0, the arm rests on the path.

    The time-scaling and look-ahead controllers keep u within the limits while braking;
    reset() gives the timing law back.
    """
    robot = load_estimate(apply_overrides(Scenario.paper(), {
        "robot.spec": "fr3", "robot.torque_limits": {"joint2": 40.0, "joint4": 30.0}}))
    center = np.array(Q0)
    path = Circle(center, 0.2, 2.5, joints=(1, 3))
    reference = tsctl.Reference(path, PaperTiming(1.0, 0.5, 1.0))
    gains = tsctl.TrackingGains(400.0, 40.0)
    controller = cls(robot, reference, gains=gains)
    sim = Simulator(robot)
    sim.reset(path.evaluate(1.0)[0], np.zeros(7))
    u_max = robot.command_limit
    peak = 0.0
    for k in range(3000):
        t = k / 1000.0
        if k == 1200:
            controller.brake(t, 0.5)
        u = controller.step(t, sim.q, sim.v)
        if k >= 1200:
            peak = max(peak, float(np.max(np.abs(u) / u_max)))
        sim.step(u)
    d = controller.diagnostics
    assert abs(d.sigma_dot) < 1e-2 and np.abs(sim.v).max() < 1e-2, cls.name
    assert np.abs(sim.q - d.q_ref).max() < 1e-2
    if cls is not ComputedTorque:
        assert peak <= 1.0 + 1e-9, f"{cls.name} left the limits while braking: {peak}"
    controller.reset()
    assert not controller.braking and controller._timing is reference.timing


def test_shape_command_keeps_limits_and_rate_and_flags_every_clip() -> None:
    """The command is within the limits and |Δτ| ≤ rate·Δt; each clip is a saturation."""
    rng = np.random.default_rng(24)
    n, tau_max = 7, FRANKA_TAU
    step_max = np.full(n, 1.0)
    last = np.zeros(n)
    out, sat, rate = np.empty(n), np.zeros(n, bool), np.zeros(n, bool)
    for _ in range(2000):
        u = rng.normal(0.0, 40.0, n) * rng.integers(0, 2, n)
        g = rng.normal(0.0, 10.0, n)
        assert shape_command(u, np.ones(n), tau_max, g, last, step_max, out, sat, rate)
        assert np.all(np.abs(out) <= tau_max) and np.all(np.abs(out - last) <= 1.0 + 1e-12)
        wanted = np.clip(np.clip(u, -tau_max, tau_max) - g, -tau_max, tau_max)
        assert np.array_equal(rate, np.abs(wanted - last) > 1.0)
        assert np.array_equal(sat, (np.abs(u) > tau_max) | (np.abs(u - g) > tau_max) | rate)
        assert np.allclose(out[~sat], u[~sat] - g[~sat])
        last = out.copy()
    bad = np.full(n, np.nan)
    assert not shape_command(bad, np.ones(n), tau_max, np.zeros(n), last, step_max, out, sat,
                             rate)
    assert np.all(np.isfinite(out))


def test_first_outside_finds_a_joint_past_its_range_or_speed() -> None:
    """The guard of the loop names the first joint out of range or too fast (NaN too)."""
    arm = ARMS["fr3"]
    lower, upper, vmax = (np.array(x) for x in (arm.lower, arm.upper, arm.velocity))
    q, v = np.array(Q0), np.zeros(7)
    assert first_outside(q, v, lower, upper, vmax) == -1
    v[4] = 5.3
    assert first_outside(q, v, lower, upper, vmax) == 4
    q[2] = math.nan
    assert first_outside(q, v, lower, upper, vmax) == 2


def test_loop_statistics_of_known_periods() -> None:
    """Median, p99 and max in ms; the missed periods summed; the last step's compute left out."""
    period = np.array([0.0, 0.001, 0.001, 0.003, 0.001])
    compute = np.array([0.0002, 0.0002, 0.0015, 0.0001, 0.05])
    stats = loop_statistics(period, compute, np.array([0, 0, 0, 2, 0]), 1000.0)
    assert stats["period_ms"]["max"] == pytest.approx(3.0)
    assert stats["period_ms"]["median"] == pytest.approx(1.0)
    assert stats["compute_ms"]["max"] == pytest.approx(1.5) and stats["late_steps"] == 1
    assert stats["missed_periods"] == 2 and stats["largest_gap_periods"] == 2


def _move_controller(**robot: object) -> TimeScalingController:
    model = load_estimate(apply_overrides(Scenario.paper(), {"robot.spec": "fr3", **robot}))
    reference = tsctl.Reference(PointToPoint(Q0, GOAL), RestToRest(1.0, 2.0, 1.5))
    return TimeScalingController(model, reference, velocity_limit=True)


def test_scenario_checks_refuse_what_the_arm_cannot_do() -> None:
    """Limits above the arm's, a path outside its range or too fast for classical: refused."""
    arm = arm_limits(None, _move_controller().estimate.robot)
    assert check_scenario(_move_controller(), arm) == []
    with pytest.raises(StartRefused, match="torque limit of joint 'joint1'.*above the arm's 87"):
        check_scenario(_move_controller(**{"robot.torque_limits": 90.0}), arm)
    with pytest.raises(StartRefused, match="torque-rate limit.*above the arm's 1000"):
        check_scenario(_move_controller(**{"robot.torque_rate_limit": 2000.0}), arm)
    model = _move_controller().estimate.robot
    far = tsctl.Reference(PointToPoint(Q0, [0, 0, 0, -1.57, 0, 4.6, 0.785]),
                          RestToRest(1.0, 2.0, 5.0))
    with pytest.raises(StartRefused, match="joint 'joint6' to 4.6.*outside the fr3's range"):
        check_scenario(TimeScalingController(model, far), arm)
    fast = tsctl.Reference(PointToPoint(Q0, GOAL), RestToRest(1.0, 2.0, 0.1))
    with pytest.raises(StartRefused, match="classical controller keeps no speed limit"):
        check_scenario(ComputedTorque(model, fast), arm)
    notes = check_scenario(TimeScalingController(model, fast, velocity_limit=True), arm)
    assert len(notes) == 1 and "slows it down" in notes[0]
    with pytest.raises(StartRefused, match="not one: choose --robot fr3 or panda"):
        arm_limits(None, tsctl.load_robot("ur5"))


def test_start_check_names_the_joint_and_the_way_out() -> None:
    """The arm away from the start, or moving, refuses the run with the joint named."""
    c = _move_controller()
    assert check_start(c, np.array(Q0) + 0.001, np.zeros(7)) == pytest.approx(0.001)
    with pytest.raises(StartRefused, match=r"0\.3 rad from the path's start on joint 'joint1'"
                                           r".*--approach"):
        check_start(c, np.array(GOAL), np.zeros(7))
    with pytest.raises(StartRefused, match="moving: joint 'joint3'"):
        check_start(c, np.array(Q0), np.array([0, 0, 0.5, 0, 0, 0, 0]))


def test_torque_rate_limit_from_the_presets_the_scenario_and_the_command_line() -> None:
    """Franka's 1000 N·m/s from the fr3 and panda sidecars; the key and flag override it."""
    for name in ("fr3", "panda"):
        assert np.array_equal(tsctl.load_robot(name).torque_rate_limit, np.full(7, 1000.0))
    assert tsctl.load_robot("ur5").torque_rate_limit is None
    robot = tsctl.load_robot("fr3", torque_rate_limits={"joint2": 250.0}, command_gain=2.0)
    assert robot.torque_rate_limit[1] == 250.0 and robot.command_rate_limit[1] == 125.0
    scenario = apply_overrides(Scenario.paper(), {"robot.spec": "fr3",
                                                  "robot.torque_rate_limit": 500.0})
    assert np.all(load_estimate(scenario).torque_rate_limit == 500.0)
    assert from_dict(scenario.to_dict()).robot.torque_rate_limit == 500.0
    with pytest.raises(ConfigError, match="must be > 0"):
        apply_overrides(Scenario.paper(), {"robot.spec": "fr3", "robot.torque_rate_limit": 0.0})
    with pytest.raises(tsctl.exceptions.JointError, match="'elbow' is not a controlled joint"):
        tsctl.load_robot("fr3", torque_rate_limits={"elbow": 5.0})


def test_torque_rate_limit_in_a_sidecar(tmp_path: Path) -> None:
    """The sidecar key torque_rate_limit is read per joint; 0 or a negative value is refused."""
    urdf = tsctl.robot.load.shipped_robot_dir() / "citedi_2dof.urdf"
    copy = tmp_path / "arm.urdf"
    copy.write_text(urdf.read_text())
    side = tmp_path / "arm.tsctl.toml"
    side.write_text("[joints.joint1]\ntorque_rate_limit = 50.0\n")
    robot = tsctl.load_robot(copy)
    assert robot.torque_rate_limit[0] == 50.0 and math.isinf(robot.torque_rate_limit[1])
    side.write_text("[joints.joint1]\ntorque_rate_limit = 0\n")
    with pytest.raises(ConfigError, match="torque_rate_limit must be a finite number > 0"):
        tsctl.load_robot(copy)


def test_hardware_section_is_checked() -> None:
    """[hardware]: keys checked, named; a setting without a host says to add one."""
    base = Scenario.paper().to_dict()
    ok = from_dict({**base, "hardware": {"host": "127.0.0.1", "gravity": "estimate"}})
    assert ok.hardware.gravity == "estimate" and from_dict(ok.to_dict()) == ok
    for table, match in (({"host": "127.0.0.1", "gravity": "model"}, "hardware.gravity"),
                         ({"host": ""}, "hardware.host"),
                         ({"host": "127.0.0.1", "stop_time": 0}, "hardware.stop_time"),
                         ({"approach": True}, "no robot is given"),
                         ({"host": "127.0.0.1", "speed": 1}, "speed")):
        with pytest.raises(ConfigError, match=match):
            from_dict({**base, "hardware": table})
    with pytest.raises(ConfigError, match="drives the arm at 127.0.0.1"):
        tsctl.scenario.run_scenario(ok)

"""A scenario on a real arm: :func:`run_on_robot` (``tsctl run --robot-host HOST``).

The same controllers, reference and results folder as a simulated run
(:func:`tsctl.scenario.run_scenario`), with the arm in place of the simulated plant:

1. the scenario is checked for a robot run (1000 Hz, no simulated sensing chain; the
   model error of a simulated plant does not apply and is left out) and against the
   arm's limits (:func:`tsctl.hardware.check_scenario`), before anything is contacted;
2. the arm is connected, must be idle without errors, and must rest at the path's start
   (:func:`tsctl.hardware.check_start`), or with ``approach`` it is first moved there
   slowly (:mod:`tsctl.hardware.approach`);
3. each controller runs in turn (:func:`tsctl.hardware.run_on_robot`), from the path's
   start (several need ``approach``: each but the first starts where the last stopped);
   an approach is recorded too, as ``approach-<controller>``;
4. the folder is written whatever happened, and a run that stopped early
   (:class:`~tsctl.exceptions.RunStopped`) is raised after it, naming the folder.

:func:`dry_run` does steps 1-2 without moving: it reads one state of the arm.
"""

from __future__ import annotations

import logging
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..control import Controller
from ..exceptions import ConfigError, RunStopped, StartRefused, TsctlError
from ..model_error import ModelError
from ..result import Result
from ..robot import Robot
from .build import build_reference
from .defaults import resolve
from .folder import check_target, folder_lock, publish, staging_folder
from .spec import Scenario

log = logging.getLogger(__name__)

NORMAL_ENDS = ("done", "end", "cap")
"""``info["stop"]["kind"]`` of a run that ended as planned (:mod:`tsctl.hardware.loop`)."""


def prepare(scenario: Scenario) -> tuple[Scenario, Robot, dict[str, Controller], Any,
                                         list[str]]:
    """Check and build a robot run: resolved scenario, model, controllers, arm limits, notes."""
    from ..hardware import arm_limits, check_scenario
    from .run import _build_controllers, load_estimate

    if scenario.sensing.preset is not None or scenario.sensing.overrides():
        raise ConfigError("[sensing] simulates a measurement chain; a robot measures its own: "
                          "remove [sensing] (and --sensing options) for a run on a robot")
    if abs(scenario.rate - 1000.0) > 1e-9:
        raise ConfigError(f"a libfranka arm runs at 1000 Hz; run.rate is {scenario.rate:g}: "
                          "set it to 1000 (--rate 1000)")
    notes = []
    if scenario.model_error != ModelError():
        notes.append("model_error applies to a simulated plant; on a robot the plant is the "
                     "arm, so it is left out")
    robot = load_estimate(scenario)
    resolved = resolve(scenario, robot).replace(model_error=ModelError(), substeps=1)
    reference = build_reference(resolved, robot)
    controllers, built, failed = _build_controllers(resolved, robot, reference)
    if failed:  # a planner without a timing: refused before any motion
        raise next(iter(failed.values()))
    arm = arm_limits(resolved.hardware.arm, robot)
    notes += built
    for controller in controllers.values():
        notes += check_scenario(controller, arm)
    if len(controllers) > 1 and not resolved.hardware.approach:
        raise StartRefused(f"{len(controllers)} controllers run one after another, each from "
                           "the path's start: pass --approach to move back there between them, "
                           "or run one controller (--controller NAME)")
    return resolved, robot, controllers, arm, list(dict.fromkeys(notes))


def dry_run(scenario: Scenario) -> dict[str, Any]:
    """Check ``scenario`` against the arm's limits and the arm's state, without moving.

    Connects, reads one state and closes. Returns the report ``tsctl run --dry-run``
    prints: ``ok``, the ``problems`` that would refuse the run, ``notes``, the start
    distance, and the largest gap between the robot's gravity and the estimate's.
    """
    from ..hardware import check_in_limits, check_ready, check_start, connect
    from ..hardware.approach import approach_time

    resolved, robot, controllers, arm, notes = prepare(scenario)
    spec = resolved.hardware
    device = connect(spec.host or "", spec.realtime)
    try:
        state = device.read()
        q, v = np.array(state.q, dtype=float), np.array(state.dq, dtype=float)
        problems, report = [], {"host": spec.host, "arm": arm.name, "libfranka": device.version}
        for check in (lambda: check_ready(state),
                      lambda: check_in_limits(q, arm, robot.joint_names)):
            try:
                check()
            except StartRefused as error:
                problems.append(str(error))
        first = next(iter(controllers.values()))
        start = first.reference.path.evaluate(first.reference.timing.s_start)[0]
        report["start_distance"] = float(np.max(np.abs(q - start)))
        try:
            check_start(first, q, v, spec.start_tolerance)
        except StartRefused as error:
            if spec.approach:
                notes.append(f"the arm would first approach the path's start in "
                             f"{approach_time(q, start, arm):.3g} s")
            else:
                problems.append(str(error))
        report["gravity_gap"] = gravity_gap(robot, q, device.gravity(state))
    finally:
        device.close()
    return {**report, "controllers": list(controllers), "ok": not problems,
            "problems": problems, "notes": notes}


def gravity_gap(robot: Robot, q: np.ndarray, robot_gravity: Any) -> float:
    """Largest :math:`|\\hat g_i(q) - g_i(q)|` [N·m], the estimate against the robot's model."""
    estimate = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q)
    return float(np.max(np.abs(estimate - np.asarray(robot_gravity, dtype=float))))


def format_dry_run(report: dict[str, Any]) -> str:
    """The dry run's report as the lines ``tsctl run --dry-run`` prints."""
    verdict = "would run" if report["ok"] else "would be refused"
    lines = [f"dry run on the {report['arm']} at {report['host']} (libfranka "
             f"{report['libfranka']}, one state read, nothing moved): {verdict}",
             f"  controllers: {', '.join(report['controllers'])}",
             f"  distance from the path's start: {report['start_distance']:.4g} rad",
             f"  gravity, estimate against the robot's model: up to "
             f"{report['gravity_gap']:.3g} N·m apart"]
    lines += [f"  refused: {p}" for p in report["problems"]]
    lines += [f"  note: {n}" for n in report["notes"]]
    return "\n".join(lines)


def run_on_robot(scenario: Scenario, out_dir: str | Path, force: bool = False,
                 figures: bool = True) -> dict[str, Result]:
    """Run every controller of ``scenario`` on its arm and write ``out_dir`` (module docstring).

    Raises :class:`~tsctl.exceptions.StartRefused` before any motion when a check fails,
    :class:`~tsctl.exceptions.RobotError` when the arm cannot be reached, and
    :class:`~tsctl.exceptions.RunStopped` after the folder is written when a run ended early.
    """
    out = Path(out_dir).expanduser()
    check_target(out, force)
    with folder_lock(out):  # no other tsctl process writes OUT meanwhile
        check_target(out, force)
        return _on_robot(scenario, out, force, figures)


def _on_robot(scenario: Scenario, out: Path, force: bool, figures: bool
              ) -> dict[str, Result]:
    """:func:`run_on_robot` once ``out`` is checked and locked."""
    from ..hardware import connect
    from .run import _write

    resolved, robot, controllers, arm, notes = prepare(scenario)
    for note in notes:
        log.warning("%s", note)
    spec = resolved.hardware
    device = connect(spec.host or "", spec.realtime)
    results: dict[str, Result] = {}
    staging = staging_folder(out)
    stopped: Result | None = None
    failed: BaseException | None = None
    try:
        try:
            stopped = _run_each(device, controllers, arm, resolved, results)
        except (TsctlError, KeyboardInterrupt) as error:  # between runs: keep the runs before
            failed = error
        if results:
            _write(staging, resolved, results, build_reference(resolved, robot), notes,
                   figures, (robot, robot))
            publish(staging, out, force)
        else:
            shutil.rmtree(staging, ignore_errors=True)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    finally:
        device.close()
    if failed is not None:
        raise _between_runs(failed, results, out)
    if stopped is not None:
        raise _stopped(stopped, results, out if results else None)
    return results


def _between_runs(error: BaseException, results: dict[str, Result], out: Path
                  ) -> BaseException:
    """The error raised between two runs (no motion under way), naming the runs written."""
    if not results:
        return error
    steps = sum(r.t.size for r in results.values())
    if isinstance(error, KeyboardInterrupt):
        name = "SIGTERM" if type(error).__name__ == "Terminated" else "Ctrl-C"
        return RunStopped(f"interrupted ({name}) between two runs, with no motion under way; "
                          f"the runs before, {steps} steps, written to {out}", "interrupted",
                          float("nan"), "none", str(out))
    error.args = (f"{error}; the runs before it, {steps} steps, were written to {out}",)
    return error


def _run_each(device: Any, controllers: dict[str, Controller], arm: Any,
              scenario: Scenario, results: dict[str, Result]) -> Result | None:
    """Run the controllers in turn into ``results``; return the run that stopped early."""
    from ..hardware import LoopOptions, check_in_limits, check_ready, check_start
    from ..hardware import run_on_robot as loop

    spec = scenario.hardware
    options = LoopOptions(gravity=spec.gravity, stop_time=spec.stop_time,
                          missed_limit=spec.missed_limit)
    for name, controller in controllers.items():
        state = device.read()
        check_ready(state)
        q, v = np.array(state.q, dtype=float), np.array(state.dq, dtype=float)
        check_in_limits(q, arm, controller.estimate.robot.joint_names)
        try:
            check_start(controller, q, v, spec.start_tolerance)
        except StartRefused:
            if not spec.approach:
                raise
            approach = _approach(device, controller, arm, q, options)
            results[f"approach-{name}"] = approach
            if approach.info["stop"]["kind"] not in NORMAL_ENDS:
                return approach
            state = device.read()
            check_start(controller, np.array(state.q), np.array(state.dq),
                        spec.start_tolerance, hint="the approach ended there (static friction "
                        "holds the arm off the target): raise --start-tolerance")
        log.info("running %s on the %s at %s", name, arm.name, spec.host)
        result = loop(controller, device, duration=scenario.duration, options=options,
                      limits=arm)
        results[name] = result
        if result.info["stop"]["kind"] not in NORMAL_ENDS:
            return result
    return None


def _approach(device: Any, controller: Controller, arm: Any, q: np.ndarray,
              options: Any) -> Result:
    """Move the arm from ``q`` to ``controller``'s path start; return the move's record."""
    from ..hardware import run_on_robot as loop
    from ..hardware.approach import approach_controller

    reference = controller.reference
    start = reference.path.evaluate(reference.timing.s_start)[0]
    mover = approach_controller(controller.estimate.robot, q, start, arm, controller.rate)
    log.info("approaching the path's start of %s (%.3g rad away) in %.3g s", controller.name,
             float(np.max(np.abs(q - start))), mover.reference.nominal_duration)
    return loop(mover, device, options=options, limits=arm, optimum=False)


def _stopped(result: Result, results: dict[str, Result], out: Path | None) -> RunStopped:
    """The :class:`RunStopped` of a run that ended early, naming what was written."""
    stop = result.info["stop"]
    t = stop["time"] if stop["time"] is not None else float(result.t[-1])
    how = ("the arm was brought to rest on its path" if stop["how"] == "path" else
           "the arm stops by itself when its connection is lost" if stop["kind"] == "network"
           else "the robot's reflex stopped the arm" if stop["kind"] == "control" else
           "the motion was ended at once (the robot's own stop)")
    where = (f"{sum(r.t.size for r in results.values())} steps written to {out}"
             if out is not None else "nothing was recorded")
    run = "the approach" if result.controller == "approach" else f"the {result.controller} run"
    return RunStopped(f"{stop['message']} at t = {t:.3f} s of {run}: {how}; {where}",
                      stop["kind"], t, stop["how"], None if out is None else str(out))

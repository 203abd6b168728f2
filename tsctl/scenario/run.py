"""Running a scenario: its controllers against its plant, the output folder, its summary.

The controllers are built by name through :mod:`tsctl.scenario.controllers`.

The output folder (:func:`run_scenario` with ``out_dir``)::

    OUT/scenario.toml              the resolved scenario: tsctl run OUT/scenario.toml
    OUT/<controller>.npz           every recorded signal (tsctl.Result.save)
    OUT/<controller>.metrics.json  its metrics over the scenario's metrics window
    OUT/summary.json               the scenario, metrics and file names, for scripts
    OUT/figures/*.png              the figures of tsctl.plots.paper_figures

It is written into a hidden sibling folder and renamed at the end
(:mod:`tsctl.scenario.folder`), so a failed run leaves no folder that looks complete;
an existing OUT is replaced only with ``force``, and only if tsctl wrote it.
"""

from __future__ import annotations

import importlib.util
import json
import logging
import shutil
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .._version import __version__
from ..control import Controller
from ..exceptions import ConfigError, MissingExtra, PlanningError, SimulationDiverged, TsctlError
from ..model_error import estimated, make_plant_engine
from ..reference import Reference
from ..result import Result, jsonable
from ..robot import Robot, load_robot
from ..run_size import check_run_size
from ..simulate import simulate
from ..simulation.sensing import Sensing, sensing_preset
from .build import build_reference
from .controllers import delays, make_controller
from .defaults import resolve
from .folder import check_target, folder_lock, publish, staging_folder, write_marker
from .spec import Scenario
from .summary import summary
from .toml import per_joint_arg

log = logging.getLogger(__name__)


def load_estimate(scenario: Scenario) -> Robot:
    """Load the robot the controllers know, with the scenario's joints and limit overrides."""
    spec = scenario.robot
    return load_robot(spec.spec, joints=spec.joints,
                      torque_limits=per_joint_arg(spec.torque_limits),
                      command_gain=per_joint_arg(spec.command_gain),
                      command_limits=per_joint_arg(spec.command_limits),
                      velocity_limits=per_joint_arg(spec.velocity_limits),
                      armature=per_joint_arg(spec.armature),
                      torque_rate_limits=per_joint_arg(spec.torque_rate_limit))


def run_scenario(scenario: Scenario, out_dir: str | Path | None = None, force: bool = False,
                 progress: bool = False, figures: bool = True) -> dict[str, Result]:
    """Run every controller of ``scenario`` against its plant; write ``out_dir`` if given.

    Returns the results by controller name. The warnings the controllers give when
    built (a failed assumption (3)) are logged on the ``tsctl`` logger, each once, and
    kept in ``summary.json``. Raises :class:`~tsctl.exceptions.ConfigError` if
    ``out_dir`` exists and ``force`` is false, if with ``force`` it is not a results
    folder of tsctl (:func:`tsctl.scenario.folder.results_folder`), if it appeared
    during the run, or for any invalid scenario value; :class:`~tsctl.TsctlError` if
    the folder cannot be written.

    A controller whose run diverges (:class:`~tsctl.exceptions.SimulationDiverged`,
    :class:`~tsctl.exceptions.ControllerDiverged`) is logged as an error and left out
    of the results; the others keep theirs, and ``summary.json`` names it under
    ``failed`` with the reason. If every controller fails, the first error is raised.

    Parameters
    ----------
    scenario:
        The scenario (simulated: no ``hardware.host``).
    out_dir:
        Results folder to write (``~`` expanded); ``None``: write nothing.
    force:
        Replace an existing results folder of tsctl.
    progress:
        Show a progress bar per run.
    figures:
        Write the figures (``figures/*.png``, the extra ``tsctl[plots]``) into ``out_dir``.
    """
    if scenario.hardware.host:
        raise ConfigError(f"the scenario drives the arm at {scenario.hardware.host} "
                          "([hardware] host): run it with tsctl.scenario.run_on_robot (tsctl "
                          "run does), or without its host to simulate it (tsctl run --simulate)")
    out = Path(out_dir).expanduser() if out_dir is not None else None
    if out is None:
        return _run(scenario, None, force, progress, figures)
    check_target(out, force)
    with folder_lock(out):  # no other tsctl process writes OUT meanwhile
        check_target(out, force)
        return _run(scenario, out, force, progress, figures)


def _run(scenario: Scenario, out: Path | None, force: bool, progress: bool, figures: bool
         ) -> dict[str, Result]:
    """:func:`run_scenario` once ``out`` (if any) is checked and locked."""
    if out is not None and figures and importlib.util.find_spec("matplotlib") is None:
        raise MissingExtra("matplotlib", "plots")
    robot = load_estimate(scenario)
    delay, observer_delay = delays(scenario)
    check_run_size(scenario.duration, scenario.rate, robot.dof, runs=len(scenario.controllers),
                   substeps=scenario.substeps, delay=delay, observer_delay=observer_delay)
    resolved = resolve(scenario, robot)
    reference = build_reference(resolved, robot)
    error = resolved.model_error
    estimate = estimated(robot, error)
    engine = make_plant_engine(robot, error, rate=resolved.rate, substeps=resolved.substeps)
    plant = engine.robot
    controllers, notes, failed = _build_controllers(resolved, estimate, reference)
    sensing = build_sensing(resolved, estimate)
    for note in notes:
        log.warning("%s", note)
    staging = staging_folder(out) if out is not None else None
    try:
        results: dict[str, Result] = {}
        for name, controller in controllers.items():
            log.info("running %s on %s for %g s", name, robot.name, resolved.duration)
            try:  # the engine is reset by every run
                results[name] = simulate(controller, engine, duration=resolved.duration,
                                         progress=progress, sensing=sensing)
            except SimulationDiverged as error:  # the others still run and keep their files
                failed[name] = error
        if not results:
            raise next(iter(failed.values()))  # the one line of the error, no log besides
        for name, why in failed.items():
            log.error("%s failed: %s", name, why)
        if staging is not None and out is not None:
            _write(staging, resolved, results, reference, notes, figures, (estimate, plant),
                   {n: str(e) for n, e in failed.items()})
            publish(staging, out, force)
    except BaseException:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
        raise
    return results


def build_sensing(scenario: Scenario, robot: Robot) -> Sensing | None:
    """The scenario's measurement chain for ``robot`` (``None``: the controllers see q, q̇)."""
    spec = scenario.sensing
    if spec.preset is None and not spec.overrides():
        return None
    return sensing_preset(spec.preset or "ideal", robot, **spec.overrides())


def _build_controllers(scenario: Scenario, estimate: Robot, reference: Reference
                       ) -> tuple[dict[str, Controller], list[str], dict[str, TsctlError]]:
    """Build the scenario's controllers; their warnings become notes, each given once.

    The controllers check assumption (3) when built, so every controller of a run
    gives the same warnings; the notes keep one copy of each message, in order.
    Warnings other than :class:`UserWarning` (deprecations) are passed on unchanged.
    A controller whose planner finds no feasible timing for the task
    (:class:`~tsctl.exceptions.PlanningError`, ``toppra``) is that controller's failure,
    returned with it, as a diverged run is: the others still run.
    """
    controllers: dict[str, Controller] = {}
    failed: dict[str, TsctlError] = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for name in scenario.controllers:
            try:
                controllers[name] = make_controller(name, estimate, reference, scenario)
            except PlanningError as error:
                failed[name] = error
    notes: list[str] = []
    for w in caught:
        if issubclass(w.category, UserWarning):
            notes.append(str(w.message))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return controllers, list(dict.fromkeys(notes)), failed


def plane_joints(scenario: Scenario) -> tuple[int, int]:
    """The two joints of ``joint_space.png`` for a resolved scenario, in model order.

    A circle's two joints; on a finite path the two with the largest range of motion
    (``|goal - start|``, or the span of the waypoints), the first ones on a tie.
    """
    names = list(scenario.robot.joints or ())
    path = scenario.path
    if path.kind == "circle" and path.joints:
        i, j = (names.index(joint) for joint in path.joints)
        return (i, j) if i < j else (j, i)
    if path.kind == "point-to-point" and path.start and path.goal:
        span = np.abs(np.subtract(path.goal, path.start))
    elif path.points:
        points = np.asarray(path.points, dtype=float)
        span = points.max(axis=0) - points.min(axis=0)
    else:
        return (0, 1)
    if span.size < 2:
        return (0, 1)
    i, j = sorted(int(k) for k in np.argsort(-span, kind="stable")[:2])
    return (i, j)


def _write(folder: Path, scenario: Scenario, results: dict[str, Result],
           reference: Reference, notes: Sequence[str], figures: bool,
           models: tuple[Robot, Robot], failed: dict[str, str] | None = None) -> None:
    host = scenario.hardware.host
    header = (f"tsctl {__version__}: resolved scenario '{scenario.name}'.",
              "Rerun with: tsctl run THIS_FILE --out NEW_FOLDER" if host is None else
              f"Run on the arm at {host}. tsctl run THIS_FILE --out NEW_FOLDER drives that arm "
              "again; add --simulate to simulate it instead")
    write_marker(folder, "run", name=scenario.name)
    (folder / "scenario.toml").write_text(scenario.to_toml(header))
    files: dict[str, list[str]] = {"scenario": ["scenario.toml"], "results": [],
                                   "figures": []}
    for name, result in results.items():
        npz, js = result.save(folder / f"{name}.npz", metrics_window=scenario.metrics_window)
        files["results"] += [npz.name, js.name]
    if figures:
        from ..plots import paper_figures, viable_sets

        task = {n: r for n, r in results.items()  # a robot run's approach moves: no figures
                if not n.startswith("approach-")} or results
        paths = paper_figures(task, folder / "figures", reference=reference,
                              joints=plane_joints(scenario),
                              last=scenario.metrics_window or 3.0,
                              sets=viable_sets(models[0], reference,
                                               scenario.gains.lookahead_margin))
        if scenario.adapt:  # estimate and plant: identified vs true M
            from ..plots import plot_identification

            paths.append(plot_identification(task, *models,
                                              folder / "figures" / "identification.png"))
        files["figures"] = [str(p.relative_to(folder)) for p in paths]
    text = json.dumps(jsonable(summary(scenario, results, notes, files, failed)), indent=2)
    (folder / "summary.json").write_text(text + "\n")

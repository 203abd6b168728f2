"""One run of a sweep, as a Dask worker performs it: scenario in, table row out.

:func:`run_one` is a pure function of the :class:`~tsctl.sweep.spec.Run` (its scenario
and seed): it builds the scenario with :func:`tsctl.scenario.from_dict`, runs its one
controller with :func:`tsctl.scenario.run_scenario` (the call behind ``tsctl run``, so
every scenario key works in a sweep) and returns the row. A run that fails becomes a
row too, with its status and a one-line reason:

- ``ok``: the run finished;
- ``diverged``: the plant or controller diverged (:class:`~tsctl.SimulationDiverged`);
- ``invalid``: the combination of values is not a valid scenario (a tsctl error);
- ``error``: anything else (the exception's type and message).

The runs of one worker process share each robot they load (:func:`_cached_robots`).
"""

from __future__ import annotations

import contextlib
import logging
import time
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import SimulationDiverged, TsctlError
from ..result import Result, jsonable
from ..robot import Robot
from ..scenario import Scenario, from_dict, run_scenario
from ..scenario import run as scenario_run
from .spec import Run, Success

REASON_LENGTH = 300  # characters of a failure's reason kept in the table
ROBOT_CACHE = 8  # loaded robots kept per process
_ROBOTS: dict[tuple[Any, Any], Robot] = {}
_load_estimate = scenario_run.load_estimate


@dataclass(frozen=True)
class Task:
    """What a worker needs besides the run: where relative files start, what success is.

    ``npz_dir`` is the folder of the per-run ``.npz`` files (``None``: not saved); with
    ``--scheduler`` it must be a path the workers can write.
    """

    base_dir: str | None
    success: Success
    npz_dir: str | None = None


def run_one(run: Run, task: Task) -> dict[str, Any]:
    """Run ``run``; return its table row (axis values, status, metrics, wall time)."""
    start = time.perf_counter()
    row: dict[str, Any] = {"run": run.index, "run_id": run.run_id, "point": run.point,
                           "sample": run.sample, "controller": run.controller,
                           "seed": run.seed, **dict(run.values)}
    try:
        base = Path(task.base_dir) if task.base_dir is not None else None
        scenario = from_dict(run.scenario, base_dir=base)
        with warnings.catch_warnings(), _quiet(), _cached_robots():
            warnings.simplefilter("ignore")  # assumption (3) warnings: the same each run
            result = run_scenario(scenario, figures=False)[run.controller]
        row.update(outcome(result, scenario.metrics_window, task.success))
        if task.npz_dir is not None:
            npz, _ = result.save(Path(task.npz_dir) / f"{run.run_id}.npz",  # a rerun after
                                 metrics_window=scenario.metrics_window,  # a kill: the same
                                 overwrite=True)
            npz.with_name(f"{run.run_id}.scenario.toml").write_text(scenario.to_toml((
                f"tsctl: run {run.index} ({run.controller}) of a sweep; its robot for "
                f"tsctl play {npz.name}",)))  # the robot as the run loaded it
            row["npz"] = npz.name
    except SimulationDiverged as error:
        row.update(status="diverged", reason=one_line(error), success=False)
    except TsctlError as error:
        row.update(status="invalid", reason=one_line(error), success=False)
    except Exception as error:  # noqa: BLE001 - a failed run is a row, never the sweep's end
        row.update(status="error", reason=f"{type(error).__name__}: {one_line(error)}",
                   success=False)
    row["wall_s"] = time.perf_counter() - start
    return row


@contextlib.contextmanager
def _cached_robots() -> Iterator[None]:
    """Runs of one process share each loaded estimate robot (keyed by the robot section).

    Loading is the costly part of a short run (example-robot-data builds the meshes of
    Panda in about a second, the run itself takes a tenth of that), and a run does not
    change the robot it loads: the plant is a new model (:func:`tsctl.make_plant`) and an
    adapting estimate works on its own copy (``EstimatedModel.own_model``). The runner's
    loader is swapped for the cached one during the run and restored after it.
    """
    original = scenario_run.load_estimate
    if original is _load_cached:  # nested, or another thread of this worker
        yield
        return
    scenario_run.load_estimate = _load_cached
    try:
        yield
    finally:
        scenario_run.load_estimate = original


def _load_cached(scenario: Scenario) -> Robot:
    key = (scenario.robot, scenario.base_dir)
    robot = _ROBOTS.pop(key, None)
    if robot is None:
        robot = _load_estimate(scenario)
    _ROBOTS[key] = robot  # most recently used last
    while len(_ROBOTS) > ROBOT_CACHE:
        _ROBOTS.pop(next(iter(_ROBOTS)))
    return robot


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """The ``tsctl`` logger off during a run: a failure is the row's reason, not a log line."""
    logger = logging.getLogger("tsctl")  # its level governs every tsctl.* logger
    level = logger.level
    logger.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        logger.setLevel(level)


def outcome(result: Result, window: float | None, success: Success) -> dict[str, Any]:
    """Status, metrics, saturated steps after the start-up and success of a finished run."""
    metrics = jsonable(result.metrics(window).to_dict())
    late = result.t >= success.startup
    saturated = int(np.count_nonzero(np.any(result.saturated[late], axis=1)))
    rms = metrics["rms_error"]
    ok = saturated == 0 and rms is not None and rms < success.rms
    if success.velocity_ratio is not None:  # NaN (no limit known) is not a success
        ratio = metrics.get("max_velocity_ratio")
        ok = ok and ratio is not None and ratio <= success.velocity_ratio
    if success.final_error is not None:
        final = metrics.get("final_error")
        ok = ok and final is not None and final <= success.final_error
    return {**metrics, "status": "ok", "reason": "", "saturated_steps": saturated,
            "success": bool(ok)}


def one_line(error: BaseException) -> str:
    """An exception's message on one line, at most :data:`REASON_LENGTH` characters."""
    text = " ".join(str(error).split()) or type(error).__name__
    return text if len(text) <= REASON_LENGTH else text[:REASON_LENGTH - 3] + "..."

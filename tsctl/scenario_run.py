"""Running a scenario: controllers by name, the output folder, and its summary.

Controllers by name. :func:`controller_names` lists :data:`tsctl.control.CONTROLLERS`,
so a controller added to that registry is runnable from scenarios and ``tsctl run
--controller NAME`` at once. :func:`make_controller` builds one: a factory registered
with :func:`register_controller` if there is one, else the registry's class called as
``cls(robot, reference, gains=TrackingGains, scaling=ScalingGains, rate=Hz)``, passing
only the keywords its constructor accepts. A controller kind whose constructor needs
more registers a factory ``f(robot, reference, scenario) -> Controller``.

The output folder (:func:`run_scenario` with ``out_dir``)::

    OUT/scenario.toml              the resolved scenario: tsctl run OUT/scenario.toml
    OUT/<controller>.npz           every recorded signal (tsctl.Result.save)
    OUT/<controller>.metrics.json  its metrics over the scenario's metrics window
    OUT/summary.json               the scenario, metrics and file names, for scripts
    OUT/figures/*.png              the figures of tsctl.plots.paper_figures

It is written into a hidden sibling folder and renamed at the end, so a failed run
leaves no folder that looks complete; an existing OUT is replaced only with ``force``.
"""

from __future__ import annotations

import importlib.util
import inspect
import json
import logging
import os
import shutil
import tempfile
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from . import __version__
from .control import CONTROLLERS, Controller, ScalingGains, TrackingGains
from .exceptions import ConfigError, MissingExtra, TsctlError
from .model_error import estimated, make_plant
from .reference import Reference, check_gravity_margin
from .result import Result
from .robot import Robot, load_robot
from .scenario import Scenario
from .scenario_build import build_reference
from .scenario_defaults import resolve
from .scenario_summary import summary
from .scenario_toml import per_joint_arg
from .simulate import simulate

log = logging.getLogger(__name__)

ControllerFactory = Callable[[Robot, Reference, Scenario], Controller]
FACTORIES: dict[str, ControllerFactory] = {}
ALIASES: dict[str, tuple[str, ...]] = {"both": ("classical", "time-scaling")}
"""Names that stand for several controllers (``"all"`` is every registered one)."""


def register_controller(name: str, factory: ControllerFactory) -> None:
    """Build controller ``name`` (a key of :data:`tsctl.control.CONTROLLERS`) with ``factory``."""
    FACTORIES[name] = factory


def controller_names() -> list[str]:
    """Runnable controller names, sorted: the registry :data:`tsctl.control.CONTROLLERS`."""
    return sorted(CONTROLLERS)


def expand_controllers(names: Sequence[str], key: str = "controllers") -> tuple[str, ...]:
    """Replace aliases (``both``, ``all``) and check every name; keep order, drop repeats."""
    valid = controller_names()
    out: list[str] = []
    for name in names:
        group = valid if name == "all" else ALIASES.get(name, (name,))
        for item in group:
            if item not in valid:
                raise ConfigError(f"{key}: unknown controller '{item}'; valid: "
                                  f"{', '.join(valid + sorted(ALIASES) + ['all'])}")
            if item not in out:
                out.append(item)
    if not out:
        raise ConfigError(f"{key} must name at least one controller")
    return tuple(out)


def make_controller(name: str, robot: Robot, reference: Reference,
                    scenario: Scenario) -> Controller:
    """Build controller ``name`` on the estimated ``robot``, with the scenario's gains and rate."""
    if name in FACTORIES:
        return FACTORIES[name](robot, reference, scenario)
    cls = CONTROLLERS[name]
    g = scenario.gains
    offered: dict[str, Any] = {
        "gains": TrackingGains(g.kp, g.kv),
        "scaling": ScalingGains(g.kpc, g.kvc, g.kr),
        "rate": scenario.rate,
        "margin": g.margin,
    }
    accepted = inspect.signature(cls).parameters
    return cls(robot, reference, **{k: v for k, v in offered.items() if k in accepted})


def load_estimate(scenario: Scenario) -> Robot:
    """Load the robot the controllers know, with the scenario's joints and limit overrides."""
    spec = scenario.robot
    return load_robot(spec.spec, joints=spec.joints,
                      torque_limits=per_joint_arg(spec.torque_limits),
                      command_gain=per_joint_arg(spec.command_gain),
                      command_limits=per_joint_arg(spec.command_limits))


def run_scenario(scenario: Scenario, out_dir: str | Path | None = None, force: bool = False,
                 progress: bool = False, figures: bool = True) -> dict[str, Result]:
    """Run every controller of ``scenario`` against its plant; write ``out_dir`` if given.

    Returns the results by controller name. Raises :class:`~tsctl.exceptions.ConfigError`
    if ``out_dir`` exists and ``force`` is false, or for any invalid scenario value, and
    :class:`~tsctl.TsctlError` if the folder cannot be written.
    """
    out = Path(out_dir).expanduser() if out_dir is not None else None
    if out is not None and (out.exists() or out.is_symlink()) and not force:
        raise ConfigError(f"output folder {out} exists; pass --force (force=True) to "
                          "replace it, or choose another folder")
    if out is not None and figures and importlib.util.find_spec("matplotlib") is None:
        raise MissingExtra("matplotlib", "plots")
    robot = load_estimate(scenario)
    resolved = resolve(scenario, robot)
    reference = build_reference(resolved, robot)
    error = resolved.model_error
    plant = make_plant(robot, error)
    estimate = estimated(robot, error)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_gravity_margin(estimate, reference)
    notes = [str(w.message) for w in caught]
    for note in notes:
        log.warning("%s", note)
    staging = _staging(out) if out is not None else None
    try:
        results: dict[str, Result] = {}
        for name in resolved.controllers:
            log.info("running %s on %s for %g s", name, robot.name, resolved.duration)
            controller = make_controller(name, estimate, reference, resolved)
            results[name] = simulate(controller, plant, duration=resolved.duration,
                                     substeps=resolved.substeps, progress=progress)
        if staging is not None and out is not None:
            _write(staging, resolved, results, reference, notes, figures)
            _publish(staging, out)
    except BaseException:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
        raise
    return results


def _staging(out: Path) -> Path:
    parent = out.absolute().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        return Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=parent))
    except OSError as error:
        raise TsctlError(f"cannot write output folder {out}: "
                         f"{error.strerror or error}") from error


def _publish(staging: Path, out: Path) -> None:
    old = None
    if out.exists() or out.is_symlink():
        old = staging.with_name(staging.name.replace(".partial-", ".old-"))
        os.replace(out, old)
    os.replace(staging, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True) if old.is_dir() else old.unlink()


def _write(folder: Path, scenario: Scenario, results: dict[str, Result],
           reference: Reference, notes: Sequence[str], figures: bool) -> None:
    from .result import jsonable

    header = (f"tsctl {__version__}: resolved scenario '{scenario.name}'.",
              "Rerun with: tsctl run THIS_FILE --out NEW_FOLDER")
    (folder / "scenario.toml").write_text(scenario.to_toml(header))
    files: dict[str, list[str]] = {"scenario": ["scenario.toml"], "results": [],
                                   "figures": []}
    for name, result in results.items():
        npz, js = result.save(folder / f"{name}.npz", metrics_window=scenario.metrics_window)
        files["results"] += [npz.name, js.name]
    if figures:
        from .plots import paper_figures

        joints = (0, 1)
        if scenario.path.kind == "circle" and scenario.path.joints:
            names = list(next(iter(results.values())).joint_names)
            joints = tuple(names.index(j) for j in scenario.path.joints)  # type: ignore
        paths = paper_figures(results, folder / "figures", reference=reference,
                              joints=joints, last=scenario.metrics_window or 3.0)
        files["figures"] = [str(p.relative_to(folder)) for p in paths]
    text = json.dumps(jsonable(summary(scenario, results, notes, files)), indent=2)
    (folder / "summary.json").write_text(text + "\n")

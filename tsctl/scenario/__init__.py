"""Scenarios: one run described reproducibly, read from TOML, resolved for its robot, run.

The modules import downwards only:

- :mod:`~tsctl.scenario.toml`: the value checks and the TOML reader and writer;
- :mod:`~tsctl.scenario.spec`: the frozen records (:class:`Scenario` and its sections)
  and the key tables of the file format;
- :mod:`~tsctl.scenario.controllers`: controllers by name (the name → factory registry);
- :mod:`~tsctl.scenario.parse`: :func:`from_dict`, :func:`from_toml`, every value checked;
- :mod:`~tsctl.scenario.options`: the command-line options of ``tsctl run``
  (:data:`OPTIONS`) and :func:`apply_overrides`;
- :mod:`~tsctl.scenario.build`: the path, timing law and reference of a scenario;
- :mod:`~tsctl.scenario.defaults`: the robot-dependent defaults (:func:`resolve`);
- :mod:`~tsctl.scenario.folder`, :mod:`~tsctl.scenario.summary`: the output folder
  and its ``summary.json``;
- :mod:`~tsctl.scenario.run`: :func:`run_scenario`, the one call behind ``tsctl run``;
- :mod:`~tsctl.scenario.on_robot`: :func:`run_on_robot` and :func:`dry_run`, a scenario on
  a real arm (``tsctl run --robot-host``, :mod:`tsctl.hardware`);
- :mod:`~tsctl.scenario.robots`: the tables of ``tsctl robots`` and ``tsctl inspect``.

This package only re-exports them.
"""

from .build import build_path, build_reference, build_timing, read_waypoints
from .controllers import (
    ALIASES,
    ControllerFactory,
    controller_names,
    expand_controllers,
    make_controller,
    register_controller,
)
from .defaults import resolve
from .folder import results_folder
from .on_robot import dry_run, format_dry_run, run_on_robot
from .options import (
    LABELS,
    OPTIONS,
    Option,
    apply_overrides,
    drop_dependents,
    help_text,
    parse_value,
)
from .parse import from_dict, from_toml, load_scenario
from .robots import describe_robot, format_description, format_robots, list_robots
from .run import load_estimate, plane_joints, run_scenario
from .spec import (
    ERROR_KEYS,
    GAIN_KEYS,
    PATH_KINDS,
    ROBOT_KEYS,
    RUN_KEYS,
    SECTIONS,
    TIMING_KINDS,
    GainSpec,
    HardwareSpec,
    PathSpec,
    RobotSpec,
    Scenario,
    TimingSpec,
    check_timing_keys,
    default_timing,
    timing_keys,
)
from .summary import format_summary
from .toml import PerJoint

__all__ = [
    "ALIASES",
    "ControllerFactory",
    "ERROR_KEYS",
    "GAIN_KEYS",
    "GainSpec",
    "HardwareSpec",
    "LABELS",
    "OPTIONS",
    "Option",
    "PATH_KINDS",
    "PathSpec",
    "PerJoint",
    "ROBOT_KEYS",
    "RUN_KEYS",
    "RobotSpec",
    "SECTIONS",
    "Scenario",
    "TIMING_KINDS",
    "TimingSpec",
    "apply_overrides",
    "build_path",
    "build_reference",
    "build_timing",
    "check_timing_keys",
    "controller_names",
    "default_timing",
    "describe_robot",
    "drop_dependents",
    "dry_run",
    "expand_controllers",
    "format_description",
    "format_dry_run",
    "format_robots",
    "format_summary",
    "from_dict",
    "from_toml",
    "help_text",
    "list_robots",
    "load_estimate",
    "load_scenario",
    "make_controller",
    "parse_value",
    "plane_joints",
    "read_waypoints",
    "register_controller",
    "resolve",
    "results_folder",
    "run_on_robot",
    "run_scenario",
    "timing_keys",
]

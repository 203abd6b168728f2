"""The ``tsctl`` command line: ``run``, ``robots``, ``inspect``, ``play`` and ``sweep``.

Each subcommand is a thin layer over one API call: ``run`` over
:func:`tsctl.scenario.run_scenario`, ``robots`` over :func:`tsctl.load_robot` on
:data:`tsctl.robot.presets.PRESETS`, ``inspect`` over :func:`tsctl.load_robot`, ``play`` over
:mod:`tsctl.viewer`, ``sweep`` over :func:`tsctl.sweep.run_sweep`. Exit codes: 0
success, 2 usage error (bad option, scenario or sweep value, unknown robot or joint,
missing input file, existing output folder or HTML file without ``--force``,
``--force`` on a folder that tsctl did not write), 1 runtime error (unreadable URDF,
output not writable, diverged simulation, missing extra), 130 interrupted (Ctrl-C),
143 terminated (SIGTERM); a sweep keeps its finished rows either way. Errors are one
line on stderr, with a traceback only under ``--debug``. See ``docs/cli.md``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import math
import signal
import sys
import threading
import time
import traceback
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ._version import __version__
from .exceptions import (
    ConfigError,
    FrameNotFound,
    JointError,
    MissingExtra,
    PathError,
    RobotNotFound,
    RunStopped,
    Terminated,
    TsctlError,
)
from .scenario import (
    ALIASES,
    OPTIONS,
    HardwareSpec,
    Option,
    Scenario,
    apply_overrides,
    controller_names,
    describe_robot,
    dry_run,
    format_description,
    format_dry_run,
    format_robots,
    format_summary,
    help_text,
    list_robots,
    load_estimate,
    load_scenario,
    parse_value,
    run_on_robot,
    run_scenario,
)
from .scenario.folder import play_target, scenario_file
from .viewer.playback import check_html_target  # no meshcat needed

PAGE_CHECK_HELP = ("do not load the written --html page in headless Chromium to check "
                   "that it renders (checked by default when a browser is found)")
ROBOT_OPTIONS = tuple(o for o in OPTIONS if o.group == "robot" and o.flag != "--robot")
"""The options that change how a robot loads: taken by every command that loads one."""

USAGE_ERRORS = (ConfigError, PathError, JointError, RobotNotFound, FrameNotFound)
"""Errors that mean the command line or scenario is wrong: exit code 2."""

log = logging.getLogger("tsctl")


class UsageError(Exception):
    """An argparse error, reported in one line with exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{message} (see '{self.prog} --help')")


def _common() -> _Parser:
    common = _Parser(add_help=False)
    out = common.add_argument_group("output")
    s = argparse.SUPPRESS
    out.add_argument("-v", "--verbose", action="count", default=s,
                     help="log progress (-vv: debug)")
    out.add_argument("-q", "--quiet", action="store_true", default=s,
                     help="no progress bar, table or warnings")
    out.add_argument("--json", action="store_true", default=s,
                     help="print a machine-readable summary on stdout")
    out.add_argument("--debug", action="store_true", default=s,
                     help="show tracebacks on errors")
    return common


def build_parser() -> argparse.ArgumentParser:
    """Build the ``tsctl`` parser: ``run``, ``robots``, ``inspect``, ``play``, ``sweep``."""
    common = _common()
    parser = _Parser(prog="tsctl", parents=[common], description="Motion control of "
                     "torque-constrained arms by online time-scaling of reference trajectories.")
    parser.add_argument("--version", action="version", version=f"tsctl {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for add in (_add_run, _add_robots, _add_inspect, _add_play, _add_sweep):
        add(sub, common)
    return parser


def _add_option(group: Any, option: Option) -> None:
    """One scenario option of :data:`tsctl.scenario.OPTIONS` as an argparse option."""
    kwargs: dict[str, Any] = {"metavar": option.metavar, "help": help_text(option),
                              "dest": option.key, "default": argparse.SUPPRESS}
    if option.choices:
        kwargs["choices"] = option.choices
        kwargs["metavar"] = "{" + ",".join(option.choices) + "}"
    if option.kind in ("joints", "map"):
        kwargs["action"] = "append"
    if option.kind in ("flag", "off"):  # no value: sets true, or false
        kwargs["action"] = "store_true" if option.kind == "flag" else "store_false"
        del kwargs["metavar"]
    group.add_argument(option.flag, **kwargs)


def _add_run(sub: Any, common: _Parser) -> None:
    """The ``run`` subcommand: a scenario file, the scenario options, the results folder."""
    run = sub.add_parser("run", parents=[common], help="run a scenario (default: the "
                         "paper's experiment) and write its results folder",
                         description="Run a scenario and write OUT/: scenario.toml, "
                         "<controller>.npz/.metrics.json, summary.json, figures/*.png.")
    run.add_argument("scenario", nargs="?", help="scenario TOML file (default: the paper's "
                     "experiment, plant masses +20 %%); options below override it")
    names = ", ".join(controller_names() + sorted(ALIASES) + ["all"])
    run.add_argument("--controller", metavar="NAME", help=f"controllers to run, "
                     f"comma-separated: {names} (default both)")
    groups: dict[str, Any] = {}
    for option in OPTIONS:
        group = groups.get(option.group) or groups.setdefault(
            option.group, run.add_argument_group(option.group))
        _add_option(group, option)
    out = run.add_argument_group("results")
    out.add_argument("--out", metavar="DIR", help="results folder (default "
                     "runs/<name>-<date>-<time>); never replaced without --force")
    out.add_argument("--force", action="store_true", help="replace an existing --out "
                     "results folder of tsctl, and an existing --html file")
    out.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    out.add_argument("--view", action="store_true", help="play the run in Meshcat afterwards")
    out.add_argument("--html", metavar="FILE", help="write a self-contained HTML animation")
    out.add_argument("--no-page-check", action="store_true", help=PAGE_CHECK_HELP)
    arm = groups.get("robot run") or run.add_argument_group("robot run")
    arm.add_argument("--dry-run", action="store_true", help="with --robot-host: check the "
                     "scenario against the arm's limits and its start pose, reading one "
                     "state, without moving; exit 0 if it would run, 2 if refused")
    arm.add_argument("--simulate", action="store_true", help="simulate the scenario even "
                     "if it names a robot ([hardware] host of a robot run's scenario.toml)")
    run.set_defaults(func=cmd_run)


def _add_robots(sub: Any, common: _Parser) -> None:
    """The ``robots`` subcommand."""
    robots = sub.add_parser("robots", parents=[common], help="list the robots tsctl loads")
    robots.set_defaults(func=cmd_robots)


def _add_inspect(sub: Any, common: _Parser) -> None:
    """The ``inspect`` subcommand: a robot and the robot options of ``run``."""
    insp = sub.add_parser("inspect", parents=[common], help="joints, limits, friction and "
                          "command gain of a robot; assumption (3) at q = 0")
    insp.add_argument("robot", help="preset name, example-robot-data name or FILE.urdf")
    robot_group = insp.add_argument_group("robot")
    for option in ROBOT_OPTIONS:  # the robot options of tsctl run, but --robot
        _add_option(robot_group, option)
    insp.set_defaults(func=cmd_inspect)


def _add_play(sub: Any, common: _Parser) -> None:
    """The ``play`` subcommand: a results folder, live or as HTML."""
    play = sub.add_parser("play", parents=[common], help="replay a results folder in "
                          "Meshcat, or write it as HTML")
    play.add_argument("result_dir", metavar="RESULT_DIR", help="a folder written by tsctl "
                      "run, or one result file (a sweep's saved run: OUT/runs/ID.npz)")
    play.add_argument("--speed", type=float, default=1.0, help="playback speed (default 1)")
    play.add_argument("--ghost", action="store_true", help="show the reference as a ghost arm")
    play.add_argument("--html", metavar="FILE", help="write an HTML animation instead")
    play.add_argument("--force", action="store_true", help="overwrite an existing --html file")
    play.add_argument("--no-page-check", action="store_true", help=PAGE_CHECK_HELP)
    play.add_argument("--fps", type=float, default=30.0, help="HTML frame rate (default 30)")
    play.add_argument("--controller", action="append", metavar="NAME",
                      help="only this controller (repeatable)")
    play.set_defaults(func=cmd_play)


def _add_sweep(sub: Any, common: _Parser) -> None:
    """The ``sweep`` subcommand (a thin layer over :func:`tsctl.sweep.run_sweep`)."""
    sweep = sub.add_parser("sweep", parents=[common], help="run many scenarios over axes "
                           "of scenario keys on Dask; write their table, summary, figures",
                           description="Run a sweep file's runs on a Dask cluster and "
                           "write OUT/: runs.csv, summary.json, figures/*.png "
                           "(docs/sweeps.md).")
    sweep.add_argument("sweep", metavar="SWEEP.toml", help="sweep file")
    sweep.add_argument("--out", metavar="DIR", help="output folder (default runs/<name>-sweep)")
    sweep.add_argument("--dry-run", action="store_true", help="list the runs and stop")
    sweep.add_argument("--resume", action="store_true", help="complete the table in --out, "
                       "skipping the runs it holds")
    sweep.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler "
                       "(tcp://host:8786); default: a local cluster")
    sweep.add_argument("--workers", type=int, metavar="N", help="local worker processes "
                       "(default: one per core)")
    sweep.add_argument("--save-runs", action="store_true", help="also write each run's "
                       ".npz into OUT/runs/")
    sweep.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    sweep.set_defaults(func=cmd_sweep)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``tsctl`` with ``argv`` (default ``sys.argv[1:]``); return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as error:
        print(f"tsctl: error: {error}", file=sys.stderr)
        return 2
    except SystemExit as done:  # --help, --version
        return int(done.code or 0)
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    opts = {k: getattr(args, k, d) for k, d in
            (("verbose", 0), ("quiet", False), ("json", False), ("debug", False))}
    vars(args).update(opts)
    handler = _configure_logging(args.verbose, args.quiet)
    previous = _catch_sigterm()
    try:
        with warnings.catch_warnings(record=True) as caught:
            code = args.func(args)
        for message in dict.fromkeys(str(w.message) for w in caught):  # each one once
            log.warning("%s", message)
        return code
    except Terminated:  # SIGTERM, handled as Ctrl-C is: partial output removed
        print("tsctl: terminated", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("tsctl: interrupted", file=sys.stderr)
        return 130
    except MemoryError as error:  # the machine's limit, not a bug: one line, exit 1
        if args.debug:
            traceback.print_exc()
        print(f"tsctl: error: out of memory ({_one_line(error)}); give smaller sizes "
              "(--duration, --rate, sweep axes) or free memory", file=sys.stderr)
        return 1
    except Exception as error:  # every error ends here, as one line
        if args.debug:
            traceback.print_exc()
        print(f"tsctl: error: {_one_line(error)}", file=sys.stderr)
        if isinstance(error, USAGE_ERRORS):
            return 2
        if not isinstance(error, (TsctlError, OSError)) and not args.debug:
            print("tsctl: this is a bug in tsctl; rerun with --debug for the traceback",
                  file=sys.stderr)
        return 1
    finally:
        log.removeHandler(handler)
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _on_sigterm(signum: int, frame: object) -> None:
    raise Terminated()


def _catch_sigterm() -> Any:
    """Turn SIGTERM into :class:`Terminated` (main thread only); return the old handler."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _on_sigterm)


def _one_line(error: BaseException) -> str:
    text = " ".join(str(error).split()) or type(error).__name__
    if isinstance(error, MissingExtra) and error.extra == "plots":
        text += ", or run without figures: --no-figures"
    if isinstance(error, OSError) and error.filename and error.strerror:
        text = f"{error.filename}: {error.strerror}"
    return text


class _Formatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        return f"tsctl: {record.levelname.lower()}: {record.getMessage()}"


def _configure_logging(verbose: int, quiet: bool) -> logging.Handler:
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_Formatter())
    log.addHandler(handler)
    log.propagate = False
    log.setLevel(logging.ERROR if quiet else
                 (logging.DEBUG if verbose > 1 else logging.INFO if verbose else logging.WARNING))
    return handler


def cmd_run(args: argparse.Namespace) -> int:
    """``tsctl run``: :func:`tsctl.scenario.run_scenario` on the scenario and options."""
    base = load_scenario(scenario_file(Path(args.scenario))) if args.scenario else \
        Scenario.paper()
    overrides = {o.key: parse_value(o, getattr(args, o.key)) for o in OPTIONS
                 if hasattr(args, o.key)}
    if args.controller is not None:
        overrides["run.controllers"] = [c.strip() for c in args.controller.split(",")]
    scenario = apply_overrides(base, overrides)
    if args.simulate:
        scenario = scenario.replace(hardware=HardwareSpec())
    if args.dry_run:
        return _dry_run(scenario, args)
    out = Path(args.out) if args.out else _default_out(scenario.name)
    if args.html:  # before the run, not after it
        check_html_target(Path(args.html), args.force)
    progress = sys.stderr.isatty() and not args.quiet
    if scenario.hardware.host:
        try:
            run_on_robot(scenario, out_dir=out, force=args.force, figures=not args.no_figures)
        except RunStopped as stopped:  # the steps recorded are on disk: one line says so
            print(f"tsctl: {_one_line(stopped)}", file=sys.stderr)
            if stopped.kind == "interrupted":  # SIGTERM 143, Ctrl-C 130, as for any run
                return 143 if stopped.terminated else 130
            return 1
    else:
        run_scenario(scenario, out_dir=out, force=args.force, progress=progress,
                     figures=not args.no_figures)
    summary = json.loads((out / "summary.json").read_text())
    summary["out"] = str(out)
    note = None
    if args.view or args.html:
        viewer = _viewer()
        if args.html:
            path, note = _write_html(viewer, out, args, force=args.force)
            summary["html"] = str(path)
        if args.view:
            viewer.play_run(out)
    if args.json:
        print(json.dumps(summary, indent=2))
    elif not args.quiet:
        print(format_summary(summary))
        if note:
            print(note)
    return 1 if summary.get("failed") else 0  # some controllers failed, the others kept


def _dry_run(scenario: Scenario, args: argparse.Namespace) -> int:
    """``tsctl run --dry-run``: the checks of a robot run, one state read, no motion."""
    if not scenario.hardware.host:
        raise ConfigError("--dry-run checks a run on a robot: give --robot-host HOST (or a "
                          "scenario with [hardware] host)")
    report = dry_run(scenario)
    print(json.dumps(report, indent=2) if args.json else format_dry_run(report))
    return 0 if report["ok"] else 2


def _write_html(viewer: Any, folder: Path, args: argparse.Namespace, **options: Any
                ) -> tuple[Path, str]:
    """Write the HTML animation of ``folder`` to ``--html`` and check it in a browser.

    Returns the file and a line saying whether it was checked; a page that does not
    render raises :class:`~tsctl.exceptions.ViewerError` (exit 1).
    """
    path = viewer.write_run_html(folder, Path(args.html), **options)
    if args.no_page_check:
        return path, f"wrote {path} (not checked in a browser: --no-page-check)"
    browser = viewer.check_page(path)
    if browser is None:
        return path, (f"wrote {path} (not checked: no Chromium on PATH; set "
                      "TSCTL_BROWSER or install it with scripts/install_chromium.sh)")
    return path, f"wrote {path} (it renders in {Path(browser).name})"


def _default_out(name: str) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out, k = Path("runs") / f"{name}-{stamp}", 1
    while out.exists():
        k += 1
        out = Path("runs") / f"{name}-{stamp}-{k}"
    return out


def _viewer() -> Any:
    try:
        viewer = importlib.import_module("tsctl.viewer")
    except Exception as error:  # absent, or failing to import: one line, exit 1
        raise TsctlError(f"the viewer (tsctl.viewer) is not available: {_one_line(error)}"
                         ) from error
    return viewer


def cmd_robots(args: argparse.Namespace) -> int:
    """``tsctl robots``: the presets (loaded for DOF and limits), then the other names."""
    rows = list_robots()
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(format_robots(rows))
    return 0


def cmd_inspect(args: argparse.Namespace) -> int:
    """``tsctl inspect ROBOT``: the robot as ``tsctl run --robot ROBOT`` loads it.

    With the same robot options as ``tsctl run``; then its table and (3) at q = 0.
    """
    overrides = {o.key: parse_value(o, getattr(args, o.key)) for o in ROBOT_OPTIONS
                 if hasattr(args, o.key)}
    scenario = apply_overrides(Scenario.paper(), {"robot.spec": args.robot, **overrides})
    info = describe_robot(load_estimate(scenario))
    print(json.dumps(info, indent=2) if args.json else format_description(info))
    return 0


def cmd_play(args: argparse.Namespace) -> int:
    """``tsctl play RESULT_DIR``: :func:`tsctl.viewer.play_run` or ``write_run_html``.

    ``RESULT_DIR`` may be one result file too (a sweep's saved run, ``OUT/runs/ID.npz``).
    """
    folder = play_target(Path(args.result_dir))
    for name in ("speed", "fps"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0):
            raise ConfigError(f"--{name} must be a finite number > 0, got {value:g}")
    if args.html:
        check_html_target(Path(args.html), args.force)
    viewer = _viewer()
    if args.html:
        extra = {"ghost": True} if args.ghost else {}
        _, note = _write_html(viewer, folder, args, fps=args.fps,
                              controllers=args.controller, force=args.force, **extra)
        if not args.quiet:
            print(note)
    else:
        viewer.play_run(folder, speed=args.speed, ghost=args.ghost,
                        controllers=args.controller)
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """``tsctl sweep SWEEP.toml``: :func:`tsctl.sweep.run_sweep` (``--dry-run``: its plan)."""
    from . import sweep
    from .exceptions import SweepInterrupted

    spec = sweep.load_sweep(args.sweep)
    if args.dry_run:
        print(sweep.format_plan(sweep.plan(spec)))
        return 0
    sweep.check_workers(args.workers, args.scheduler)
    out = Path(args.out) if args.out else Path("runs") / f"{spec.name}-sweep"
    try:
        summary = sweep.run_sweep(args.sweep, out, scheduler=args.scheduler,
                                  workers=args.workers, resume=args.resume,
                                  save_runs=args.save_runs,
                                  progress=sys.stderr.isatty() and not args.quiet,
                                  figures=not args.no_figures)
    except SweepInterrupted as stopped:  # SIGTERM 143, Ctrl-C 130, as before the cluster
        print(f"tsctl: {stopped}", file=sys.stderr)
        return 143 if stopped.terminated else 130
    summary["out"] = str(out)
    if args.json:
        print(json.dumps(summary, indent=2))
    elif not args.quiet:
        print(sweep.format_summary(summary) + f"\n  table {out / sweep.TABLE_NAME}")
    return 0

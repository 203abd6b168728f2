r"""Meshcat playback of runs: live at real time, or as one self-contained HTML file.

Needs the ``viewer`` extra (``pip install 'tsctl[viewer]'``). Each run's robot is drawn
with its visual meshes (or simple shapes when they do not resolve, with a
:class:`~tsctl.exceptions.MissingMeshWarning`), with the tool frame's desired
trace, from :math:`q_d(\sigma)`, beside its actual trace. Runs are placed side by
side, or overlaid with all but the first as translucent ghosts.

>>> write_run_html(Path("out"), Path("out/run.html"))   # doctest: +SKIP
>>> play_run(Path("out"), speed=0.5, ghost=True)          # doctest: +SKIP

Functions on folders (:func:`play_run`, :func:`write_run_html`) read the ``*.npz``
results written by ``tsctl run``; :func:`play` and :func:`write_html` take
:class:`~tsctl.Result` objects.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from ..exceptions import ConfigError, MissingExtra, TsctlError
from ..result import Result
from ..robot import Robot, load_robot

#: Default order of known controllers in a run folder (the others follow, sorted).
CONTROLLER_ORDER = ("time-scaling", "classical")


def _meshcat():
    try:
        import meshcat
    except ImportError as error:
        raise MissingExtra("meshcat", "viewer") from error
    return meshcat


MAX_PLAYBACK = 86_400.0  # [s] of wall time a live playback may last (a day)


def _check(results: Sequence[Result], robot: Robot, rate: float, what: str) -> list[Result]:
    results = list(results)
    if not results:
        raise ConfigError("no result to show; give at least one Result")
    if not (math.isfinite(rate) and rate > 0):
        raise ConfigError(f"{what} must be a finite number > 0, got {rate}")
    longest = max(res.duration for res in results)
    if what == "speed" and longest / rate > MAX_PLAYBACK:
        raise ConfigError(f"speed {rate:g} would play {longest:g} s of motion in "
                          f"{longest / rate / 3600:.3g} h; give a speed above "
                          f"{longest / MAX_PLAYBACK:.2g}")
    for res in results:
        if res.t.size == 0:
            raise ConfigError(f"result '{res.controller}' is empty: nothing to show")
        if res.q.shape[1] != robot.dof:
            raise ConfigError(f"result '{res.controller}' has {res.q.shape[1]} joints, robot "
                              f"{robot.name} has {robot.dof}; load the robot the run used")
    return results


def load_run(result_dir: Path, controllers: Sequence[str] | None = None
             ) -> tuple[list[Result], Robot]:
    """Load the results in ``result_dir`` (its ``*.npz``) and the robot they ran on.

    Parameters
    ----------
    result_dir:
        A folder written by ``tsctl run``, or one result file ``*.npz`` (a run of a
        sweep saved with ``--save-runs``: ``OUT/runs/<run id>.npz``).
    controllers:
        Controller names to keep, in this order; default all, time-scaling first.

    Raises
    ------
    ConfigError
        A requested controller has no result in the folder (the message lists those
        it has).
    TsctlError
        No result in the folder, or the results come from different robots.
    """
    result_dir = Path(result_dir)
    if result_dir.is_file() and result_dir.suffix == ".npz":
        return _load_file(result_dir, controllers)
    if not result_dir.is_dir():
        raise TsctlError(f"{result_dir} is not a folder; give the output folder of 'tsctl run'")
    found: dict[str, Result] = {}
    for path in sorted(result_dir.glob("*.npz")):
        res = Result.load(path)
        found.setdefault(res.controller or path.stem, res)
    if not found:
        raise TsctlError(f"no .npz result in {result_dir}; run 'tsctl run' into it first")
    if controllers is None:
        names = [c for c in CONTROLLER_ORDER if c in found]
        names += sorted(c for c in found if c not in names)
    else:
        names = list(controllers)
        missing = [c for c in names if c not in found]
        if missing:
            raise ConfigError(f"no result of controller '{missing[0]}' in {result_dir}; "
                              f"it has: {', '.join(sorted(found))}; choose among those")
    results = [found[c] for c in names]
    specs = {(r.info.get("robot_spec") or r.robot, tuple(r.joint_names)) for r in results}
    if len(specs) != 1:
        raise TsctlError(f"the results in {result_dir} come from different robots: "
                         f"{sorted(s for s, _ in specs)}; choose some with controllers=")
    spec, joints = specs.pop()
    return results, _run_robot(result_dir, spec, joints)


def _load_file(path: Path, controllers: Sequence[str] | None) -> tuple[list[Result], Robot]:
    """One result file and the robot it ran on.

    From ``<stem>.scenario.toml`` beside it (a sweep's saved run), else the
    ``scenario.toml`` of its folder (a run's), else the robot the result names.
    """
    result = Result.load(path)
    if controllers and list(controllers) != [result.controller]:
        raise ConfigError(f"{path} holds the result of controller '{result.controller}' only")
    spec = result.info.get("robot_spec") or result.robot
    own = path.with_name(f"{path.stem}.scenario.toml")
    if own.is_file():
        from ..scenario import from_toml, load_estimate

        return [result], load_estimate(from_toml(own))
    return [result], _run_robot(path.parent, spec, result.joint_names)


def _run_robot(result_dir: Path, spec: str, joints: Sequence[str]) -> Robot:
    """The robot of a results folder, as the run loaded it.

    From the folder's ``scenario.toml``, which holds the run's joints and limit
    overrides (``--torque-limit`` on a URDF without effort limits); a folder without
    one (results saved by the API) loads ``spec`` with ``joints``.
    """
    toml = result_dir / "scenario.toml"
    if toml.is_file():
        from ..scenario import from_toml, load_estimate

        return load_estimate(from_toml(toml))
    return load_robot(spec, joints=list(joints) or None)


def check_html_target(html_path: Path, force: bool = False) -> None:
    """Raise :class:`ConfigError` if ``html_path`` is a folder, or exists and not ``force``."""
    html_path = Path(html_path)
    if html_path.is_dir():
        raise ConfigError(f"--html {html_path} is a folder; give the name of an HTML file")
    if (html_path.exists() or html_path.is_symlink()) and not force:
        raise ConfigError(f"--html file {html_path} exists; pass --force (force=True) to "
                          "overwrite it, or choose another file")


def write_html(results: Sequence[Result], robot: Robot, html_path: Path,
               fps: float = 30.0, *, ghost: bool = False, force: bool = False) -> Path:
    """Write one self-contained HTML file that plays ``results`` of ``robot``.

    The file inlines Meshcat's viewer and the scene (see :mod:`tsctl.viewer.html`): it
    plays offline, with Meshcat's play, pause and time controls.

    Parameters
    ----------
    results:
        Runs of ``robot``.
    robot:
        The robot the runs used (its meshes are embedded).
    html_path:
        File to write; its folder is created.
    fps:
        Animation frame rate [1/s]; the size grows linearly with it.
    ghost:
        Overlay the runs, the first solid, instead of side by side.
    force:
        Overwrite ``html_path`` if it exists; without it an existing file is a
        :class:`ConfigError` and is left as it was.

    Returns
    -------
    Path
        ``html_path``.
    """
    check_html_target(html_path, force)
    meshcat = _meshcat()
    results = _check(results, robot, fps, "fps")
    fps = min(fps, max(res.rate for res in results))  # a frame per recorded step at most
    from .html import HtmlWindow, animation_command, legend_html
    from .scene import build_scene

    window = HtmlWindow()
    vis = meshcat.Visualizer(window=window)
    scene = build_scene(vis, results, robot, ghost=ghost, fps=fps, share=window.share)
    window.send(animation_command(scene, fps))
    html_path = Path(html_path)
    html_path.parent.mkdir(parents=True, exist_ok=True)
    title = f"tsctl: {robot.name}, " + " vs ".join(scene.labels)
    page = window.html(title, legend_html(scene))
    try:  # "x": fail if the file appeared meanwhile, rather than overwrite it
        with open(html_path, "w" if force else "x", encoding="utf-8") as stream:
            stream.write(page)
    except FileExistsError:
        check_html_target(html_path, force)
        raise
    return html_path


def play(results: Sequence[Result], robot: Robot, *, speed: float = 1.0,
         ghost: bool = False, fps: float = 60.0, wait: bool | None = None,
         viewer=None) -> None:
    """Play ``results`` of ``robot`` live in Meshcat at real time times ``speed``.

    Starts a Meshcat server (printing its URL) unless ``viewer`` is given, draws the
    scene, then streams the motion; blocks until the longest run has played. Frames
    that fall behind the wall clock are skipped.

    Parameters
    ----------
    results:
        Runs of ``robot``.
    robot:
        The robot the runs used.
    speed:
        Playback speed factor: 1 is real time, 0.5 half speed.
    ghost:
        Overlay the runs, the first solid, instead of side by side.
    fps:
        Maximum frames per second sent [1/s].
    wait:
        Wait for a browser to open the URL before playing; default: only when
        standard input is a terminal.
    viewer:
        An existing ``meshcat.Visualizer`` to draw into.
    """
    meshcat = _meshcat()
    results = _check(results, robot, speed, "speed")
    _check(results, robot, fps, "fps")
    fps = min(fps, max(res.rate for res in results))  # a frame per recorded step at most
    from .scene import build_scene

    vis = viewer if viewer is not None else meshcat.Visualizer()
    scene = build_scene(vis, results, robot, ghost=ghost, fps=fps)
    _show(vis, scene, 0)
    if wait if wait is not None else sys.stdin is not None and sys.stdin.isatty():
        print("Open the URL above in a browser to start the playback.")
        vis.wait()
    start = time.perf_counter()
    shown = 0
    while shown < len(scene.times) - 1:
        elapsed = (time.perf_counter() - start) * speed
        due = min(len(scene.times) - 1,
                  int(scene.times.searchsorted(elapsed, side="right")) - 1)
        if due > shown:
            shown = due
            _show(vis, scene, shown)
        else:
            time.sleep(max(0.0, (scene.times[shown + 1] - elapsed) / speed))


def _show(vis, scene, k: int) -> None:
    for track in scene.tracks:
        vis[track.path].set_transform(track.poses[k])


def play_run(result_dir: Path, speed: float = 1.0, ghost: bool = False,
             controllers: Sequence[str] | None = None) -> None:
    """Play the runs in ``result_dir`` live in Meshcat (see :func:`play`).

    Prints the viewer URL and blocks until the playback is done.

    Parameters
    ----------
    result_dir, controllers:
        The runs, as :func:`load_run` reads them.
    speed, ghost:
        As for :func:`play`.
    """
    results, robot = load_run(result_dir, controllers)
    play(results, robot, speed=speed, ghost=ghost)


def write_run_html(result_dir: Path, html_path: Path, fps: float = 30.0,
                   controllers: Sequence[str] | None = None, *, ghost: bool = False,
                   force: bool = False) -> Path:
    """Write the self-contained HTML of the runs in ``result_dir`` (see :func:`write_html`).

    Parameters
    ----------
    result_dir, controllers:
        The runs, as :func:`load_run` reads them.
    html_path, fps, ghost, force:
        As for :func:`write_html`; ``html_path`` is checked before the runs are read.
    """
    check_html_target(html_path, force)
    results, robot = load_run(result_dir, controllers)
    return write_html(results, robot, html_path, fps=fps, ghost=ghost, force=force)

"""What a new user meets first: the install, the robots by name, replays, failures.

Each test here reproduces one finding of a new user's trial run (issue 16) and failed
before its fix.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tsctl
from tsctl.robot.presets import PRESETS

SOURCES = Path(tsctl.__file__).parent
KERNEL_CALL = ("from tsctl.control.scaling_bounds import select_scaling_acceleration as f; "
               "f(0.0, -1.0, 1.0)")


@pytest.fixture(scope="module")
def installed_copy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of tsctl in a fresh ``site`` folder, as ``pip install .`` would place it."""
    site = tmp_path_factory.mktemp("site")
    shutil.copytree(SOURCES, site / "tsctl", ignore=shutil.ignore_patterns("__pycache__"))
    return site


def run_kernel(site: Path, home: Path, **env: str) -> None:
    """Import the copy and compile one cached kernel, with ``HOME=home`` and ``env``."""
    clean = {k: v for k, v in os.environ.items()
             if k not in ("NUMBA_CACHE_DIR", "XDG_CACHE_HOME", "PYTHONPATH")}
    clean.update(HOME=str(home), PYTHONPATH=str(site), **env)
    subprocess.run([sys.executable, "-c", KERNEL_CALL], env=clean, check=True,
                   cwd=home.parent)


def cache_files(folder: Path) -> list[Path]:
    return list(folder.rglob("*.nbi")) if folder.exists() else []


@pytest.mark.parametrize("setting", ["default", "xdg", "numba"])
def test_numba_cache_never_beside_the_installed_sources(installed_copy: Path, tmp_path: Path,
                                                        setting: str) -> None:
    """Item 1: the kernel cache goes to the user's cache folder, not ``site-packages/tsctl``.

    Cache files beside an installed copy survive ``pip uninstall`` and turn the folder
    into a namespace package that shadows a later editable install.
    """
    home = tmp_path / "home"
    home.mkdir()
    env = {"default": {}, "xdg": {"XDG_CACHE_HOME": str(tmp_path / "xdg")},
           "numba": {"NUMBA_CACHE_DIR": str(tmp_path / "mine")}}[setting]
    expected = {"default": home / ".cache" / "tsctl" / "numba",
                "xdg": tmp_path / "xdg" / "tsctl" / "numba", "numba": tmp_path / "mine"}[setting]
    run_kernel(installed_copy, home, **env)
    assert cache_files(installed_copy) == []
    assert cache_files(expected), f"no numba cache under {expected}"


def test_the_cache_folder_follows_every_kernel_source(installed_copy: Path,
                                                     tmp_path: Path) -> None:
    """A change of any kernel module is a new cache folder.

    A kernel compiles in the kernels it calls: with numba's own per-file check a cached
    caller would keep running the old callee.
    """
    from tsctl.numba_cache import kernel_key

    package = tmp_path / "edited" / "tsctl"
    shutil.copytree(installed_copy / "tsctl", package)
    key = kernel_key(package)
    assert key == kernel_key(installed_copy / "tsctl")
    (package / "exceptions.py").write_text((package / "exceptions.py").read_text() + "\n")
    assert kernel_key(package) == key  # no kernel there
    callee = package / "control" / "kernels.py"
    callee.write_text(callee.read_text().replace("HOLD_BAND = 1e-4", "HOLD_BAND = 2e-4"))
    assert kernel_key(package) != key
    home = tmp_path / "home"
    home.mkdir()
    run_kernel(installed_copy, home)
    assert cache_files(home / ".cache" / "tsctl" / "numba" / kernel_key(installed_copy / "tsctl"))


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    from tsctl.cli import main

    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_every_listed_name_loads_its_own_files() -> None:
    """Item 2: a name never loads another robot's files (``ur3`` gave ``ur5_robot.urdf``).

    Every fixed-base name of ``tsctl robots`` resolves to a loader whose URDF is named
    after it, or to the only loader registered under it; ``ur3`` loads the UR3.
    """
    from tsctl.robot import erd
    from tsctl.scenario import list_robots

    table = erd.robots()
    for row in list_robots():
        name = row["source"]
        if not row["loadable"] or name not in table:
            continue
        cls = erd.loader_class(name)
        stem = Path(cls.urdf_filename).stem
        shared = [n for n, c in table.items() if c is cls and n != name]
        assert stem.startswith(name) or not shared, (name, cls.__name__, shared)
    ur3, ur5 = tsctl.load_robot("ur3"), tsctl.load_robot("ur5")
    assert ur3.urdf_path.name == "ur3_robot.urdf"
    mass = [sum(i.mass for i in r.model.inertias) for r in (ur3, ur5)]
    assert mass[0] < 0.6 * mass[1], mass  # UR3 ~11 kg of links, UR5 ~18 kg


def test_ur3_preset_has_the_ur3_torques() -> None:
    """Item 2: ur3_robot.urdf carries the UR10's efforts; the preset has the UR3's rated ones."""
    robot = tsctl.load_robot("ur3")
    assert robot.torque_limit.tolist() == [56.0, 56.0, 28.0, 12.0, 12.0, 12.0]


def test_robots_marks_models_that_need_options(capsys: pytest.CaptureFixture[str]) -> None:
    """Smaller: models without effort limits are marked; so100/so101 are loadable arms."""
    code, out, _ = cli(capsys, "robots")
    assert code == 0
    sections = out.split("\n\n")
    fixed = next(s for s in sections if s.startswith("other example-robot-data"))
    needs = next(s for s in sections if "without an effort limit" in s)
    floating = next(s for s in sections if s.startswith("floating base"))
    assert "double_pendulum" in needs and "double_pendulum" not in fixed
    assert "--torque-limit" in needs
    for arm in ("so100", "so101"):
        assert arm in fixed and arm not in floating
    robot = tsctl.load_robot("so100")
    assert robot.dof == 6 and robot.model.joints[1].shortname() != "JointModelFreeFlyer"


def test_loader_failures_are_one_line_errors() -> None:
    """A model example-robot-data cannot build here is a TsctlError, not an ImportError."""
    with pytest.raises(tsctl.TsctlError, match="cassie"):
        tsctl.load_robot("cassie")


def test_inspect_takes_the_robot_options(capsys: pytest.CaptureFixture[str]) -> None:
    """Item 4: ``inspect`` loads a URDF without effort limits given ``--torque-limit``."""
    code, _, err = cli(capsys, "inspect", "double_pendulum")
    assert code == 2 and "--torque-limit" in err
    code, out, err = cli(capsys, "inspect", "double_pendulum", "--torque-limit", "5",
                         "--command-gain", "joint2=2")
    assert code == 0, err
    rows = {line.split()[0]: line.split() for line in out.splitlines()
            if line.strip().startswith("joint")}
    assert rows["joint1"][5] == "5"  # name, lower, .., upper, v max, tau_max, K, u_max
    assert rows["joint2"][6:8] == ["2", "2.5"]
    code, out, err = cli(capsys, "inspect", "ur5", "--joints",
                         "shoulder_lift_joint,elbow_joint")
    assert code == 0 and out.startswith("ur5: 2 controlled joints"), err


DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def slider_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """A short run of the slider arm (prismatic 'lift', revolute 'swing'): folder, table."""
    from tsctl.scenario import Scenario, apply_overrides, format_summary, run_scenario

    out = tmp_path_factory.mktemp("slider") / "run"
    scenario = apply_overrides(Scenario.paper(), {"robot.spec": str(DATA / "slider_arm.urdf"),
                                                  "run.duration": 0.3})
    run_scenario(scenario, out_dir=out, figures=False)
    import json

    summary = json.loads((out / "summary.json").read_text())
    summary["out"] = str(out)
    return out, format_summary(summary)


def test_prismatic_units_in_inspect(capsys: pytest.CaptureFixture[str]) -> None:
    """Item 7: a prismatic joint's position, speed and force are in m, m/s and N."""
    code, out, err = cli(capsys, "inspect", str(DATA / "slider_arm.urdf"))
    assert code == 0, err
    lift = next(line for line in out.splitlines() if line.strip().startswith("lift"))
    swing = next(line for line in out.splitlines() if line.strip().startswith("swing"))
    assert "prismatic: m, m/s, N," in lift and "N·m" not in lift
    assert "revolute: rad, rad/s, N·m" in swing
    assert "u in N|N·m" in out


def test_prismatic_units_in_table_and_figures(slider_run: tuple[Path, str]) -> None:
    """Item 7: the summary table and the figures label a prismatic joint in m and N."""
    pytest.importorskip("matplotlib")
    from tsctl import plots
    from tsctl.result import Result

    folder, table = slider_run
    assert "RMS e [m|rad]" in table
    res = Result.load(folder / "time-scaling.npz")
    assert res.info["joint_kinds"] == ["prismatic", "revolute"]
    assert [plots.position_unit(res, i) for i in (0, 1)] == ["m", "rad"]
    assert [plots.command_unit(res, i) for i in (0, 1)] == ["N", "N·m"]
    path = plots.plot_errors({"time-scaling": res}, folder / "e.png")
    assert path.is_file()


def test_run_header_of_a_finite_task_with_a_payload(tmp_path: Path) -> None:
    """Smaller: the header gives the time a finite task ran, and names the payload."""
    from tsctl.scenario import Scenario, apply_overrides, format_summary, run_scenario

    scenario = apply_overrides(Scenario.paper(), {
        "path.kind": "point-to-point", "run.duration": 10.0,
        "run.controllers": ["time-scaling"]})
    run_scenario(scenario, out_dir=tmp_path / "p2p", figures=False)
    import json

    summary = json.loads((tmp_path / "p2p" / "summary.json").read_text())
    summary["out"] = str(tmp_path / "p2p")
    head = format_summary(summary).splitlines()[0]
    ran = tsctl.Result.load(tmp_path / "p2p" / "time-scaling.npz")
    ended = len(ran.t) / ran.rate  # the task's settle, about 2.35 s of the 10 s allowed
    assert ended < 3.0 and ran.finished
    assert f"{ended:.3g} s of at most 10 s (finite task)" in head and "10 s at" not in head, head
    summary["scenario"]["model_error"].update(payload_mass=0.2, payload_frame="tool")
    head = format_summary(summary).splitlines()[0]
    assert "payload 0.2 kg at tool" in head, head


def test_a_run_that_needed_overrides_replays(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    """Item 3: the results folder holds the robot options the run needed.

    double_pendulum has no effort limits; its run with ``--torque-limit`` replays and
    exports with ``play`` and ``run --html``, with the run's limits.
    """
    pytest.importorskip("meshcat")
    from tsctl.viewer import load_run

    out = tmp_path / "D"
    code, _, err = cli(capsys, "run", "--robot", "double_pendulum", "--torque-limit", "5",
                       "--duration", "0.2", "--no-figures", "--out", str(out),
                       "--html", str(tmp_path / "run.html"))
    assert code == 0, err
    assert (tmp_path / "run.html").stat().st_size > 10_000
    code, out_text, err = cli(capsys, "play", str(out), "--html", str(tmp_path / "x.html"))
    assert code == 0, err
    _, robot = load_run(out)
    assert robot.torque_limit.tolist() == [5.0, 5.0]


class _Runaway(tsctl.TimeScalingController):
    """Time scaling whose state c runs off at 0.05 s (what the old bounds allowed)."""

    name = "runaway"

    def step(self, t: float, q, v):  # type: ignore[no-untyped-def]
        u = super().step(t, q, v)
        if t >= 0.05:
            self.diagnostics.c = -1e32
        return u


class _NaNCommand(tsctl.ComputedTorque):
    """Computed torque whose command turns NaN at 0.05 s."""

    name = "nan-command"

    def step(self, t: float, q, v):  # type: ignore[no-untyped-def]
        u = super().step(t, q, v)
        return u * float("nan") if t >= 0.05 else u


def test_a_diverging_controller_is_caught_and_named() -> None:
    """Item 5: the controller's divergence is named where it happens, not the plant's NaN."""
    from tsctl.exceptions import ControllerDiverged
    from tsctl.paths import Circle
    from tsctl.timing import PaperTiming

    robot = tsctl.load_robot("citedi_2dof")
    reference = tsctl.Reference(Circle(), PaperTiming())
    for cls, needle in ((_Runaway, "state c = -1e+32"), (_NaNCommand, "command u = nan")):
        with pytest.raises(ControllerDiverged, match=re.escape(needle)) as caught:
            tsctl.simulate(cls(robot, reference), robot, duration=0.3)
        assert caught.value.controller == cls.name
        assert caught.value.time == pytest.approx(0.05)
        assert f"controller '{cls.name}' diverged at t = 0.0500 s" in str(caught.value)


def test_the_other_controllers_keep_their_results(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """Item 5: a failed controller leaves the others' files and rows; the summary says why."""
    import json

    from tsctl.control import CONTROLLERS

    monkeypatch.setitem(CONTROLLERS, "nan-command", _NaNCommand)
    out = tmp_path / "D"
    code, stdout, err = cli(capsys, "run", "--controller", "classical,nan-command,time-scaling",
                            "--duration", "0.2", "--no-figures", "--out", str(out))
    assert code == 1, err
    assert (out / "classical.npz").is_file() and (out / "time-scaling.npz").is_file()
    assert not (out / "nan-command.npz").exists()
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["controllers"]) == {"classical", "time-scaling"}
    assert "controller 'nan-command' diverged" in summary["failed"]["nan-command"]
    assert "FAILED: nan-command: controller 'nan-command' diverged at t = 0.0500 s" in stdout
    assert "classical" in stdout and "time-scaling" in stdout


@pytest.mark.slow
@pytest.mark.parametrize("preset", [p.name for p in PRESETS])
def test_default_circle_saturates_the_classical_controller(preset: str) -> None:
    """Item 6: on every preset the default task is torque-limited under the nominal timing.

    The torque limits alone: a torque-rate limit (fr3, panda: 1000 N·m/s) is lifted out of
    reach, since under it the saturating classical controller diverges on these arms.
    """
    import warnings as w

    from tsctl.exceptions import DefaultPathWarning
    from tsctl.scenario import Scenario, apply_overrides, run_scenario

    scenario = apply_overrides(Scenario.paper(), {
        "robot.spec": preset, "run.duration": 3.0, "run.controllers": ["classical"],
        "model_error.mass_scale": 1.0, "robot.torque_rate_limit": 1e9})
    with w.catch_warnings():
        w.simplefilter("error", DefaultPathWarning)  # the rule reached its demand
        results = run_scenario(scenario, figures=False)
    metrics = results["classical"].metrics(3.0)
    assert max(metrics.saturation_fraction) > 0.02, metrics.saturation_fraction


def test_a_default_circle_that_cannot_saturate_says_so() -> None:
    """Item 6: where the limits are out of reach, the default says so (DefaultPathWarning)."""
    from tsctl.exceptions import DefaultPathWarning
    from tsctl.scenario import describe_robot

    robot = tsctl.load_robot(DATA / "slider_arm.urdf", torque_limits=1e5)
    with pytest.warns(DefaultPathWarning, match="does not reach its torque limits"):
        describe_robot(robot)


def test_viewer_colours_are_the_png_colours() -> None:
    """Smaller: each controller has one colour in the PNG figures and in the viewer."""
    pytest.importorskip("meshcat")
    import meshcat

    from tsctl import plots
    from tsctl.paths import Circle
    from tsctl.timing import PaperTiming
    from tsctl.viewer.html import HtmlWindow
    from tsctl.viewer.scene import build_scene

    robot = tsctl.load_robot("citedi_2dof")
    reference = tsctl.Reference(Circle(), PaperTiming())
    results = [tsctl.simulate(cls(robot, reference), robot, duration=0.05)
               for cls in (tsctl.TimeScalingController, tsctl.ComputedTorque)]
    scene = build_scene(meshcat.Visualizer(window=HtmlWindow()), results, robot)
    png = plots.controller_colors([r.controller for r in results])
    assert list(scene.colors) == [png[r.controller] for r in results]


def test_the_custom_path_example_of_the_docs_runs() -> None:
    """Smaller: docs/paths.md documents CustomPath and CustomTiming with an example that runs."""
    text = (Path(__file__).parents[1] / "docs" / "paths.md").read_text()
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    assert "CustomPath(" in code and "CustomTiming(" in code
    exec(compile(code, "docs/paths.md", "exec"), {})  # noqa: S102  (the docs' own example)


def test_live_play_places_the_camera_like_the_html_export() -> None:
    """Smaller: live ``play`` sends the camera the HTML export uses (one build_scene).

    Checked in a live Meshcat session too (a Chromium screenshot over the DevTools
    protocol after real time shows the framed arm); here the commands are compared.
    """
    pytest.importorskip("meshcat")
    import meshcat
    import umsgpack

    from tsctl.paths import Circle
    from tsctl.timing import PaperTiming
    from tsctl.viewer import play
    from tsctl.viewer.html import HtmlWindow
    from tsctl.viewer.scene import build_scene

    robot = tsctl.load_robot("ur5")
    reference = tsctl.Reference(Circle(center=robot.q_initial, radius=0.5, speed=2.0,
                                       joints=(1, 2)), PaperTiming())
    result = tsctl.simulate(tsctl.ComputedTorque(robot, reference), robot, duration=0.05)
    key = ("set_property", "/Cameras/default/rotated/<object>", "position")
    live, export = HtmlWindow(), HtmlWindow()
    play([result], robot, viewer=meshcat.Visualizer(window=live), wait=False, speed=100.0)
    build_scene(meshcat.Visualizer(window=export), [result], robot)
    positions = [umsgpack.unpackb(w._records[key][1])["value"] for w in (live, export)]
    assert positions[0] == positions[1]
    assert 0.5 < float(np.linalg.norm(positions[0])) < 10.0  # [m] near the arm, not the default


def test_a_missing_texture_is_said(tmp_path: Path) -> None:
    """HTML export: an OBJ whose MTL names a texture that is not there warns, naming it."""
    pytest.importorskip("meshcat")
    from tsctl.exceptions import MissingMeshWarning
    from tsctl.viewer.geometry import Part
    from tsctl.viewer.objects import part_object

    (tmp_path / "m.mtl").write_text("newmtl a\nmap_Kd gone.png\n")
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nusemtl a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    part = Part(kind="mesh", name="m", joint=1, placement=np.eye(4), color=(1, 1, 1, 1),
                mesh_path=str(tmp_path / "m.obj"), scale=(1.0, 1.0, 1.0))
    with pytest.warns(MissingMeshWarning, match="gone.png"):
        part_object(part)

"""The tsctl command line, in process through main(argv) and once as a real subprocess.

Every bad input of the CLI issue has a test asserting the one-line message and the exit
code: 2 for usage errors, 1 for runtime errors, and no traceback without --debug.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import types
from pathlib import Path

import pytest

import tsctl.scenario.robots as scenario_robots
from tsctl.cli import main
from tsctl.robot.presets import PRESETS

QUICK = ["--duration", "1", "--no-figures"]
Cap = pytest.CaptureFixture[str]
MP = pytest.MonkeyPatch

ARM = """<?xml version="1.0"?>
<robot name="arm2">
  <link name="base"/>
  <link name="upper">
    <inertial><origin xyz="0.2 0 0"/><mass value="{m}"/>
      <inertia ixx="0.001" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="fore">
    <inertial><origin xyz="0.15 0 0"/><mass value="{m}"/>
      <inertia ixx="0.001" iyy="0.005" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <axis xyz="0 1 0"/><limit lower="-2.5" upper="2.5" effort="{e1}" velocity="6"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="{e2}" velocity="6"/></joint>
</robot>
"""


def arm(tmp_path: Path, e1: float = 20.0, e2: float = 8.0, m: float = 1.0,
        name: str = "arm2.urdf") -> Path:
    """A vertical two-link arm (gravity loads both joints) written as a URDF file."""
    path = tmp_path / name
    path.write_text(ARM.format(e1=e1, e2=e2, m=m))
    return path


def run(capsys: Cap, *argv: str) -> tuple[int, str, str]:
    """Exit code, stdout and stderr of ``tsctl argv``."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def error_line(err: str) -> str:
    """The single error line; fails if stderr holds more, or a traceback."""
    lines = [x for x in err.strip().splitlines() if x]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("tsctl: error: "), err
    return lines[0]


def test_main_job_writes_the_paper_folder(tmp_path: Path, capsys: Cap) -> None:
    """'tsctl run' runs both controllers on the paper scenario: files, figures, table.

    Time-scaling cuts the RMS error of the last 3 s several times over, with c near 0.73.
    """
    out = tmp_path / "paper"
    code, stdout, err = run(capsys, "run", "--out", str(out))
    assert code == 0, err
    names = sorted(p.name for p in out.iterdir())
    assert names == ["classical.metrics.json", "classical.npz", "figures", "scenario.toml",
                     "summary.json", "time-scaling.metrics.json", "time-scaling.npz",
                     "tsctl-folder.json"]
    assert sorted(p.name for p in (out / "figures").iterdir()) == [
        "commands.png", "errors.png", "joint_space.png", "phase_plane.png", "scaling.png"]
    summary = json.loads((out / "summary.json").read_text())
    classical = summary["controllers"]["classical"]
    scaled = summary["controllers"]["time-scaling"]
    assert classical["rms_error"] > 3 * scaled["rms_error"]
    assert 0.65 < scaled["c_final"] < 0.8
    assert "controller" in stdout and "RMS e [rad]" in stdout
    assert f"{classical['rms_error']:.3f}" in stdout and f"{scaled['rms_error']:.3f}" in stdout
    assert "masses x1.2" in stdout
    assert "errors over the last 3 s (t = 7-10 s)" in stdout


def test_resolved_scenario_reproduces_the_run(tmp_path: Path, capsys: Cap) -> None:
    """'tsctl run OUT/scenario.toml' gives the same metrics as the run that wrote it."""
    code, _, err = run(capsys, "run", *QUICK, "--robot", str(arm(tmp_path)), "--out",
                       str(tmp_path / "a"), "--json")
    assert code == 0, err
    code, _, err = run(capsys, "run", str(tmp_path / "a" / "scenario.toml"), "--out",
                       str(tmp_path / "b"), "--no-figures", "-q")
    assert code == 0, err
    a, b = (json.loads((tmp_path / x / "summary.json").read_text()) for x in "ab")
    assert a["controllers"] == b["controllers"] and a["scenario"] == b["scenario"]


@pytest.mark.parametrize("spec", ["panda", "ur5", "FILE"])
def test_run_with_defaults_on_other_arms(spec: str, tmp_path: Path, capsys: Cap) -> None:
    """--robot panda, ur5 and a URDF file run with the default circle."""
    spec = str(arm(tmp_path)) if spec == "FILE" else spec
    code, out, err = run(capsys, "run", *QUICK, "--robot", spec, "--out",
                         str(tmp_path / "o"), "--json")
    assert code == 0, err
    summary = json.loads(out)
    assert summary["scenario"]["path"]["kind"] == "circle"
    assert len(summary["scenario"]["path"]["joints"]) == 2
    assert set(summary["controllers"]) == {"classical", "time-scaling"}


def test_options_override_a_scenario_file(tmp_path: Path, capsys: Cap) -> None:
    """Options on the command line win over the scenario file's values."""
    file = tmp_path / "s.toml"
    file.write_text('[run]\nduration = 0.5\ncontrollers = ["classical"]\n'
                    "[gains]\nkp = 50.0\n")
    code, out, err = run(capsys, "run", str(file), "--kp", "60", "--no-figures", "--out",
                         str(tmp_path / "o"), "--json")
    assert code == 0, err
    scenario = json.loads(out)["scenario"]
    assert scenario["gains"]["kp"] == 60.0 and scenario["run"]["duration"] == 0.5
    assert scenario["run"]["controllers"] == ["classical"]


def test_point_to_point_and_waypoints(tmp_path: Path, capsys: Cap) -> None:
    """A point-to-point and a waypoint path run, finishing with a time ratio in the table."""
    code, out, err = run(capsys, "run", *QUICK, "--path", "point-to-point", "--duration",
                         "4", "--out", str(tmp_path / "p"))
    assert code == 0, err
    assert "time ratio" in out
    wp = tmp_path / "wp.csv"
    wp.write_text("joint1,joint2\n1.0,0.0\n0.6,0.4\n0.2,0.2\n")
    code, out, err = run(capsys, "run", *QUICK, "--waypoints", str(wp), "--out",
                         str(tmp_path / "w"), "--json")
    assert code == 0, err
    assert json.loads(out)["scenario"]["path"]["points"][1] == [0.6, 0.4]


def test_one_joint_point_to_point(tmp_path: Path, capsys: Cap) -> None:
    """A point-to-point move of one controlled joint runs, given its ends or not."""
    code, out, err = run(capsys, "run", "--robot", "ur5", "--joints", "elbow_joint", "--path",
                         "point-to-point", "--start", "0", "--goal", "1", "--duration", "3",
                         "--out", str(tmp_path / "a"), "--json")
    assert code == 0, err
    summary = json.loads(out)
    assert summary["joint_names"] == ["elbow_joint"]
    assert summary["scenario"]["path"]["goal"] == [1.0]
    assert "figures/errors.png" in summary["files"]["figures"]
    code, out, err = run(capsys, "run", *QUICK, "--robot", "ur5", "--joints", "elbow_joint",
                         "--path", "point-to-point", "--out", str(tmp_path / "b"), "--json")
    assert code == 0, err
    path = json.loads(out)["scenario"]["path"]
    assert len(path["start"]) == 1 and path["goal"][0] - path["start"][0] > 0


def test_joint_space_figure_shows_the_joints_the_path_moves(
        tmp_path: Path, monkeypatch: MP, capsys: Cap) -> None:
    """UR5 point-to-point moves shoulder_lift and elbow (1, 2): the plane figure shows those."""
    import tsctl.plots

    seen = []
    real = tsctl.plots.paper_figures

    def spy(*args: object, **kwargs: object) -> object:
        seen.append(kwargs["joints"])
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(tsctl.plots, "paper_figures", spy)
    code, _, err = run(capsys, "run", "--robot", "ur5", "--path", "point-to-point",
                       "--duration", "0.5", "--out", str(tmp_path / "o"), "-q")
    assert code == 0, err
    assert seen == [(1, 2)] and (tmp_path / "o" / "figures" / "joint_space.png").is_file()


def test_footer_states_the_window_the_errors_cover(tmp_path: Path, capsys: Cap) -> None:
    """A 1 s run with a 5 s metrics window: the errors cover the whole run, and it says so."""
    code, out, err = run(capsys, "run", *QUICK, "--metrics-window", "5", "--out",
                         str(tmp_path / "o"))
    assert code == 0, err
    assert "errors over the whole run (t = 0-1 s; shorter than the 5 s metrics window)" in out
    assert "last 5 s" not in out


def test_each_warning_is_printed_once(tmp_path: Path, capfd: pytest.CaptureFixture[str]
                                      ) -> None:
    """A failed assumption (3) is warned once on stderr, under the table and in summary.json.

    Both controllers check (3) when built, so the same warning arises twice.
    """
    code = main(["run", *QUICK, "--robot", "ur5", "--torque-limit", "shoulder_lift_joint=5",
                 "--out", str(tmp_path / "o")])
    out, err = capfd.readouterr()
    assert code == 0, err
    needle = "assumption (3) fails on joint 'shoulder_lift_joint'"
    assert err.count(needle) == 1 and err.count("tsctl: warning:") == 1, err
    assert out.count(needle) == 1
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert len(summary["warnings"]) == 1 and needle in summary["warnings"][0]


def test_identical_warnings_from_two_places_print_once(monkeypatch: MP, capsys: Cap) -> None:
    """The CLI prints each distinct warning message once, wherever it was raised."""
    import warnings

    import tsctl.cli

    def twice(args: object) -> int:
        warnings.warn("the same thing", UserWarning, stacklevel=1)
        warnings.warn("the same thing", UserWarning, stacklevel=1)
        warnings.warn("another thing", UserWarning, stacklevel=1)
        return 0

    monkeypatch.setattr(tsctl.cli, "cmd_robots", twice)
    code, _, err = run(capsys, "robots")
    assert code == 0
    assert err.splitlines() == ["tsctl: warning: the same thing",
                                "tsctl: warning: another thing"]


def test_quiet_prints_nothing_and_verbose_logs(tmp_path: Path, capsys: Cap) -> None:
    """--quiet leaves stdout empty; -v logs each controller's run on stderr."""
    code, out, err = run(capsys, "run", *QUICK, "-q", "--out", str(tmp_path / "q"))
    assert code == 0 and out == "" and err == ""
    code, out, err = run(capsys, "run", *QUICK, "-v", "--out", str(tmp_path / "v"))
    assert code == 0 and "tsctl: info: running classical on citedi_2dof" in err


def test_robots_lists_presets_then_other_models(monkeypatch: MP, capsys: Cap) -> None:
    """Presets with DOF and torque limits first; floating-base models marked not loadable."""
    monkeypatch.setattr(scenario_robots, "PRESETS", PRESETS[:1])
    code, out, err = run(capsys, "robots")
    assert code == 0, err
    assert out.index("citedi_2dof") < out.index("floating base, not loadable")
    assert "citedi_2dof    2  0.751-4" in out
    floating = out.split("floating base, not loadable")[1]
    assert "anymal" in floating and "talos" in floating
    code, out, _ = run(capsys, "robots", "--json")
    rows = {r["name"]: r for r in json.loads(out)}
    assert rows["citedi_2dof"]["dof"] == 2 and rows["anymal"]["loadable"] is False


def test_inspect_shows_joints_limits_and_assumption_3(tmp_path: Path, capsys: Cap) -> None:
    """Inspect lists K, u_max and friction; (3) holds on the paper arm, fails when weak."""
    code, out, err = run(capsys, "inspect", "citedi_2dof")
    assert code == 0, err
    assert "joint2" in out and "0.3753" in out and "N·m/V" in out
    assert "at q = 0: holds" in out
    code, out, err = run(capsys, "inspect", str(arm(tmp_path, e1=1.0, e2=8.0)))
    assert code == 0, err
    assert "at q = 0: FAILS" in out and "joint shoulder" in out


def test_play_calls_the_viewer(tmp_path: Path, monkeypatch: MP, capsys: Cap) -> None:
    """'play DIR --html F' calls tsctl.viewer.write_run_html; 'play DIR' calls play_run."""
    calls = []
    fake = types.ModuleType("tsctl.viewer")
    fake.write_run_html = lambda d, h, fps, controllers, force: calls.append(
        ("html", d, h, fps, force)) or h
    fake.play_run = lambda d, speed, ghost, controllers: calls.append(("play", d, speed, ghost))
    fake.check_page = lambda page: calls.append(("check", page)) and None
    monkeypatch.setitem(sys.modules, "tsctl.viewer", fake)
    code, _, err = run(capsys, "run", *QUICK, "--out", str(tmp_path / "r"), "-q")
    assert code == 0, err
    code, _, err = run(capsys, "play", str(tmp_path / "r"), "--html", str(tmp_path / "x.html"),
                       "--fps", "12")
    assert code == 0, err
    code, _, err = run(capsys, "play", str(tmp_path / "r"), "--speed", "2", "--ghost")
    assert code == 0, err
    assert calls == [("html", tmp_path / "r", tmp_path / "x.html", 12.0, False),
                     ("check", tmp_path / "x.html"), ("play", tmp_path / "r", 2.0, True)]


def test_html_without_a_browser_is_written_and_said_unchecked(
        tmp_path: Path, monkeypatch: MP, capsys: Cap) -> None:
    """With no browser, 'play --html' writes the page and says it was not checked."""
    pytest.importorskip("meshcat")
    monkeypatch.setenv("TSCTL_BROWSER", "no-such-browser-tsctl")
    code, _, err = run(capsys, "run", *QUICK, "--out", str(tmp_path / "r"), "-q")
    assert code == 0, err
    code, out, err = run(capsys, "play", str(tmp_path / "r"), "--html", str(tmp_path / "x.html"))
    assert code == 0, err
    assert "not checked: no Chromium" in out and (tmp_path / "x.html").stat().st_size > 10_000
    code, out, err = run(capsys, "play", str(tmp_path / "r"), "--html", str(tmp_path / "y.html"),
                         "--no-page-check")
    assert code == 0 and "--no-page-check" in out, err


def test_an_existing_html_file_is_kept_unless_forced(tmp_path: Path, capsys: Cap) -> None:
    """'play --html F' and 'run --html F' refuse an existing F (exit 2) unless --force.

    run checks before it runs: no results folder is written when the HTML would fail.
    """
    pytest.importorskip("meshcat")
    code, _, err = run(capsys, "run", *QUICK, "--out", str(tmp_path / "r"), "-q")
    assert code == 0, err
    page = tmp_path / "x.html"
    page.write_text("mine")
    code, _, err = run(capsys, "play", str(tmp_path / "r"), "--html", str(page))
    assert code == 2 and f"--html file {page} exists; pass --force" in error_line(err)
    assert page.read_text() == "mine"
    code, _, err = run(capsys, "run", *QUICK, "--out", str(tmp_path / "r2"), "--html",
                       str(page))
    assert code == 2 and f"--html file {page} exists; pass --force" in error_line(err)
    assert page.read_text() == "mine" and not (tmp_path / "r2").exists()
    code, _, err = run(capsys, "play", str(tmp_path / "r"), "--html", str(page), "--force",
                       "--fps", "5", "-q")
    assert code == 0, err
    assert "MeshCat" in page.read_text()


def test_play_with_an_unknown_controller_is_a_usage_error(tmp_path: Path,
                                                         capsys: Cap) -> None:
    """'play --controller foo' exits 2 and names the controllers the folder holds."""
    code, _, err = run(capsys, "run", *QUICK, "--out", str(tmp_path / "r"), "-q")
    assert code == 0, err
    code, _, err = run(capsys, "play", str(tmp_path / "r"), "--controller", "foo", "--html",
                       str(tmp_path / "x.html"))
    line = error_line(err)
    assert code == 2 and "no result of controller 'foo'" in line
    assert "it has: classical, time-scaling" in line and not (tmp_path / "x.html").exists()


def test_play_without_the_viewer_is_a_runtime_error(tmp_path: Path, monkeypatch: MP,
                                                    capsys: Cap) -> None:
    """If tsctl.viewer cannot be imported, play exits 1 with one line."""
    monkeypatch.setitem(sys.modules, "tsctl.viewer", None)
    (tmp_path / "r").mkdir()
    (tmp_path / "r" / "summary.json").write_text("{}")
    code, _, err = run(capsys, "play", str(tmp_path / "r"))
    assert code == 1 and "viewer (tsctl.viewer) is not available" in error_line(err)


# ---- bad input: message and exit code ------------------------------------------------


@pytest.mark.parametrize("argv, code, needle", [
    (["run", "missing.toml"], 2, "scenario file missing.toml does not exist"),
    (["run", "--robot", "missing.urdf"], 2, "missing.urdf does not exist"),
    (["run", "--waypoints", "missing.csv"], 2, "missing.csv does not exist"),
    (["play", "missing_dir"], 2, "missing_dir is not a results folder"),
    (["run", "--robot", "pandda"], 2, "unknown robot 'pandda'"),
    (["run", "--robot", "pandda"], 2, "Did you mean panda"),
    (["run", "--robot", "panda", "--center", "0,0"], 2, "controls 7 joints"),
    (["run", "--kp", "0"], 2, "--kp must be > 0, got 0.0"),
    (["run", "--kv", "-3"], 2, "--kv must be > 0"),
    (["run", "--kpc", "nan"], 2, "--kpc must be a finite number"),
    (["run", "--torque-limit", "inf"], 2, "--torque-limit must be a finite number"),
    (["run", "--command-limit", "joint1=0"], 2, "--command-limit.joint1 must be > 0"),
    (["run", "--command-gain", "-1"], 2, "--command-gain must be > 0"),
    (["run", "--rate", "0"], 2, "--rate must be > 0"),
    (["run", "--duration", "-1"], 2, "--duration must be > 0"),
    (["run", "--s0", "0"], 2, "--s0 must be > 0, got 0.0: the method needs s0 > 0 (6)"),
    (["run", "--s0", "-1"], 2, "the method needs s0 > 0 (6)"),
    (["run", "--controller", "fastest"], 2, "unknown controller 'fastest'"),
    (["run", "--kp", "abc"], 2, "--kp: cannot read 'abc'"),
    (["run", "--command-limit", "joint1=abc"], 2,
     "--command-limit joint1: cannot read 'abc' as a number; give VALUE for all joints, "
     "or JOINT=VALUE"),
    (["run", "--torque-limit", "abc"], 2,
     "--torque-limit: cannot read 'abc' as a number; give VALUE for all joints, or "
     "JOINT=VALUE"),
    (["run", "--path", "point-to-point", "--ramp-time", "2"], 2,
     "--ramp-time does not apply to the rest-to-rest timing law, the default on a "
     "point-to-point path: it sets the ramp time T of the paper law (39); use --move-time, "
     "or choose --timing paper"),
    (["run", "--path", "point-to-point", "--path-speed", "2"], 2,
     "--path-speed does not apply to the rest-to-rest timing law"),
    (["run", "--move-time", "3"], 2,
     "--move-time does not apply to the paper timing law: it sets the duration of the "
     "rest-to-rest law; use --ramp-time or --path-speed, or choose --timing rest-to-rest"),
    (["run", "--timing", "constant", "--ramp-time", "3"], 2,
     "--ramp-time does not apply to the constant timing law"),
    (["run", "--path", "spiral"], 2, "invalid choice: 'spiral'"),
    (["run", "--no-such-option"], 2, "unrecognized arguments: --no-such-option"),
    (["launch"], 2, "invalid choice: 'launch'"),
])
def test_bad_command_lines(argv: list[str], code: int, needle: str, tmp_path: Path,
                           monkeypatch: MP, capsys: Cap) -> None:
    """Each bad command line gets one error line naming the problem, and its exit code."""
    monkeypatch.chdir(tmp_path)
    got, _, err = run(capsys, *argv, "--out", "o") if argv[0] == "run" else run(capsys, *argv)
    assert got == code and needle in error_line(err)
    assert not (tmp_path / "o").exists()


def test_nan_in_a_scenario_file(tmp_path: Path, capsys: Cap) -> None:
    """A NaN in a scenario file: exit 2, the key named."""
    file = tmp_path / "s.toml"
    file.write_text("[path]\nradius = nan\n")
    code, _, err = run(capsys, "run", str(file), "--out", str(tmp_path / "o"))
    assert code == 2 and "path.radius must be a finite number, got nan" in error_line(err)


def test_unknown_scenario_key(tmp_path: Path, capsys: Cap) -> None:
    """An unknown key in a scenario file: exit 2, the key and the valid ones named."""
    file = tmp_path / "s.toml"
    file.write_text("[gains]\nkpp = 3.0\n")
    code, _, err = run(capsys, "run", str(file))
    line = error_line(err)
    assert code == 2 and "unknown key 'gains.kpp'" in line and "kpc, kr, kv" in line


def test_malformed_urdf(tmp_path: Path, capsys: Cap) -> None:
    """A URDF that does not parse: exit 1, the file named and said to be truncated."""
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    code, _, err = run(capsys, "run", "--robot", str(bad), "--out", str(tmp_path / "o"))
    assert code == 1 and f"URDF file {bad} is truncated" in error_line(err)
    assert not (tmp_path / "o").exists()


def test_a_file_that_is_not_xml_is_not_called_truncated(tmp_path: Path, capsys: Cap) -> None:
    """A robot file with no XML at all (here TOML text): 'is corrupt: it is not XML'."""
    bad = tmp_path / "robot.xml"
    bad.write_text('name = "mine"\n[robot]\nspec = "ur5"\n')
    code, _, err = run(capsys, "inspect", str(bad))
    line = error_line(err)
    assert code == 1 and f"URDF file {bad} is corrupt: it is not XML" in line
    assert "truncated" not in line


def test_inspect_given_a_scenario_file(tmp_path: Path, capsys: Cap) -> None:
    """``tsctl inspect FILE.toml``: a usage error naming what inspect takes, not a URDF error."""
    scenario = tmp_path / "mine.toml"
    scenario.write_text('name = "mine"\n[robot]\nspec = "ur5"\n')
    code, _, err = run(capsys, "inspect", str(scenario))
    line = error_line(err)
    assert code == 2 and "is a TOML file, not a robot" in line and "tsctl run" in line


def test_waypoints_of_the_wrong_dimension(tmp_path: Path, capsys: Cap) -> None:
    """Waypoints with three columns for a 2-joint arm: exit 2, the dimension named."""
    wp = tmp_path / "wp.csv"
    wp.write_text("0,0,0\n1,1,1\n")
    code, _, err = run(capsys, "run", "--waypoints", str(wp), "--out", str(tmp_path / "o"))
    assert code == 2 and "has 3 values but citedi_2dof controls 2 joints" in error_line(err)


def test_zero_effort_needs_an_override(tmp_path: Path, capsys: Cap) -> None:
    """URDF effort 0 without --torque-limit: exit 2 naming the joint; with it the run works."""
    urdf = arm(tmp_path, e1=0.0)
    code, _, err = run(capsys, "run", *QUICK, "--robot", str(urdf), "--out",
                       str(tmp_path / "o"))
    line = error_line(err)
    assert code == 2 and "joint 'shoulder' has no usable effort limit" in line
    assert "--torque-limit shoulder=VALUE" in line
    code, _, err = run(capsys, "run", *QUICK, "--robot", str(urdf), "--torque-limit",
                       "shoulder=25", "--out", str(tmp_path / "o"), "-q")
    assert code == 0, err


def test_unwritable_output_folder(tmp_path: Path, capsys: Cap) -> None:
    """An output folder that cannot be created: exit 1, 'cannot write output folder'."""
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, _, err = run(capsys, "run", *QUICK, "--out", str(blocker / "out"))
    assert code == 1 and "cannot write output folder" in error_line(err)


def test_existing_output_folder_needs_force(tmp_path: Path, capsys: Cap) -> None:
    """An existing --out is left alone (exit 2) unless --force, which replaces a results folder."""
    out = tmp_path / "o"
    code, _, err = run(capsys, "run", *QUICK, "--out", str(out), "-q")
    assert code == 0, err
    (out / "old.txt").write_text("of the first run")
    code, _, err = run(capsys, "run", *QUICK, "--out", str(out))
    assert code == 2 and "exists; pass --force" in error_line(err)
    assert (out / "old.txt").exists()
    code, _, err = run(capsys, "run", *QUICK, "--out", str(out), "--force", "-q")
    assert code == 0 and not (out / "old.txt").exists() and (out / "summary.json").exists()


def test_force_replaces_only_a_results_folder(tmp_path: Path, capsys: Cap) -> None:
    """--force on a folder tsctl did not write (or a file) exits 2 and deletes nothing."""
    project = tmp_path / "proj"
    project.mkdir()
    (project / "notes.txt").write_text("x")
    code, _, err = run(capsys, "run", *QUICK, "--out", str(project), "--force")
    line = error_line(err)
    assert code == 2 and f"output folder {project} is not a tsctl results folder" in line
    assert "--force does not replace it" in line
    assert (project / "notes.txt").read_text() == "x"
    file = tmp_path / "file.txt"
    file.write_text("y")
    code, _, err = run(capsys, "run", *QUICK, "--out", str(file), "--force")
    assert code == 2 and "is a file, not a tsctl results folder" in error_line(err)
    assert file.read_text() == "y"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt", "proj"]
    empty = tmp_path / "empty"
    empty.mkdir()
    code, _, err = run(capsys, "run", *QUICK, "--out", str(empty), "--force", "-q")
    assert code == 0 and (empty / "summary.json").is_file()


def test_debug_shows_the_traceback(tmp_path: Path, capsys: Cap) -> None:
    """With --debug the error keeps its traceback, and the exit code."""
    code, _, err = run(capsys, "run", "--kp", "0", "--debug")
    assert code == 2 and "Traceback" in err and "tsctl: error: --kp must be > 0" in err


def test_installed_entry_point_runs_as_a_subprocess(tmp_path: Path) -> None:
    """The installed 'tsctl' script runs a short job (JSON on stdout) and reports errors."""
    exe = Path(sys.executable).with_name("tsctl")
    assert exe.is_file(), exe
    env = {**os.environ, "MPLBACKEND": "Agg"}
    done = subprocess.run([str(exe), "run", *QUICK, "--out", str(tmp_path / "o"), "--json"],
                          capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "progress" not in done.stderr and "step/s" not in done.stderr  # not a terminal
    assert set(json.loads(done.stdout)["controllers"]) == {"classical", "time-scaling"}
    bad = subprocess.run([str(exe), "run", "--robot", "pandda"], capture_output=True,
                         text=True, env=env, timeout=300)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert bad.stderr.strip().splitlines() == [bad.stderr.strip()]
    mod = subprocess.run([sys.executable, "-m", "tsctl", "--version"], capture_output=True,
                         text=True, timeout=300)
    assert mod.returncode == 0 and mod.stdout.startswith("tsctl ")


def test_missing_plots_extra_names_the_extra_and_the_way_around(
        tmp_path: Path, capsys: Cap, monkeypatch: pytest.MonkeyPatch) -> None:
    """Without matplotlib, run exits 1 naming tsctl[plots] and --no-figures, and writes nothing."""
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "matplotlib" else real(name, *a))
    out = tmp_path / "no-plots"
    code, _, err = run(capsys, "run", "--duration", "0.5", "--out", str(out))
    assert code == 1
    assert "pip install 'tsctl[plots]'" in err and "--no-figures" in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_option_help_takes_its_defaults_from_the_default_scenario():
    """Each option's help states the default scenario's value, never a literal of its own."""
    import re

    from tsctl.scenario import OPTIONS, Scenario, help_text

    values = Scenario.paper().to_dict()
    shown = 0
    for option in OPTIONS:
        assert not re.search(r"default \d+(\.\d+)?\)?$", option.help), option.flag  # typed
        value = values
        for part in option.key.split("."):
            value = value.get(part) if isinstance(value, dict) else None
        if option.show_default and value is not None:
            text = f"{value:g}" if isinstance(value, float) else str(value)
            assert help_text(option).endswith(f"(default {text})"), option.flag
            shown += 1
    assert shown >= 15


# ---- "this is a bug in tsctl" is for bugs only: every user-caused failure has its line ----

USER_FAULTS = [
    ["run", "--velocity-limit", "1e-300"],
    ["run", "--path", "point-to-point", "--move-time", "1e-300"],
    ["run", "--path", "point-to-point", "--move-time", "1e-320"],
    ["run", "--timing", "paper", "--ramp-time", "1e-320"],
    ["run", "--controller", "toppra", "--toppra-margin", "1e-300"],
    ["run", "--radius", "1e308"],
    ["run", "--center", "1e308,1e308"],
    ["run", "--metrics-window", "1e-300"],
]


@pytest.mark.parametrize("argv", USER_FAULTS, ids=[" ".join(a[1:]) for a in USER_FAULTS])
def test_user_caused_failures_never_report_a_bug(argv: list[str], tmp_path: Path,
                                                 capsys: Cap) -> None:
    """Class: an input that cannot work is a one-line error (exit 1 or 2), never a 'bug'."""
    code, _, err = run(capsys, *argv, "--duration", "0.05", "--no-figures", "--out",
                       str(tmp_path / "o"))
    if code != 0:
        assert code in (1, 2) and "bug in tsctl" not in err, err
        error_line(err)


def test_out_of_memory_is_one_line_not_a_bug(monkeypatch: MP, capsys: Cap) -> None:
    """Memory the machine lacks is a runtime error of one line, not a bug of tsctl."""
    import tsctl.cli as cli

    def exhausted(args):  # type: ignore[no-untyped-def]
        raise MemoryError("Unable to allocate 3.00 EiB for an array")

    monkeypatch.setattr(cli, "cmd_robots", exhausted)
    code, _, err = run(capsys, "robots")
    assert code == 1 and "bug" not in err and "memory" in error_line(err), err


# ---- every bound of every option: a value just past it refused, the bound itself taken ----

P2P = {"path.kind": "point-to-point"}
OBSERVER = {"run.observer": True}
ROBOT = {"hardware.host": "127.0.0.1"}  # parsed only: nothing connects
BOUNDS: dict[str, tuple[list[str], list[str], dict[str, object]]] = {
    # flag: (refused, accepted, other options the value needs)
    "--radius": (["0", "-1", "nan", "inf"], ["0.1"], {}),
    "--speed": (["0", "-1", "nan"], ["1"], {}),
    "--center": (["nan,0", "0,inf"], ["0,0", "-0.5,0.5"], {}),
    "--start": (["nan,0"], ["0,0"], P2P),
    "--goal": (["0,inf"], ["0.5,0"], P2P),
    "--s-end": (["0", "-1", "nan"], ["2.5"], P2P),
    "--s0": (["0", "-1", "nan"], ["0.5"], {}),
    "--ramp-time": (["0", "-1", "nan"], ["0.5"], {}),
    "--path-speed": (["0", "-1", "inf"], ["0.5"], {}),
    "--move-time": (["0", "-1", "inf"], ["0.5"], P2P),
    "--duration": (["0", "-1", "nan", "inf", "1e12"], ["0.01"], {}),
    "--rate": (["0", "-1", "nan"], ["10"], {}),
    "--substeps": (["0", "-1", "1000000000"], ["1", "4"], {}),
    "--metrics-window": (["-1", "nan", "1e-300", "0.0009"], ["0", "0.001", "1"], {}),
    "--observer-bandwidth": (["0", "-1", "500", "nan"], ["499"], OBSERVER),
    "--observer-delay": (["-1", "10000", "1000000000"], ["0", "100"], OBSERVER),
    "--kp": (["0", "-1", "nan", "inf"], ["1e-3", "50,70"], {}),
    "--kv": (["0", "-1", "nan"], ["1e-3", "3,4"], {}),
    "--kpc": (["0", "-1", "nan"], ["1e-3"], {}),
    "--kvc": (["0", "-1", "nan"], ["1e-3"], {}),
    "--kr": (["0", "-1", "nan"], ["1e-3"], {}),
    "--toppra-margin": (["0", "-0.5", "1.0001", "nan"], ["1", "1e-3"], {}),
    "--lookahead-margin": (["0", "1.0001", "nan"], ["1", "1e-3"], {}),
    "--lookahead-points": (["8", "-1", "100001"], ["9", "1000"], {}),
    "--plant-mass-scale": (["0", "-1", "nan"], ["0.1"], {}),
    "--payload-mass": (["-1", "nan", "inf"], ["0", "0.5"], {}),
    "--payload-offset": (["1,2", "nan,0,0"], ["0,0,0.1"], {}),
    "--friction-scale": (["-1", "nan"], ["0", "2"], {}),
    "--torque-limit": (["0", "-1", "nan", "inf"], ["1", "joint1=1"], {}),
    "--command-gain": (["0", "-1", "inf"], ["1", "joint2=0.5"], {}),
    "--command-limit": (["0", "-1", "nan"], ["1"], {}),
    "--velocity-limit": (["0", "-1", "nan"], ["1", "joint1=2"], {}),
    "--encoder-counts": (["0", "-1", "nan"], ["1000", "1000,2000"], {}),
    "--velocity-cutoff": (["0", "-1", "nan"], ["10"], {}),
    "--filter-order": (["0", "3"], ["1", "2"], {}),
    "--position-noise": (["-1", "nan"], ["0", "1e-4"], {}),
    "--noise-seed": (["-1"], ["0", "12345"], {}),
    "--delay": (["-1", "0.5", "nan", "1e9", "10000"], ["0", "3"], {}),
    "--dac-bits": (["0", "33"], ["1", "32"], {}),
    "--dac-range": (["0", "-1", "nan"], ["1"], {}),
    "--actuator-lag": (["0", "-1", "nan"], ["0.001"], {}),
    "--torque-rate-limit": (["0", "-1", "nan", "inf"], ["1000", "joint1=500"], {}),
    "--armature": (["-1", "nan", "inf"], ["0", "0.02", "joint1=0.1"], {}),
    "--plant-armature": (["-1", "nan", "inf"], ["0", "joint2=0.05"], {}),
    "--armature-scale": (["-1", "nan", "inf"], ["0", "2"], {}),
    "--start-tolerance": (["0", "-1", "nan"], ["0.01"], ROBOT),
    "--stop-time": (["0", "-1", "inf"], ["0.2"], ROBOT),
    "--missed-limit": (["-1"], ["0", "10"], ROBOT),
}
"""Every numeric option of tsctl run (the test below checks that none is left out)."""
NUMERIC = ("float", "int", "gain", "list", "joints")


def test_every_numeric_option_has_its_bounds_tried():
    """A numeric option added to OPTIONS without its bounds in BOUNDS fails here."""
    from tsctl.scenario import OPTIONS

    numeric = {o.flag for o in OPTIONS if o.kind in NUMERIC}
    assert numeric == set(BOUNDS), sorted(numeric ^ set(BOUNDS))


@pytest.mark.parametrize("flag", sorted(BOUNDS))
def test_every_bound_of_a_numeric_option_is_tried(flag: str) -> None:
    """Class: a value past a bound is refused in one line naming the option; the bound taken.

    The scenario is the main job (10 s at 1 kHz, the paper's arm) with the value set.
    """
    from tsctl.exceptions import ConfigError
    from tsctl.scenario import OPTIONS, Scenario, apply_overrides, parse_value

    option = next(o for o in OPTIONS if o.flag == flag)
    refused, accepted, needs = BOUNDS[flag]

    def scenario(raw: str):  # type: ignore[no-untyped-def]
        items = raw.split(" ") if option.kind == "joints" else raw
        return apply_overrides(Scenario.paper(), {**needs, option.key: parse_value(
            option, items if option.kind != "joints" else [items] if isinstance(items, str)
            else items)})

    for raw in refused:
        with pytest.raises(ConfigError) as caught:
            scenario(raw)
        message = str(caught.value)
        assert flag in message and "\n" not in message, (raw, message)
    for raw in accepted:
        scenario(raw)


@pytest.mark.parametrize("argv", [["--speed", "0"], ["--speed", "-1"], ["--speed", "nan"],
                                  ["--speed", "inf"], ["--fps", "0"], ["--fps", "nan"],
                                  ["--fps", "inf"]])
def test_play_bounds_are_tried(argv: list[str], tmp_path: Path, capsys: Cap) -> None:
    """Play's --speed and --fps past their bounds are usage errors of one line."""
    out = tmp_path / "r"
    assert run(capsys, "run", "--duration", "0.05", "--no-figures", "--out", str(out),
               "-q")[0] == 0
    code, _, err = run(capsys, "play", str(out), *argv)
    assert code == 2 and argv[0] in error_line(err), err

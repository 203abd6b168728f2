"""Misleading inputs (issue 16): each class gets a one-line error that says what is wrong.

Files tsctl reads (missing, a folder, unreadable, binary, truncated, corrupt); URDFs whose
moving links carry no usable inertia; runs too large or too long; names that would
write outside the results folder; SIGTERM; exit codes as ``docs/cli.md`` gives them.
"""

from __future__ import annotations

from pathlib import Path

import pytest

import tsctl
from tsctl.exceptions import URDFError

LINK = """  <link name="{name}">{inertial}</link>
"""
INERTIAL = """<inertial><origin xyz="0 0 -0.2"/><mass value="{mass}"/>
      <inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial>"""
JOINT = """  <joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>
    <origin xyz="0 0 -0.4"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
"""


def two_link(path: Path, fore: str) -> Path:
    """A 2-link pendulum whose second link has the ``<inertial>`` text ``fore``."""
    upper = INERTIAL.format(mass=1.0, ixx=0.01, iyy=0.01, izz=0.005)
    text = ('<?xml version="1.0"?>\n<robot name="two">\n' + LINK.format(name="base", inertial="")
            + LINK.format(name="upper", inertial=upper) + LINK.format(name="fore", inertial=fore)
            + JOINT.format(name="shoulder", parent="base", child="upper")
            + JOINT.format(name="elbow", parent="upper", child="fore") + "</robot>\n")
    path.write_text(text)
    return path


@pytest.mark.parametrize("case, fore, needle", [
    ("no inertial", "", "joint 'elbow' moves no inertia"),
    ("zero mass", INERTIAL.format(mass=0.0, ixx=0, iyy=0, izz=0),
     "joint 'elbow' moves no inertia"),
    ("degenerate", INERTIAL.format(mass=0.5, ixx=1.0, iyy=0.1, izz=0.1),
     "link 'fore' has a degenerate inertia tensor"),
])
def test_links_without_usable_inertia_fail_at_load(tmp_path: Path, case: str, fore: str,
                                                   needle: str) -> None:
    """A link of no, zero or degenerate inertia: a load-time error naming the link."""
    path = two_link(tmp_path / "two.urdf", fore)
    with pytest.raises(URDFError, match=needle) as caught:
        tsctl.load_robot(path)
    assert "'fore'" in str(caught.value) and "\n" not in str(caught.value)


def test_a_massless_link_locked_away_loads(tmp_path: Path) -> None:
    """Locking the joint of the massless link leaves a regular model."""
    path = two_link(tmp_path / "two.urdf", "")
    robot = tsctl.load_robot(path, joints=["shoulder"])
    assert robot.dof == 1


SLIDER = Path(__file__).parent / "data" / "slider_arm.urdf"
SCENARIO = 'name = "mine"\n[run]\nduration = 0.1\ncontrollers = ["classical"]\n'
CSV = "0.0, 0.0\n0.5, 0.2\n1.0, 0.4\n"
JSON = '{"points": [[0.0, 0.0], [0.5, 0.2], [1.0, 0.4]]}\n'


def make(tmp: Path, name: str, kind: str, good: str) -> Path:
    """A file ``name`` in ``tmp`` with the problem ``kind`` (see tsctl.inputs.KINDS)."""
    path = tmp / name
    if kind == "folder":
        path.mkdir()
    elif kind == "unreadable":  # unreadable even for root: reading it fails with EIO
        path.symlink_to("/proc/self/mem")
    elif kind == "binary":
        path.write_bytes(b"\x00\x01\x02" + good.encode()[:40])
    elif kind == "truncated":
        path.write_text(good.rstrip()[:-5])  # the last 5 characters lost
    elif kind == "corrupt":
        path.write_text(good.replace("\n", "\n}{ not this format ]]\n", 1))
    return path


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    from tsctl.cli import main

    code = main(list(argv))
    return code, capsys.readouterr().err


KINDS = ["missing", "folder", "unreadable", "binary", "truncated", "corrupt"]
WORDS = {"missing": "does not exist", "folder": "is a folder", "unreadable": "is not readable",
         "binary": "is a binary file", "truncated": "is truncated", "corrupt": "is corrupt"}


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("what, name, good, argv, code", [
    ("scenario file", "s.toml", SCENARIO, ["run", "{path}", "--no-figures"], 2),
    ("waypoint file", "w.csv", CSV, ["run", "--waypoints", "{path}", "--no-figures"], 2),
    ("waypoint file", "w.json", JSON, ["run", "--waypoints", "{path}", "--no-figures"], 2),
    ("URDF file", "r.urdf", SLIDER.read_text(), ["inspect", "{path}"], None),
])
def test_every_file_problem_is_one_line_naming_the_file(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str, what: str, name: str,
        good: str, argv: list[str], code: int | None) -> None:
    """Class 1: missing, folder, unreadable, binary, truncated, corrupt: said so, in one line.

    Scenario and waypoint files are usage errors (2); a URDF that exists but is
    unusable is a runtime error (1), a missing one a usage error (2) as docs/cli.md says.
    """
    path = make(tmp_path, name, kind, good)
    args = [a.replace("{path}", str(path)) for a in argv]
    if args[0] == "run":
        args += ["--out", str(tmp_path / "out")]
    got, err = cli(capsys, *args)
    expected = code if code is not None else (2 if kind in ("missing", "folder") else 1)
    assert got == expected, (got, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert f"{path} {WORDS[kind]}" in lines[0] and what.split()[0].lower() in lines[0].lower(), \
        lines[0]
    assert "allow_pickle" not in err and "Traceback" not in err


@pytest.mark.parametrize("kind", KINDS)
def test_result_files_say_what_is_wrong(tmp_path: Path, kind: str) -> None:
    """Class 1 for results .npz: no zip or numpy message, no hint to use allow_pickle."""
    from tsctl.inputs import InputFileError
    from tsctl.result import Result

    good = tmp_path / "good.npz"
    robot = tsctl.load_robot("citedi_2dof")
    from tsctl.paths import Circle
    from tsctl.timing import PaperTiming

    controller = tsctl.ComputedTorque(robot, tsctl.Reference(Circle(), PaperTiming()))
    tsctl.simulate(controller, robot, duration=0.05).save(good)
    data = good.read_bytes()
    path = tmp_path / "r.npz"
    if kind == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif kind == "corrupt":
        path.write_bytes(data[:4] + bytes(b ^ 0x5A for b in data[4:200]) + data[200:])
    elif kind == "binary":  # a binary file that is not an archive: corrupt for .npz
        path.write_bytes(b"\x00" * 64)
    else:
        path = make(tmp_path, "r.npz", kind, "")
    with pytest.raises(InputFileError) as caught:
        Result.load(path)
    word = {"binary": "is corrupt"}.get(kind, WORDS[kind])
    assert f"result file {path} {word}" in str(caught.value)
    assert "allow_pickle" not in str(caught.value) and "\n" not in str(caught.value)


def test_exit_codes_match_the_docs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Class: exit codes of every command as docs/cli.md gives them (2 usage, 1 runtime)."""
    bad_urdf = tmp_path / "bad.urdf"
    bad_urdf.write_text("<robot name='x'><link name='a'/></robot>")  # no movable joint
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "summary.json").write_text("{}")
    (broken / "classical.npz").write_bytes(b"PK\x03\x04 not really")
    cases = [
        (["inspect", str(tmp_path / "nosuch.urdf")], 2),
        (["inspect", "nosuch_robot"], 2),
        (["inspect", str(bad_urdf)], 1),
        (["robots", "extra"], 2),
        (["run", "--duration", "-1"], 2),
        (["run", "--robot", str(tmp_path / "nosuch.urdf")], 2),
        (["play", str(tmp_path / "nosuch")], 2),
        (["play", str(broken), "--html", str(tmp_path / "x.html")], 1),
        (["--version"], 0),
    ]
    for argv, code in cases:
        got, err = cli(capsys, *argv)
        assert got == code, (argv, got, err)
        assert len(err.strip().splitlines()) <= 1, (argv, err)


@pytest.mark.parametrize("name", ["../../escaped", "a/b", ".hidden", "x\\y", "a:b", ""])
def test_names_never_write_outside_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                        monkeypatch: pytest.MonkeyPatch, name: str) -> None:
    """Class: a scenario name that would leave runs/ (or hide the folder) is refused."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "cwd").mkdir()
    monkeypatch.chdir(tmp_path / "cwd")
    code, err = cli(capsys, "run", "--name", name, "--duration", "0.05", "--no-figures")
    assert code == 2 and ("cannot name a results folder" in err or "non-empty" in err), err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cwd"]
    assert not (tmp_path / "cwd" / "runs").exists()


@pytest.mark.slow
def test_sigterm_is_handled_like_ctrl_c(tmp_path: Path) -> None:
    """Class: SIGTERM mid-run leaves no partial folder, one line, earlier results intact."""
    import os
    import signal
    import subprocess
    import sys
    import time

    earlier = tmp_path / "earlier"
    earlier.mkdir()
    (earlier / "summary.json").write_text('{"kept": true}')
    out = tmp_path / "D"
    proc = subprocess.Popen([sys.executable, "-m", "tsctl", "run", "--duration", "300",
                             "--no-figures", "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".D.partial-*")) and time.monotonic() < deadline \
            and proc.poll() is None:
        time.sleep(0.05)
    assert list(tmp_path.glob(".D.partial-*")), ("the run never started writing",
                                                 proc.poll(), os.listdir(tmp_path))
    time.sleep(0.3)  # inside the simulation
    os.kill(proc.pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert err.strip().splitlines()[-1] == "tsctl: terminated" and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["earlier"]
    assert (earlier / "summary.json").read_text() == '{"kept": true}'


def test_absurd_runs_are_refused_up_front(capsys: pytest.CaptureFixture[str],
                                          monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """Class: a run too long, or too large for memory, is refused with the figure and option."""
    import tsctl.run_size as run_size

    code, err = cli(capsys, "run", "--duration", "1e7", "--out", str(tmp_path / "a"))
    assert code == 2 and "1e+10 control steps" in err and "--duration" in err, err
    monkeypatch.setattr(run_size, "available_memory", lambda: 10**9)  # 1 GB
    code, err = cli(capsys, "run", "--duration", "20", "--rate", "1e6", "--out",
                    str(tmp_path / "b"))
    assert code == 2 and "GB, more than the 1 GB of memory available" in err, err
    assert "--rate" in err and not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    robot = tsctl.load_robot("citedi_2dof")
    from tsctl.paths import Circle
    from tsctl.timing import PaperTiming

    controller = tsctl.ComputedTorque(robot, tsctl.Reference(Circle(), PaperTiming()))
    with pytest.raises(tsctl.exceptions.ConfigError, match="control steps"):
        tsctl.simulate(controller, robot, duration=1e7)


@pytest.mark.parametrize("kind", ["unreadable", "binary", "truncated", "corrupt"])
def test_a_bad_sidecar_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                kind: str) -> None:
    """Class 1 for the sidecar beside a URDF: one line naming it and the problem (exit 2)."""
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(SLIDER.read_text())
    good = '[robot]\nname = "arm"\n[joints.lift]\ntorque_limit = 30.0\n'
    side = make(tmp_path, "arm.tsctl.toml", kind, good)
    code, err = cli(capsys, "inspect", str(urdf))
    assert code == 2 and f"sidecar file {side} {WORDS[kind]}" in err, err
    assert len(err.strip().splitlines()) == 1


# ---- sizes a user can type: checked against what the run can hold, before any work ----

BOUNDED = 60.0  # [s] each absurd size must be refused well within this
MEMORY = 6 * 2**30  # [bytes] address space of the subprocess: a run of 11-16 GB cannot hide


def bounded_tsctl(tmp_path: Path, *argv: str) -> tuple[int, str]:
    """Exit code and stderr of ``tsctl argv`` in a subprocess of bounded time and memory."""
    import resource
    import subprocess
    import sys

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY, MEMORY))

    done = subprocess.run([sys.executable, "-m", "tsctl", *argv], capture_output=True,
                          text=True, timeout=BOUNDED, cwd=tmp_path, preexec_fn=limit)
    return done.returncode, done.stderr


@pytest.mark.parametrize("argv, needle", [
    (["--observer", "--observer-delay", "1000000000"], "--observer-delay"),
    (["--delay", "1e9"], "--delay"),
    (["--controller", "lookahead", "--lookahead-points", "10000000"], "--lookahead-points"),
    (["--substeps", "1000000000"], "--substeps"),
    (["--observer", "--observer-delay", "20000", "--duration", "10"], "--observer-delay"),
    (["--duration", "1e7"], "--duration"),
], ids=["observer-delay", "delay", "lookahead-points", "substeps", "delay-over-run",
        "duration"])
def test_absurd_sizes_are_refused_before_any_work(tmp_path: Path, argv: list[str],
                                                  needle: str) -> None:
    """Class: every size a user types is checked up front: exit 2, one line naming it."""
    code, err = bounded_tsctl(tmp_path, "run", *argv, "--no-figures", "--out", "o")
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and needle in lines[0], err
    assert "bug" not in err and not (tmp_path / "o").exists()


def test_absurd_sizes_are_refused_through_the_python_api() -> None:
    """The same checks where the API reads the values: viable set, sensing, observer, simulate."""
    from tsctl.estimation import ObserverOptions, observed
    from tsctl.paths import Circle
    from tsctl.simulation import Sensing
    from tsctl.timing import PaperTiming

    robot = tsctl.load_robot("citedi_2dof")
    reference = tsctl.Reference(Circle(), PaperTiming())
    with pytest.raises(tsctl.exceptions.ConfigError, match="points"):
        tsctl.LookaheadController(robot, reference, points=10**7)
    with pytest.raises(tsctl.exceptions.ConfigError, match="delay"):
        Sensing(delay=1e9)
    with pytest.raises(tsctl.exceptions.ConfigError, match="delay"):
        ObserverOptions(delay=10**9)
    controller = tsctl.ComputedTorque(robot, reference)
    with pytest.raises(tsctl.exceptions.ConfigError, match="delay"):  # longer than the run
        tsctl.simulate(controller, robot, duration=1.0, sensing=Sensing(delay=5000))
    with pytest.raises(tsctl.exceptions.ConfigError, match="delay"):
        tsctl.simulate(observed(controller, ObserverOptions(delay=5000)), robot, duration=1.0)
    with pytest.raises(tsctl.exceptions.ConfigError, match="substeps"):
        tsctl.simulate(controller, robot, duration=10.0, substeps=10**5)

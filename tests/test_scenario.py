"""Scenarios: TOML round trip, validation of every value, defaults, running, output folder."""

from __future__ import annotations

import json
import math
import os
import stat
from pathlib import Path

import numpy as np
import pytest
from scenarios import robot

import tsctl
import tsctl.scenario.run as scenario_run
from tsctl.control import CONTROLLERS, ComputedTorque
from tsctl.exceptions import ConfigError, JointError, TsctlError
from tsctl.scenario import (
    OPTIONS,
    PathSpec,
    Scenario,
    TimingSpec,
    apply_overrides,
    build_reference,
    controller_names,
    expand_controllers,
    from_dict,
    load_scenario,
    make_controller,
    plane_joints,
    read_waypoints,
    resolve,
    results_folder,
    run_scenario,
)
from tsctl.scenario.defaults import (
    TORQUE_DEMAND,
    default_center,
    default_circle_joints,
    default_radius,
    demanding_speed,
)


def short(scenario: Scenario, duration: float = 0.5) -> Scenario:
    """The same scenario, shortened for a quick test."""
    return scenario.replace(duration=duration, metrics_window=0.2)


def test_paper_scenario_round_trips_through_toml(tmp_path: Path) -> None:
    """Writing the paper scenario to TOML and reading it back gives the same scenario."""
    file = tmp_path / "paper.toml"
    file.write_text(Scenario.paper().to_toml(("a header line",)))
    assert load_scenario(file) == Scenario.paper()


def test_paper_scenario_is_the_documented_main_job() -> None:
    """The main job: citedi_2dof, radius 1 rad, v0 = 7.5, 10 s, both controllers, masses x1.2."""
    s = Scenario.paper()
    assert (s.robot.spec, s.path.radius, s.path.speed, s.duration) == ("citedi_2dof", 1.0,
                                                                      7.5, 10.0)
    assert s.controllers == ("classical", "time-scaling")
    assert s.model_error.mass_scale == 1.2 and s.model_error.payload_mass == 0.0


@pytest.mark.parametrize("section, key", [
    ("path", "radius"), ("path", "speed"), ("gains", "kp"), ("gains", "kpc"),
    ("run", "duration"), ("run", "rate"), ("model_error", "mass_scale"),
    ("timing", "s_start"), ("robot", "torque_limits"),
])
def test_nan_in_a_scenario_is_an_error_naming_the_key(tmp_path: Path, section: str,
                                                       key: str) -> None:
    """A NaN anywhere in a scenario file is a ConfigError whose message names the key."""
    file = tmp_path / "nan.toml"
    file.write_text(f"[{section}]\n{key} = nan\n")
    with pytest.raises(ConfigError, match=rf"{section}\.{key}.*finite"):
        load_scenario(file)


@pytest.mark.parametrize("text, key", [
    ("radus = 1.0", "path.radus"), ("", None),
])
def test_unknown_key_names_it_and_the_valid_ones(tmp_path: Path, text: str,
                                                  key: str | None) -> None:
    """An unknown key is an error that names it, suggests the close key, lists the valid ones."""
    file = tmp_path / "bad.toml"
    file.write_text(f"[path]\n{text}\n" if key else "durration = 3\n")
    with pytest.raises(ConfigError) as info:
        load_scenario(file)
    message = str(info.value)
    if key:
        assert key in message and "radius" in message and "speed" in message
    else:
        assert "durration" in message and "robot" in message


@pytest.mark.parametrize("key, value, needle", [
    ("gains.kp", 0.0, "must be > 0"), ("gains.kv", -1.0, "must be > 0"),
    ("gains.kvc", math.inf, "finite"), ("robot.command_limits", {"joint1": 0.0}, "> 0"),
    ("robot.command_gain", -2.0, "> 0"), ("path.radius", -0.5, "> 0"),
    ("run.substeps", 1.5, "integer"),
])
def test_non_positive_or_non_finite_values_are_rejected(key: str, value: object,
                                                        needle: str) -> None:
    """Zero, negative or non-finite gains and limits raise ConfigError naming the option."""
    with pytest.raises(ConfigError, match=needle) as info:
        apply_overrides(Scenario.paper(), {key: value})
    flag = {o.key: o.flag for o in OPTIONS}.get(key, key)
    assert flag in str(info.value)


@pytest.mark.parametrize("value", [0.0, 1.5])
def test_toppra_margin_must_be_a_fraction(value: float) -> None:
    """The TOPP-RA margin outside (0, 1] is refused, naming --toppra-margin."""
    with pytest.raises(ConfigError, match=r"--toppra-margin must be"):
        apply_overrides(Scenario.paper(), {"gains.margin": value})


def test_toppra_margin_reaches_the_planner(tmp_path: Path) -> None:
    """gains.margin round-trips through TOML and is the margin the toppra controller uses."""
    scenario = apply_overrides(Scenario.paper(), {"gains.margin": 0.6})
    file = tmp_path / "m.toml"
    file.write_text(scenario.to_toml(()))
    again = load_scenario(file)
    assert again.gains.margin == 0.6
    r = robot("citedi_2dof")
    ctl = make_controller("toppra", r, tsctl.Reference(tsctl.paths.Circle(),
                                                       tsctl.timing.PaperTiming()), again)
    assert ctl.margin == 0.6


@pytest.mark.parametrize("s0", [0.0, -1.0])
def test_s0_must_be_positive(s0: float) -> None:
    """s0 <= 0 is rejected (6)."""
    with pytest.raises(ConfigError, match="--s0 must be > 0"):
        apply_overrides(Scenario.paper(), {"timing.s_start": s0})


def test_controller_aliases_expand_from_the_registry() -> None:
    """'both' is classical + time-scaling, 'all' every registered controller; others fail."""
    assert expand_controllers(["both"]) == ("classical", "time-scaling")
    assert expand_controllers(["all"]) == tuple(sorted(CONTROLLERS))
    with pytest.raises(ConfigError, match="unknown controller 'fast'.*classical"):
        expand_controllers(["fast"])


def test_a_controller_added_to_the_registry_is_runnable(monkeypatch: pytest.MonkeyPatch
                                                        ) -> None:
    """A new CONTROLLERS entry is listed and built with the scenario's gains and rate."""
    class Slow(ComputedTorque):
        name = "slow"

    monkeypatch.setitem(CONTROLLERS, "slow", Slow)
    assert "slow" in controller_names()
    scenario = apply_overrides(Scenario.paper(), {"run.controllers": ["slow"],
                                                  "run.rate": 500.0, "gains.kp": 50.0})
    r = robot("citedi_2dof")
    resolved = resolve(scenario, r)
    ctl = make_controller("slow", r, build_reference(resolved, r), resolved)
    assert isinstance(ctl, Slow) and ctl.rate == 500.0 and ctl.gains.kp == 50.0


@pytest.mark.parametrize("name", ["citedi_2dof", "ur5", "panda"])
def test_default_circle_stays_inside_joint_limits(name: str) -> None:
    """The default circle lies within the joint limits, radius <= 1 rad, 25 % of a half-range."""
    r = robot(name)
    pair = default_circle_joints(r)
    radius = default_radius(r, pair)
    center = np.array(default_center(r, pair, radius))
    lower, upper = r.position_limits
    assert 0 < radius <= 1.0
    for k in pair:
        assert lower[k] <= center[k] - radius and center[k] + radius <= upper[k], name
        assert radius <= 0.25 * (upper[k] - lower[k]) / 2 + 1e-12, name


def test_default_circle_joints_follow_gravity() -> None:
    """Planar arm: the first two joints. UR5: shoulder lift and elbow, which carry gravity."""
    assert default_circle_joints(robot("citedi_2dof")) == (0, 1)
    ur5 = robot("ur5")
    pair = default_circle_joints(ur5)
    assert [ur5.joint_names[k] for k in pair] == ["shoulder_lift_joint", "elbow_joint"]


def test_default_speed_is_demanding_whatever_the_velocity_limits() -> None:
    """v0 makes the nominal circle need >= 1.5 tau_max; the velocity limits do not cap it.

    Panda's circle was capped at twice its 2.175 rad/s (v0 = 11) before the controllers
    kept the limits themselves; now v0 is the torque rule's 13, faster than that cap.
    """
    import pinocchio as pin

    for name in ("citedi_2dof", "ur5", "panda"):
        r = robot(name)
        pair = default_circle_joints(r)
        radius = default_radius(r, pair)
        center = default_center(r, pair, radius)
        v0 = demanding_speed(r, pair, center, radius, 1.0)
        path = tsctl.paths.Circle(center, radius, v0, pair)
        data = r.model.createData()
        peak = max(np.max(np.abs(pin.rnea(r.model, data, r.pin_q(q), dq, ddq))
                          / r.torque_limit)
                   for q, dq, ddq in (path.evaluate(s) for s in np.linspace(1, 3, 400)))
        assert peak >= 0.95 * TORQUE_DEMAND, (name, v0, peak)
        assert v0 == float(f"{v0:.2g}"), (name, v0)  # two significant digits
        if name == "panda":
            assert radius * v0 > 2.0 * r.velocity_limit[list(pair)].min(), v0


def test_path_dimension_must_match_the_controlled_joints() -> None:
    """A centre with the wrong number of values is a ConfigError naming the joints."""
    scenario = apply_overrides(Scenario.paper(), {"path.center": [0.0, 0.0, 0.0]})
    with pytest.raises(ConfigError, match="path.center has 3 values but citedi_2dof "
                                          "controls 2 joints"):
        resolve(scenario, robot("citedi_2dof"))


def test_circle_joint_must_be_controlled() -> None:
    """A circle joint that the robot does not control is a JointError listing valid joints."""
    scenario = Scenario.paper().replace(path=PathSpec(joints=("joint1", "elbow")))
    with pytest.raises(JointError, match="Valid joints: joint1, joint2"):
        resolve(scenario, robot("citedi_2dof"))


def test_waypoint_files_csv_with_header_and_json(tmp_path: Path) -> None:
    """A CSV header reorders the columns to the robot's joints; JSON gives the same rows."""
    csv = tmp_path / "wp.csv"
    csv.write_text("# a comment\njoint2,joint1\n0.0,1.0\n0.5,0.5\n1.0,0.0\n")
    js = tmp_path / "wp.json"
    js.write_text(json.dumps({"joints": ["joint1", "joint2"],
                              "points": [[1, 0], [0.5, 0.5], [0, 1]]}))
    r = robot("citedi_2dof")
    got = [resolve(apply_overrides(Scenario.paper(), {"path.file": str(f)}), r).path.points
           for f in (csv, js)]
    assert got[0] == got[1] == ((1.0, 0.0), (0.5, 0.5), (0.0, 1.0))


def test_a_bad_waypoint_cell_names_the_row(tmp_path: Path) -> None:
    """A cell that is not a number is a ConfigError naming the file and the row."""
    csv = tmp_path / "wp.csv"
    csv.write_text("1.0,0.0\n0.5,abc\n")
    with pytest.raises(ConfigError, match=r"row 2: 'abc' is not a number"):
        read_waypoints(csv)


def test_changing_the_robot_drops_robot_dependent_values() -> None:
    """Overriding the robot resets the paper's circle so it is chosen for the new robot."""
    scenario = apply_overrides(Scenario.paper(), {"robot.spec": "ur5"})
    assert scenario.path == PathSpec("circle") and scenario.robot.joints is None
    assert scenario.name == "ur5-circle" and scenario.model_error.mass_scale == 1.2


def test_run_writes_a_folder_whose_scenario_reproduces_the_run(tmp_path: Path) -> None:
    """OUT/scenario.toml run again gives the same recorded signals."""
    scenario = short(apply_overrides(Scenario.paper(), {"path.kind": "point-to-point"}))
    first = run_scenario(scenario, tmp_path / "a", figures=False)
    files = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert files == ["classical.metrics.json", "classical.npz", "scenario.toml",
                     "summary.json", "time-scaling.metrics.json", "time-scaling.npz",
                     "tsctl-folder.json"]
    again = run_scenario(load_scenario(tmp_path / "a" / "scenario.toml"), None)
    for name, res in first.items():
        np.testing.assert_array_equal(res.u, again[name].u, err_msg=name)


def test_existing_folder_is_kept_unless_forced(tmp_path: Path) -> None:
    """An existing output folder is never replaced without force; with force a results one is."""
    out = tmp_path / "out"
    run_scenario(short(Scenario.paper()), out, figures=False)
    (out / "keep.txt").write_text("mine")
    with pytest.raises(ConfigError, match="exists; pass --force"):
        run_scenario(short(Scenario.paper()), out, figures=False)
    assert (out / "keep.txt").read_text() == "mine"
    run_scenario(short(Scenario.paper()), out, force=True, figures=False)
    assert not (out / "keep.txt").exists() and (out / "summary.json").is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_force_never_replaces_a_folder_tsctl_did_not_write(tmp_path: Path) -> None:
    """With force, only an empty or a tsctl results folder is replaced; others are kept."""
    project = tmp_path / "proj"
    project.mkdir()
    (project / "notes.txt").write_text("x")
    with pytest.raises(ConfigError, match="is not a tsctl results folder"):
        run_scenario(short(Scenario.paper()), project, force=True, figures=False)
    assert [p.name for p in project.iterdir()] == ["notes.txt"]
    (project / "summary.json").write_text('{"not": "tsctl"}')
    (project / "scenario.toml").write_text("name = 'x'\n")
    (project / "a.npz").write_bytes(b"")
    assert not results_folder(project)
    (tmp_path / "link").symlink_to(project)
    with pytest.raises(ConfigError, match="is a symbolic link, not a tsctl results folder"):
        run_scenario(short(Scenario.paper()), tmp_path / "link", force=True, figures=False)
    assert (project / "notes.txt").read_text() == "x"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "proj"]


def test_results_folder_recognises_what_tsctl_writes(tmp_path: Path) -> None:
    """A run's marker, or (an earlier tsctl) its summary.json, or scenario.toml beside *.npz."""
    run_scenario(short(Scenario.paper()), tmp_path / "a", figures=False)
    assert results_folder(tmp_path / "a")
    (tmp_path / "a" / "tsctl-folder.json").unlink()
    assert results_folder(tmp_path / "a")  # tsctl's summary.json of a run
    (tmp_path / "a" / "summary.json").unlink()
    assert results_folder(tmp_path / "a")  # scenario.toml with tsctl's header, and *.npz
    for npz in (tmp_path / "a").glob("*.npz"):
        npz.unlink()
    assert not results_folder(tmp_path / "a")


def test_a_folder_that_appears_during_the_run_is_not_replaced(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A second run into the same folder, finishing first, is kept; this run fails.

    Without force as with it (the other folder is not tsctl's), nothing is overwritten
    and no hidden staging folder remains.
    """
    out = tmp_path / "out"
    real = scenario_run.simulate

    def other_run_finishes(*args, **kwargs):  # type: ignore[no-untyped-def]
        out.mkdir(exist_ok=True)
        (out / "other.txt").write_text("the other run")
        return real(*args, **kwargs)

    monkeypatch.setattr(scenario_run, "simulate", other_run_finishes)
    for force in (False, True):
        with pytest.raises(ConfigError, match="appeared while this run was going|not a tsctl"):
            run_scenario(short(Scenario.paper()), out, force=force, figures=False)
        assert [p.name for p in out.iterdir()] == ["other.txt"]
        assert [p.name for p in tmp_path.iterdir()] == ["out"]
        (out / "other.txt").unlink()
        out.rmdir()


def test_a_concurrent_results_folder_is_not_overwritten(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """If another tsctl run publishes the same OUT first, this run (no force) leaves it."""
    out = tmp_path / "out"
    run_scenario(short(Scenario.paper(), 0.5), tmp_path / "first", figures=False)
    real = scenario_run.simulate

    def other_run_publishes(*args, **kwargs):  # type: ignore[no-untyped-def]
        if not out.exists():
            (tmp_path / "first").rename(out)
        return real(*args, **kwargs)

    monkeypatch.setattr(scenario_run, "simulate", other_run_publishes)
    with pytest.raises(ConfigError, match="appeared while this run was going"):
        run_scenario(short(Scenario.paper(), 0.3), out, figures=False)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scenario"]["run"]["duration"] == 0.5  # the other run's
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_the_published_folder_follows_the_umask(tmp_path: Path) -> None:
    """The results folder gets 0777 & ~umask, not the 0700 of its temporary staging folder."""
    old = os.umask(0o022)
    try:
        run_scenario(short(Scenario.paper()), tmp_path / "out", figures=False)
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "out").stat().st_mode) == 0o755


def test_a_failed_run_leaves_no_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """If the second controller fails, neither OUT nor a partial sibling remains.

    (A diverged run is not such a failure: the other controllers keep their results,
    ``tests/test_new_user.py``.)
    """
    calls = []
    real = scenario_run.simulate

    def flaky(*args, **kwargs):  # type: ignore[no-untyped-def]
        calls.append(1)
        if len(calls) == 2:
            raise TsctlError("the second run failed")
        return real(*args, **kwargs)

    monkeypatch.setattr(scenario_run, "simulate", flaky)
    with pytest.raises(TsctlError, match="second run failed"):
        run_scenario(short(Scenario.paper()), tmp_path / "out", figures=False)
    assert list(tmp_path.iterdir()) == []


def test_an_unwritable_output_folder_is_an_error(tmp_path: Path) -> None:
    """An output folder below a file cannot be created: TsctlError naming it."""
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(TsctlError, match="cannot write output folder"):
        run_scenario(short(Scenario.paper()), blocker / "out", figures=False)


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_resolved_scenarios_round_trip_through_toml(name: str, tmp_path: Path) -> None:
    """A scenario resolved for another arm writes TOML that reads back unchanged."""
    scenario = apply_overrides(Scenario.paper(), {"robot.spec": name})
    resolved = resolve(scenario, robot(name))
    file = tmp_path / "s.toml"
    file.write_text(resolved.to_toml())
    assert load_scenario(file) == resolved


def test_a_timing_key_of_the_default_law_only_is_an_error(tmp_path: Path) -> None:
    """[timing] move_time on the default circle (paper law) is refused, naming the key."""
    file = tmp_path / "s.toml"
    file.write_text("[timing]\nmove_time = 3.0\n")
    with pytest.raises(ConfigError, match=r'timing.move_time does not apply to the paper '
                       r'timing law, the default on a circle path: .*timing.kind = '
                       r'"rest-to-rest"'):
        load_scenario(file)
    file.write_text('[path]\nkind = "point-to-point"\n[timing]\nramp_time = 2.0\n')
    with pytest.raises(ConfigError, match="timing.ramp_time does not apply to the "
                       "rest-to-rest timing law"):
        load_scenario(file)
    file.write_text('[timing]\nkind = "constant"\nmove_time = 2.0\n')
    with pytest.raises(ConfigError, match="timing.move_time does not apply to the constant"):
        load_scenario(file)


def test_resolve_refuses_a_timing_value_its_law_ignores() -> None:
    """A Scenario built in Python with a ramp time on a point-to-point path is an error."""
    scenario = Scenario(path=PathSpec("point-to-point"), timing=TimingSpec(ramp_time=2.0))
    with pytest.raises(ConfigError, match="timing.ramp_time does not apply to the "
                       "rest-to-rest timing law"):
        resolve(scenario, robot("citedi_2dof"))


def test_changing_the_timing_law_drops_the_old_laws_values(tmp_path: Path) -> None:
    """A file's ramp time (default circle, paper law) goes when --path makes it rest-to-rest."""
    file = tmp_path / "s.toml"
    file.write_text("[timing]\nramp_time = 2.0\n")
    base = load_scenario(file)
    assert base.timing.ramp_time == 2.0 and base.timing.kind is None
    moved = apply_overrides(base, {"path.kind": "point-to-point"})
    assert moved.timing == TimingSpec()
    assert apply_overrides(base, {"gains.kp": 50.0}).timing.ramp_time == 2.0
    kept = apply_overrides(base, {"path.kind": "point-to-point", "timing.move_time": 3.0})
    assert resolve(kept, robot("citedi_2dof")).timing.move_time == 3.0


def test_one_joint_point_to_point_resolves() -> None:
    """A one-joint arm moves point-to-point, with its ends given or chosen by default."""
    r = tsctl.load_robot("ur5", joints=["elbow_joint"])
    one = {"robot.spec": "ur5", "robot.joints": ["elbow_joint"]}
    move = apply_overrides(Scenario.paper(), {**one, "path.kind": "point-to-point"})
    path = resolve(apply_overrides(move, {"path.start": [0.0], "path.goal": [1.0]}), r).path
    assert (path.start, path.goal) == ((0.0,), (1.0,))
    default = resolve(move, r).path
    assert default.start is not None and default.goal is not None
    assert default.goal[0] - default.start[0] == pytest.approx(2 * default_radius(r, (0,)))
    with pytest.raises(ConfigError, match="a circle needs two"):
        resolve(apply_overrides(Scenario.paper(), one), r)


def test_plane_joints_are_the_joints_the_path_moves() -> None:
    """joint_space.png: a circle's joints; a finite path's two widest-moving joints."""
    ur5 = robot("ur5")
    p2p = resolve(apply_overrides(Scenario.paper(), {"robot.spec": "ur5",
                                                     "path.kind": "point-to-point"}), ur5)
    assert plane_joints(p2p) == (1, 2)
    moved = p2p.replace(path=PathSpec("point-to-point", start=(0, 0, 0, 0, 0, 0),
                                      goal=(0, 0.1, 0, 0.5, 0, -1.0)))
    assert plane_joints(moved) == (3, 5)
    points = ((0, 0, 0, 0, 0, 0), (0.2, 0, 0, 0, 0, 0.3), (0.1, 0, -0.6, 0, 0, 0))
    waypoints = p2p.replace(path=PathSpec("waypoints", points=points))
    assert plane_joints(waypoints) == (2, 5)
    circle = resolve(apply_overrides(Scenario.paper(), {"robot.spec": "ur5"}), ur5)
    assert plane_joints(circle) == (1, 2)


def test_changing_the_path_kind_renames_and_drops_the_paper_timing() -> None:
    """A point-to-point run of the paper arm is named for it and gets a rest-to-rest law."""
    scenario = apply_overrides(Scenario.paper(), {"path.kind": "point-to-point"})
    assert scenario.name == "citedi_2dof-point-to-point"
    assert scenario.timing.kind is None and scenario.path == PathSpec("point-to-point")
    assert resolve(scenario, robot("citedi_2dof")).timing.kind == "rest-to-rest"


EXAMPLES = sorted((Path(__file__).parents[1] / "docs" / "scenarios").glob("*.toml"))


@pytest.mark.parametrize("file", EXAMPLES, ids=[f.stem for f in EXAMPLES])
def test_example_scenarios_load_and_resolve(file: Path) -> None:
    """Every scenario in docs/scenarios reads, resolves for its robot and round-trips."""
    scenario = load_scenario(file)
    resolved = resolve(scenario, robot(scenario.robot.spec))
    assert from_dict(resolved.to_dict()) == resolved, file.name


def test_docs_paper_scenario_is_the_main_job() -> None:
    """docs/scenarios/paper.toml describes exactly Scenario.paper()."""
    assert load_scenario(EXAMPLES[0].with_name("paper.toml")) == Scenario.paper()


def test_a_run_folder_says_what_it_is(tmp_path: Path) -> None:
    """OUT/tsctl-folder.json marks a results folder of tsctl run (kind, scenario name)."""
    run_scenario(short(Scenario.paper()), tmp_path / "a", figures=False)
    marker = json.loads((tmp_path / "a" / "tsctl-folder.json").read_text())
    assert marker["kind"] == "run" and marker["name"] == "paper"
    assert marker["tsctl"] == tsctl.__version__


def test_force_never_replaces_a_sweep_folder(tmp_path: Path) -> None:
    """A folder whose marker says sweep (or a table of tsctl sweep) is not replaced by force."""
    for marker in ('{"kind": "sweep", "name": "s"}', None):
        out = tmp_path / "sweep"
        out.mkdir()
        (out / "runs.csv").write_text("run,run_id,point,sample,controller\n")
        (out / "summary.json").write_text(json.dumps(
            {"tsctl": tsctl.__version__, "scenario": "paper", "controllers": {},
             "table": "runs.csv", "runs": 0}))
        if marker is not None:
            (out / "tsctl-folder.json").write_text(marker)
        assert not results_folder(out)
        with pytest.raises(ConfigError, match="is a sweep folder"):
            run_scenario(short(Scenario.paper()), out, force=True, figures=False)
        assert (out / "runs.csv").is_file()
        for path in out.iterdir():
            path.unlink()
        out.rmdir()


def test_two_runs_never_share_a_results_folder(tmp_path: Path) -> None:
    """While one `tsctl run` writes OUT, a second run into OUT is refused at once."""
    import subprocess
    import sys
    import time

    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "tsctl", "run", "--duration", "300",
                                "--no-figures", "--out", str(out)], stderr=subprocess.PIPE,
                               text=True)
    try:
        deadline = time.monotonic() + 120
        while not list(tmp_path.glob(".out.partial-*")) and time.monotonic() < deadline:
            assert process.poll() is None, process.stderr.read() if process.stderr else ""
            time.sleep(0.05)
        start = time.monotonic()
        with pytest.raises(ConfigError, match="being written by another tsctl process"):
            run_scenario(short(Scenario.paper(), 0.2), out, force=True, figures=False)
        assert time.monotonic() - start < 10.0  # refused before it runs, not after
        assert not out.exists()
    finally:
        process.kill()
        process.wait(timeout=60)


def test_a_stale_run_lock_is_taken_over(tmp_path: Path) -> None:
    """A lock file left by a killed run (no process holds it) does not block OUT."""
    (tmp_path / ".out.lock").write_text("pid 999999999 on this host\n")
    run_scenario(short(Scenario.paper()), tmp_path / "out", figures=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_folders_of_tsctl_are_never_nested_or_replaced_with_their_contents(
        tmp_path: Path) -> None:
    """A folder of tsctl is never written inside another, nor replaced with one inside.

    --force does not replace a results folder that holds another folder of tsctl (it
    would go with it).
    """
    outer = tmp_path / "outer"
    run_scenario(short(Scenario.paper()), outer, figures=False)
    with pytest.raises(ConfigError, match="inside"):
        run_scenario(short(Scenario.paper()), outer / "inner", figures=False)
    assert not (outer / "inner").exists()
    (outer / "sweep").mkdir()  # a sweep folder someone wrote inside it
    (outer / "sweep" / "tsctl-folder.json").write_text('{"kind": "sweep", "name": "s"}')
    with pytest.raises(ConfigError, match="holds another folder of tsctl"):
        run_scenario(short(Scenario.paper()), outer, force=True, figures=False)
    assert (outer / "sweep" / "tsctl-folder.json").is_file()

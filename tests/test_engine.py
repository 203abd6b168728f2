"""The plant engine seam: simulate, the scenario and the CLI take the plant as an engine."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from mujoco_models import ARM3_JOINTS, ARM3_MJCF, ARM3_URDF
from scenarios import circle_for, robot

from tsctl import simulate
from tsctl.cli import main
from tsctl.control import TimeScalingController
from tsctl.exceptions import ConfigError
from tsctl.model_error import ModelError, make_plant, make_plant_engine
from tsctl.scenario import Scenario
from tsctl.scenario.parse import from_dict
from tsctl.simulation import Simulator
from tsctl.simulation.engine import PlantEngine

QUICK = ["--duration", "0.5", "--no-figures", "--controller", "time-scaling"]
ARM3 = ["--robot", str(ARM3_URDF), "--joints", ",".join(ARM3_JOINTS),
        "--path", "point-to-point", "--start", "0,0.2,0", "--goal", "0.3,0.5,0.2"]


def test_simulate_on_an_engine_equals_simulate_on_the_robot():
    """A Pinocchio engine passed to simulate gives the run simulate builds from the robot."""
    r = robot("citedi_2dof")
    plant = make_plant(r, ModelError(mass_scale=1.2))
    reference = circle_for(r, (0, 1))
    a = simulate(TimeScalingController(r, reference), plant, duration=1.0, substeps=2)
    engine = make_plant_engine(r, ModelError(mass_scale=1.2), substeps=2)
    assert isinstance(engine, Simulator) and isinstance(engine, PlantEngine)
    b = simulate(TimeScalingController(r, reference), engine, duration=1.0)
    c = simulate(TimeScalingController(r, reference), engine, duration=1.0)  # reset again
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(b.q, c.q)
    assert b.info["substeps"] == 2 and b.info["plant_model"]["engine"] == "pinocchio"


def test_simulate_checks_the_engine():
    r = robot("citedi_2dof")
    controller = TimeScalingController(r, circle_for(r, (0, 1)))
    with pytest.raises(ConfigError, match="steps at 500 Hz, the controller at 1000 Hz"):
        simulate(controller, Simulator(r, rate=500.0))
    with pytest.raises(ConfigError, match="takes 2 substeps"):
        simulate(controller, Simulator(r, substeps=2), substeps=3)
    with pytest.raises(ConfigError, match="plant must be a Robot or a plant engine"):
        simulate(controller, "citedi_2dof")  # type: ignore[arg-type]


def test_scenario_keys_round_trip():
    """The armature and plant keys read, and write back to the same scenario."""
    data = {"robot": {"spec": str(ARM3_URDF), "armature": {"a1": 0.1, "a2": 0.0}},
            "model_error": {"plant_mjcf": str(ARM3_MJCF), "plant_joints": {"a1": "robot0_a1"},
                            "plant_actuators": "optional", "armature_scale": 1.5,
                            "plant_armature": 0.02}}
    scenario = from_dict(data)
    assert scenario.robot.armature == (("a1", 0.1), ("a2", 0.0))
    error = scenario.model_error
    assert error.plant_engine == "mujoco" and error.plant_joints == (("a1", "robot0_a1"),)
    again = from_dict(scenario.to_dict())
    assert again == scenario


@pytest.mark.parametrize("table, match", [
    ({"plant_engine": "pinocchio", "plant_mjcf": str(ARM3_MJCF)}, "integrated by MuJoCo"),
    ({"plant_engine": "ode"}, "plant_engine must be one of pinocchio, mujoco"),
    ({"plant_mjcf": "no/such/file.xml"}, "model_error.plant_mjcf: file .*does not exist"),
    ({"plant_joints": {"a1": "b1"}}, "apply to a plant_mjcf only"),
    ({"plant_joints": ["a1"]}, "must be a table"),
    ({"plant_armature": -1.0}, "plant_armature must be >= 0"),
])
def test_bad_scenario_plant_keys(table, match):
    with pytest.raises(ConfigError, match=match):
        from_dict({"model_error": table})


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_error_line(err: str) -> str:
    lines = [x for x in err.strip().splitlines() if x]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def test_cli_runs_an_mjcf_plant_and_records_it(tmp_path: Path, capsys):
    """--plant-mjcf: the engine and file are in scenario.toml, summary.json and the header."""
    pytest.importorskip("mujoco")
    out = tmp_path / "run"
    code, stdout, err = run(capsys, "run", *QUICK, *ARM3, "--plant-mjcf", str(ARM3_MJCF),
                            "--plant-mass-scale", "1", "--out", str(out))
    assert code == 0, err
    head = stdout.splitlines()[0]
    assert f"plant engine mujoco (MJCF {ARM3_MJCF}, implicitfast)" in head
    assert "the model's torque limits on 2 joints" in head
    toml = (out / "scenario.toml").read_text()
    assert f'plant_mjcf = "{ARM3_MJCF}"' in toml and 'plant_engine = "mujoco"' in toml
    summary = json.loads((out / "summary.json").read_text())
    plant = summary["plant"]
    assert plant["engine"] == "mujoco" and plant["model"] == str(ARM3_MJCF)
    assert plant["torque_limits"] == {"a2": [-10.0, 10.0], "a3": [-3.0, 3.0]}
    assert summary["command_limit"] == [40.0, 10.0, 3.0]  # the MJCF's limits applied
    code, _, err = run(capsys, "run", str(out / "scenario.toml"), "--no-figures", "--out",
                       str(tmp_path / "again"))
    assert code == 0, err


def test_cli_runs_the_estimates_urdf_in_mujoco(tmp_path: Path, capsys):
    pytest.importorskip("mujoco")
    code, stdout, err = run(capsys, "run", *QUICK, "--plant-engine", "mujoco", "--out",
                            str(tmp_path / "run"))
    assert code == 0, err
    assert "plant engine mujoco (URDF " in stdout.splitlines()[0]
    assert "citedi_2dof.urdf, euler)" in stdout.splitlines()[0]


def test_cli_bad_mjcf_inputs_are_one_line_errors(tmp_path: Path, capsys):
    """Missing file, unmatched joint, unactuated joint: exit 2, the file and joint named."""
    pytest.importorskip("mujoco")
    code, _, err = run(capsys, "run", *QUICK, *ARM3, "--plant-mjcf", str(tmp_path / "x.xml"),
                       "--out", str(tmp_path / "a"))
    assert code == 2 and "x.xml does not exist" in one_error_line(err)
    renamed = tmp_path / "renamed.xml"
    renamed.write_text(ARM3_MJCF.read_text().replace("robot0_a2", "elbow"))
    code, _, err = run(capsys, "run", *QUICK, *ARM3, "--plant-mjcf", str(renamed), "--out",
                       str(tmp_path / "b"))
    line = one_error_line(err)
    assert code == 2 and "renamed.xml has no joint for the estimate's joint 'a2'" in line
    code, _, err = run(capsys, "run", *QUICK, *ARM3, "--plant-mjcf", str(renamed),
                       "--plant-joint", "a2=elbow", "--out", str(tmp_path / "c"))
    assert code == 0, err
    bare = tmp_path / "bare.xml"
    bare.write_text(ARM3_MJCF.read_text().replace(
        '<motor name="motor2" joint="robot0_a2" gear="2" ctrlrange="-5 5"/>', "").replace(
        '<key name="home" qpos="0 0.5 -0.5 0.02" ctrl="0 0 -0.5 0.02"/>', ""))
    code, _, err = run(capsys, "run", *QUICK, *ARM3, "--plant-mjcf", str(bare), "--out",
                       str(tmp_path / "d"))
    line = one_error_line(err)
    assert code == 2 and "bare.xml: joint 'robot0_a2' has no actuator" in line
    code, _, err = run(capsys, "run", *QUICK, *ARM3, "--plant-mjcf", str(bare),
                       "--plant-actuators", "optional", "--out", str(tmp_path / "e"))
    assert code == 0, err


def test_cli_armature_options(tmp_path: Path, capsys):
    code, stdout, err = run(capsys, "run", *QUICK, "--armature", "joint1=0.01",
                            "--plant-armature", "0.02", "--armature-scale", "2", "--out",
                            str(tmp_path / "run"))
    assert code == 0, err
    assert "plant armature given, plant armature x2" in stdout.splitlines()[0]
    toml = (tmp_path / "run" / "scenario.toml").read_text()
    assert "[robot.armature]\njoint1 = 0.01" in toml and "plant_armature = 0.02" in toml
    code, _, err = run(capsys, "run", *QUICK, "--armature", "joint1=-1", "--out",
                       str(tmp_path / "bad"))
    assert code == 2 and "--armature" in one_error_line(err)


def test_changing_the_robot_drops_the_plant_model():
    """A plant MJCF and its joint map belong to the robot they were given for.

    The engine the MJCF brought stays: the new robot's URDF is then compiled by MuJoCo.
    """
    from tsctl.scenario.options import apply_overrides

    base = Scenario.paper().replace(model_error=ModelError(
        plant_mjcf=str(ARM3_MJCF), plant_joints=(("joint1", "robot0_a1"),)))
    changed = apply_overrides(base, {"robot.spec": "ur5"})
    assert changed.model_error.plant_mjcf is None and changed.model_error.plant_joints is None
    assert changed.model_error.plant_engine == "mujoco"


def test_inspect_shows_the_armature(capsys):
    """The armature given is in the text and the JSON of tsctl inspect."""
    code, out, err = run(capsys, "inspect", "ur5", "--armature", "elbow_joint=0.3")
    assert code == 0, err
    assert "armature: shoulder_pan_joint 0, shoulder_lift_joint 0, elbow_joint 0.3" in out
    code, out, err = run(capsys, "inspect", "ur5", "--json")
    assert "armature:" not in out
    assert [j["armature"] for j in json.loads(out)["joints"]] == [0.0] * 6

"""URDF and MJCF read into MuJoCo: geometry dropped, joints welded as Pinocchio locks them."""

import numpy as np
import pinocchio as pin
import pytest

mujoco = pytest.importorskip("mujoco")

from mujoco_models import ARM3_MJCF, ARM3_URDF  # noqa: E402

from tsctl.exceptions import PlantModelError  # noqa: E402
from tsctl.inputs import InputFileUsageError  # noqa: E402
from tsctl.robot import load_robot  # noqa: E402
from tsctl.simulation.mujoco_engine.spec import (  # noqa: E402
    compile_spec,
    mjcf_spec,
    urdf_spec,
    weld,
)


def _mass_matrix(model, qpos, qvel=None):
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    if qvel is not None:
        data.qvel[:] = qvel
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    return M, data.qfrc_bias.copy()


@pytest.mark.parametrize("name, locked", [
    ("panda", {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.035}),
    ("ur5", {"elbow_joint": 1.2, "wrist_3_joint": -0.4}),
])
def test_welded_urdf_joints_give_pinocchios_reduced_model(name, locked):
    """Welding joints in MuJoCo gives the mass matrix and bias of Pinocchio's locked model."""
    robot = load_robot(name, locked=locked, joints=[
        j for j in load_robot(name).joint_names + tuple(locked) if j not in locked])
    spec = urdf_spec(robot.urdf_path)
    weld(spec, dict(robot.locked_joints), robot.urdf_path)
    spec.compiler.fusestatic = True
    model = compile_spec(spec, robot.urdf_path)
    assert model.nv == robot.dof
    rng = np.random.default_rng(3)
    data = robot.model.createData()
    for _ in range(5):
        q, v = rng.uniform(-1.5, 1.5, robot.dof), rng.uniform(-2, 2, robot.dof)
        M, bias = _mass_matrix(model, q, v)
        Mp = pin.crba(robot.model, data, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        assert np.abs(M - Mp).max() < 1e-12 * max(1.0, np.abs(Mp).max()), name
        assert np.allclose(bias, pin.rnea(robot.model, data, q, v, 0 * v), atol=1e-10), name


def test_weld_sign_matters():
    """The welded value enters the model: welding the gripper elsewhere changes M."""
    spec_a, spec_b = urdf_spec(ARM3_URDF), urdf_spec(ARM3_URDF)
    weld(spec_a, {"f1": 0.0, "a3": 0.5}, ARM3_URDF)
    weld(spec_b, {"f1": 0.0, "a3": -0.5}, ARM3_URDF)
    Ma, _ = _mass_matrix(compile_spec(spec_a, ARM3_URDF), [0.1, 0.2])
    Mb, _ = _mass_matrix(compile_spec(spec_b, ARM3_URDF), [0.1, 0.2])
    assert np.abs(Ma - Mb).max() > 1e-4


def test_mjcf_geometry_no_inertia_needs_is_dropped():
    """A mesh file that does not exist is harmless when every moving body has <inertial>."""
    spec = mjcf_spec(ARM3_MJCF)
    assert len(list(spec.meshes)) == 0
    compile_spec(spec, ARM3_MJCF)


def test_mjcf_geometry_an_inertia_needs_must_load(tmp_path):
    """A moving body without <inertial> keeps its mesh: a missing file names the model."""
    text = ARM3_MJCF.read_text().replace(
        '<inertial pos="0 0.01 0.2" mass="2.0" fullinertia="0.05 0.045 0.01 0.001 0 0.002"/>',
        "")
    path = tmp_path / "arm.xml"
    path.write_text(text)
    spec = mjcf_spec(path)
    with pytest.raises(PlantModelError, match="MuJoCo cannot compile .*arm.xml") as info:
        compile_spec(spec, path)
    assert "\n" not in str(info.value)


def test_missing_and_corrupt_mjcf_files_are_one_line_errors(tmp_path):
    """A missing MJCF and one MuJoCo cannot read are errors naming the file."""
    with pytest.raises(InputFileUsageError, match="plant MJCF file .*nope.xml does not exist"):
        mjcf_spec(tmp_path / "nope.xml")
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body><joint type='spin'/></body></worldbody></mujoco>")
    with pytest.raises(PlantModelError, match="MuJoCo cannot read the plant MJCF .*bad.xml"):
        mjcf_spec(bad)

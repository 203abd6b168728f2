"""MuJoCo plants built from tsctl's plant URDF and from independent MJCF files."""

import functools

import numpy as np
import pinocchio as pin
import pytest

mujoco = pytest.importorskip("mujoco")

from mujoco_models import (  # noqa: E402
    ARM3_JOINTS,
    ARM3_MJCF,
    ARM3_URDF,
    FR3_HOME,
    FR3_JOINTS,
    fr3_files,
    ur5e_file,
)
from scenarios import robot  # noqa: E402

from tsctl.exceptions import PlantModelError  # noqa: E402
from tsctl.model_error import ModelError, add_payload, make_plant, make_plant_engine  # noqa: E402
from tsctl.robot import load_robot  # noqa: E402
from tsctl.simulation.mujoco_engine import mjcf_plant, urdf_plant  # noqa: E402
from tsctl.simulation.mujoco_engine.build import MjcfEdits  # noqa: E402


def dynamics(plant, q, v):
    """MuJoCo's M and bias at ``q, v`` (the plant's joint order)."""
    plant.reset(q, v)
    M = np.zeros((plant.model.nv,) * 2)
    mujoco.mj_fullM(plant.model, plant.data, M)
    order = plant._vadr
    return M[np.ix_(order, order)], plant.data.qfrc_bias[order].copy()


def pinocchio_dynamics(r, q, v):
    data = r.model.createData()
    M = pin.crba(r.model, data, r.pin_q(q))
    return np.triu(M) + np.triu(M, 1).T, pin.rnea(r.model, data, r.pin_q(q), v, 0 * v)


def assert_same_dynamics(engine, r, what, tol=1e-12, states=5):
    rng = np.random.default_rng(7)
    for _ in range(states):
        q = r.q_initial + rng.uniform(-1.0, 1.0, r.dof)
        v = rng.uniform(-1.5, 1.5, r.dof)
        M, bias = dynamics(engine, q, v)
        Mp, bp = pinocchio_dynamics(r, q, v)
        scale = max(1.0, np.abs(Mp).max())
        assert np.abs(M - Mp).max() <= tol * scale, f"{what}: M differs"
        assert np.abs(bias - bp).max() <= tol * max(1.0, np.abs(bp).max()) * 10, \
            f"{what}: bias differs"


@pytest.mark.parametrize("name", ["citedi_2dof", "ur5", "panda"])
def test_urdf_plant_is_tsctls_plant_with_model_error(name):
    """The plant's URDF compiled by MuJoCo has the plant's M and bias, model error included."""
    r = robot(name)
    error = ModelError(plant_engine="mujoco", mass_scale=1.3, payload_mass=1.5,
                       payload_offset=(0.0, 0.02, 0.05), plant_armature=0.04)
    engine = make_plant_engine(r, error)
    plant = make_plant(r, error)
    assert np.allclose(plant.armature, 0.04)
    assert_same_dynamics(engine, plant, name)
    assert engine.describe()["source"] == "urdf"
    assert engine.describe()["integrator"] == "euler"


def test_urdf_plant_needs_a_urdf():
    r = robot("ur5")
    with pytest.raises(PlantModelError, match="no URDF file for MuJoCo"):
        urdf_plant(r.replace(urdf_path=None))


def test_urdf_plant_friction_is_the_plants():
    """Viscous friction is damping, the mean Coulomb value frictionloss, the rest an offset."""
    r = robot("citedi_2dof")
    engine = urdf_plant(r)
    fr = r.friction
    assert np.allclose(engine.model.dof_damping, fr.viscous)
    assert np.allclose(engine.model.dof_frictionloss,
                       (fr.coulomb_positive + fr.coulomb_negative) / 2)
    engine.step(np.zeros(2))
    assert np.allclose(engine.data.qfrc_applied,
                       -(fr.coulomb_positive - fr.coulomb_negative) / 2)


def arm3_estimate(**kwargs):
    return load_robot(ARM3_URDF, joints=ARM3_JOINTS, locked={"f1": 0.03}, **kwargs)


def test_mjcf_plant_is_the_model_the_file_describes():
    """The hand-written MJCF twin of a URDF, gripper welded, equals Pinocchio's locked model."""
    est = arm3_estimate(armature=0.02)  # the MJCF's armature
    plant = mjcf_plant(ARM3_MJCF, est)
    assert plant.describe()["welded"] == {"robot0_f1": 0.03}
    assert plant.model.nv == 3 and plant.model.nu == 3  # the gripper servo went with f1
    assert_same_dynamics(plant, est, "arm3")


def test_mjcf_model_error_scales_masses_and_adds_payload():
    """mass_scale and a payload on an MJCF act as on tsctl's Pinocchio plant."""
    est = arm3_estimate(armature=0.02)
    edits = MjcfEdits(mass_scale=1.4, payload_mass=0.7, payload_frame="tool",
                      payload_offset=(0.05, 0.01, 0.0))
    plant = mjcf_plant(ARM3_MJCF, est, edits=edits)
    model = make_plant(est, ModelError(mass_scale=1.4)).model
    model = add_payload(model, "link3", 0.7, (0.15, 0.01, 0.0))  # site 'tool' at x = 0.1
    assert_same_dynamics(plant, est.replace(model=model), "arm3 with model error")


def test_mjcf_armature_edits():
    """plant_armature replaces the file's armature per joint, armature_scale scales it."""
    est = arm3_estimate()
    error = ModelError(plant_mjcf=str(ARM3_MJCF), plant_armature=(("a2", 0.5),),
                       armature_scale=2.0)
    engine = make_plant_engine(est, error)
    assert engine.describe()["armature"] == [0.04, 1.0, 0.04]
    assert np.allclose(engine.robot.armature, [0.04, 1.0, 0.04])  # the plant's record


def test_ur5e_mjcf_against_the_ur5_estimate():
    """Menagerie's UR5e, written independently of the ERD UR5, is a plant for its joints."""
    path = ur5e_file()
    est = robot("ur5")
    plant = mjcf_plant(path, est)
    info = plant.describe()
    assert info["joints"] == {j: j for j in est.joint_names}
    assert info["welded"] == {}
    assert info["armature"] == [0.1] * 6
    assert np.allclose(plant.command_limit, [150, 150, 150, 28, 28, 28])
    M, _ = dynamics(plant, est.q_initial, np.zeros(6))
    Mp, _ = pinocchio_dynamics(est, est.q_initial, np.zeros(6))
    assert 0.05 < np.abs(M - Mp).max() / np.abs(Mp).max() < 1.0  # another arm, same joints


def test_fr3_mjcf_against_its_urdf():
    """franky-sim's FR3: fingers welded, servos neutralised, limits, armature, friction."""
    urdf, xml = fr3_files()
    est = load_robot(urdf, joints=FR3_JOINTS)
    plant = mjcf_plant(xml, est)
    info = plant.describe()
    assert set(info["welded"]) == {"finger_joint1", "finger_joint2"}
    assert plant.model.nv == 7 and plant.model.nu == 7 and plant.model.neq == 0
    assert info["actuators"]["neutralised"] == list(FR3_JOINTS)
    assert np.allclose(plant.command_limit, [87] * 4 + [12] * 3)
    assert info["armature"] == [0.195] * 4 + [0.074] * 3
    assert info["damping"] == [0.21] * 7
    assert info["frictionloss"] == [1.137] * 4 + [0.763, 0.44, 0.248]
    assert info["integrator"] == "implicitfast"
    q = np.array(FR3_HOME)
    M, _ = dynamics(plant, q, np.zeros(7))
    Mp, _ = pinocchio_dynamics(est, q, np.zeros(7))
    gap = np.abs(M - np.diag(info["armature"]) - Mp).max() / np.abs(Mp).max()
    assert gap < 0.02, gap  # the hand's inertia differs between the two files
    assert Mp[6, 6] < 0.003 < info["armature"][6]  # the wrist: armature dominates


@functools.cache
def fr3_runs(controllers=("lookahead",), adapt=True):
    """The FR3 rows' circle and move (scripts/reproduce_plants.py): MJCF as written."""
    import tempfile
    from pathlib import Path

    from scenarios import load_script

    fr3_files()
    script = load_script("reproduce_plants")
    plant = next(p for p in script.PLANTS if p.label == "fr3.xml as written")
    with tempfile.TemporaryDirectory() as folder:
        tasks = script.scenarios(plant, Path(folder))
        runs = {task: script.run_scenario(s.replace(controllers=controllers, adapt=adapt),
                                          figures=False) for task, s in tasks.items()}
    return script, tasks, runs


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:joint .* left its range")
def test_fr3_mjcf_plant_saturates_only_at_the_start():
    """On the FR3 MJCF, lookahead --adapt saturates no step after 3 s (circle), 0.25 s (move)."""
    script, tasks, runs = fr3_runs()
    circle, move = runs["circle"]["lookahead"], runs["move"]["lookahead"]
    assert script.saturated_after(circle, script.CIRCLE_SETTLE) == 0
    assert script.saturated_after(move, script.START_UP) == 0
    assert circle.info["plant_model"]["source"] == "mjcf"


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:joint .* left its range")
def test_fr3_mjcf_plant_meets_the_tracking_targets():
    """On the FR3 MJCF, lookahead --adapt tracks the circle within 0.01 rad RMS, the goal 2e-3.

    The identifier's armature column carries the MJCF's rotors (circle 0.0132 rad RMS
    with the fixed estimate), and the hold's friction compensation by the error's sign
    the identified frictionloss (2.9e-3 rad fixed; measured 0.0009 rad and 2.4e-4 rad).
    """
    script, tasks, runs = fr3_runs()
    circle, move = runs["circle"]["lookahead"], runs["move"]["lookahead"]
    assert circle.metrics(3.0).rms_error <= 0.01
    assert np.abs(move.q[-1] - np.asarray(tasks["move"].path.goal)).max() <= 2e-3


def test_fr3_mjcf_against_the_fr3_preset_by_prefix():
    """The fr3 preset's joint1..7 find the MJCF's fr3_joint1..7 under the prefix 'fr3_'."""
    _, xml = fr3_files()
    est = load_robot("fr3")
    plant = mjcf_plant(xml, est)
    info = plant.describe()
    assert info["joints"] == {f"joint{i}": f"fr3_joint{i}" for i in range(1, 8)}
    M, _ = dynamics(plant, est.q_initial, np.zeros(7))
    Mp, _ = pinocchio_dynamics(est, est.q_initial, np.zeros(7))
    assert np.abs(M - np.diag(info["armature"]) - Mp).max() / np.abs(Mp).max() < 0.02

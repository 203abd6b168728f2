import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import tsctl
from tsctl.control.model import EstimatedModel
from tsctl.exceptions import ConfigError, JointError, RobotNotFound, URDFError
from tsctl.robot.presets import PRESETS

ROBOTS = Path(__file__).resolve().parents[1] / "tsctl" / "robot" / "shipped"


def test_paper_arm_loads_with_sidecar():
    """The shipped paper arm has volts, u_max = 2 V, asymmetric friction and q(0) = (1, 0)."""
    r = tsctl.load_robot("citedi_2dof")
    assert r.dof == 2 and r.joint_names == ("joint1", "joint2")
    np.testing.assert_allclose(r.command_limit, [2.0, 2.0])
    assert r.command_unit == "V"
    assert np.all(r.friction.coulomb_positive != r.friction.coulomb_negative)
    np.testing.assert_allclose(r.q_initial, [1.0, 0.0])
    np.testing.assert_allclose(r.torque_limit, r.command_gain * 2.0)


def test_panda_locks_the_fingers():
    """Panda loads 7 controlled joints; the fingers are locked out of the model."""
    r = tsctl.load_robot("panda")
    assert r.dof == 7 and all("finger" not in j for j in r.joint_names)
    assert r.visual_model is not None and r.visual_model.ngeoms > 0
    np.testing.assert_allclose(r.torque_limit, [87, 87, 87, 87, 12, 12, 12])


def test_choose_joints_and_lock_others():
    """Controlling three UR5 joints locks the other three at the given values."""
    locked = {"wrist_1_joint": 0.3, "wrist_2_joint": -0.2, "wrist_3_joint": 0.1}
    r = tsctl.load_robot("ur5", joints=["shoulder_pan_joint", "shoulder_lift_joint",
                                        "elbow_joint"], locked=locked)
    full = tsctl.load_robot("ur5")
    assert r.dof == 3
    q3 = np.array([0.1, -0.5, 0.7])
    g3 = pin.computeGeneralizedGravity(r.model, r.model.createData(), q3)
    q6 = np.array([0.1, -0.5, 0.7, 0.3, -0.2, 0.1])
    g6 = pin.computeGeneralizedGravity(full.model, full.model.createData(), q6)
    np.testing.assert_allclose(g3, g6[:3], atol=1e-9)


def test_overrides_and_command_gain():
    """Torque limits and K override the URDF; u_max = tau_max / K."""
    r = tsctl.load_robot("ur5", torque_limits={"elbow_joint": 40.0}, command_gain=10.0)
    assert r.torque_limit[2] == pytest.approx(40.0)
    assert r.command_limit[2] == pytest.approx(4.0)
    assert r.command_limit[0] == pytest.approx(15.0)


def test_zero_effort_without_override_names_the_joint():
    """double_pendulum has effort 0: the error names the joint and the override."""
    with pytest.raises(JointError, match="joint 'joint1' has no usable effort limit") as info:
        tsctl.load_robot("double_pendulum")
    assert info.value.joint == "joint1"
    r = tsctl.load_robot("double_pendulum", torque_limits=5.0)
    np.testing.assert_allclose(r.torque_limit, [5.0, 5.0])


def test_continuous_joints_work():
    """Kinova's continuous joints (nq = 2) map q to (cos, sin) consistently."""
    r = tsctl.load_robot("kinova")
    assert r.dof == 6 and r.model.nq == 9
    q = np.linspace(-1, 1, 6)
    pq = r.pin_q(q)
    data = r.model.createData()
    pin.forwardKinematics(r.model, data, pq)
    q2 = q + 2 * math.pi
    data2 = r.model.createData()
    pin.forwardKinematics(r.model, data2, r.pin_q(q2))
    for a, b in zip(data.oMi, data2.oMi, strict=True):
        np.testing.assert_allclose(a.homogeneous, b.homogeneous, atol=1e-12)
    v = np.ones(6) * 0.1
    pin.rnea(r.model, data, pq, v, v)  # accepted by Pinocchio


def test_urdf_path_and_sidecar_autodiscovery():
    """A URDF given by path loads, and its sidecar beside it is read."""
    r = tsctl.load_robot(ROBOTS / "citedi_2dof.urdf")
    assert r.command_unit == "V" and r.dof == 2


def test_unknown_robot_suggests_names():
    """An unknown name lists close known names."""
    with pytest.raises(RobotNotFound, match="Did you mean .*panda") as info:
        tsctl.load_robot("pandaa")
    assert "panda" in info.value.close


def test_missing_and_malformed_urdf(tmp_path):
    """A missing URDF (a usage error) and a malformed one give errors naming the file."""
    with pytest.raises(tsctl.TsctlError, match="nope.urdf does not exist"):
        tsctl.load_robot(tmp_path / "nope.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(URDFError, match="bad.urdf"):
        tsctl.load_robot(bad)


def test_floating_base_is_refused():
    """A floating-base model is refused with a clear error."""
    with pytest.raises(URDFError, match="floating base"):
        tsctl.load_robot("solo12")


def test_unknown_joint_lists_valid_joints():
    """Asking for a joint that does not exist lists the valid ones."""
    with pytest.raises(JointError, match="Valid joints: shoulder_pan_joint"):
        tsctl.load_robot("ur5", joints=["elbow"])


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_limits_are_refused(value):
    """Zero, negative or non-finite limits and gains raise ConfigError."""
    with pytest.raises(ConfigError, match="must be a finite number > 0"):
        tsctl.load_robot("ur5", torque_limits={"elbow_joint": value})
    with pytest.raises(ConfigError, match="must be a finite number > 0"):
        tsctl.load_robot("ur5", command_gain=value)


def test_presets_are_sorted_and_all_load():
    """The preset table is sorted by name and every entry loads as a fixed-base arm."""
    names = [p.name for p in PRESETS]
    assert names == sorted(names)
    for preset in PRESETS:
        r = tsctl.load_robot(preset.name)
        expected = len(preset.controlled_joints) if preset.controlled_joints else r.dof
        assert r.dof == expected, preset.name
        assert np.all(r.torque_limit > 0), preset.name


def test_folder_named_like_a_robot_is_not_a_urdf(tmp_path, monkeypatch):
    """A folder ./panda in the working directory does not shadow the robot name."""
    (tmp_path / "panda").mkdir()
    monkeypatch.chdir(tmp_path)
    assert tsctl.load_robot("panda").dof == 7


def test_malformed_urdf_reason_in_one_line(tmp_path, capfd):
    """The parser's reason (a revolute joint without limits) is in the error, not on fd 2."""
    bad = tmp_path / "nolimit.urdf"
    bad.write_text('<robot name="x"><link name="a"/><link name="b"/>'
                   '<joint name="j" type="revolute"><parent link="a"/><child link="b"/>'
                   '<axis xyz="0 0 1"/></joint></robot>')
    with pytest.raises(URDFError, match=r"Joint \[j\] is of type REVOLUTE but it does not "
                                        r"specify limits"):
        tsctl.load_robot(bad)
    out, err = capfd.readouterr()
    assert err == "" and out == ""


def test_subset_of_sidecar_joints_keeps_the_sidecar_posture():
    """Controlling joint2 of the paper arm locks joint1 at the sidecar's q(0) = 1 rad."""
    r = tsctl.load_robot("citedi_2dof", joints=["joint2"])
    assert r.dof == 1 and r.q_initial.tolist() == [0.0]
    data = r.model.createData()
    pin.forwardKinematics(r.model, data, np.zeros(1))
    full = tsctl.load_robot("citedi_2dof")
    full_data = full.model.createData()
    pin.forwardKinematics(full.model, full_data, np.array([1.0, 0.0]))
    np.testing.assert_allclose(data.oMi[1].translation, full_data.oMi[2].translation)


def test_sidecar_with_an_unknown_joint_is_refused(tmp_path):
    """A sidecar table for a joint the URDF does not have names it and the valid joints."""
    urdf = tmp_path / "arm.urdf"
    urdf.write_text((ROBOTS / "citedi_2dof.urdf").read_text())
    (tmp_path / "arm.tsctl.toml").write_text("[joints.jointl]\ncommand_limit = 1.0\n")
    with pytest.raises(JointError, match=r"\[joints.jointl\] is not a movable joint.*"
                                         r"Valid joints: joint1, joint2"):
        tsctl.load_robot(urdf)


@pytest.mark.parametrize("name", ["citedi_2dof", "ur5", "panda"])
def test_armature_adds_diag_armature_to_the_mass_matrix(name):
    """The armature changes M̂ exactly by diag(armature), Pinocchio's model.armature."""
    plain = tsctl.load_robot(name)
    armature = np.linspace(0.05, 0.4, plain.dof)
    geared = tsctl.load_robot(name, armature=dict(zip(plain.joint_names, armature, strict=True)))
    np.testing.assert_array_equal(geared.model.armature, armature)
    np.testing.assert_array_equal(geared.armature, armature)
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = plain.pin_q(plain.q_initial + rng.uniform(-1, 1, plain.dof))
        M0 = pin.crba(plain.model, plain.model.createData(), q)
        M1 = pin.crba(geared.model, geared.model.createData(), q)
        np.testing.assert_allclose(M1 - M0, np.diag(armature), rtol=0, atol=1e-14)
        q_joint = plain.q_initial + 0.1  # the controllers' M̂, through their model access
        M_hat = EstimatedModel(geared).mass_matrix(q_joint) - \
            EstimatedModel(plain).mass_matrix(q_joint)
        np.testing.assert_allclose(np.triu(M_hat), np.diag(armature), rtol=0, atol=1e-14)


def test_armature_in_every_algorithm_tsctl_calls():
    """CRBA, RNEA, ABA and computeMinverse include model.armature; the regressor does not.

    RNEA adds diag(a) q̈, ABA solves (M + diag(a)) q̈ = τ - h, nonLinearEffects and gravity
    do not see it (no q̈). tsctl's viable set adds the regressor's missing term itself.
    """
    plain = tsctl.load_robot("ur5")
    armature = np.linspace(0.1, 0.6, 6)
    geared = tsctl.load_robot("ur5", armature=dict(zip(plain.joint_names, armature, strict=True)))
    rng = np.random.default_rng(1)
    q, v, a, tau = (rng.uniform(-1, 1, 6) for _ in range(4))
    d0, d1 = plain.model.createData(), geared.model.createData()
    m0, m1 = plain.model, geared.model
    M = pin.crba(m0, d0, q)
    M = np.triu(M) + np.triu(M, 1).T
    np.testing.assert_allclose(pin.rnea(m1, d1, q, v, a) - pin.rnea(m0, d0, q, v, a),
                               armature * a, atol=1e-12)
    np.testing.assert_allclose(pin.nonLinearEffects(m1, d1, q, v),
                               pin.nonLinearEffects(m0, d0, q, v), atol=1e-14)
    np.testing.assert_allclose(pin.aba(m1, d1, q, v, tau), np.linalg.solve(
        M + np.diag(armature), tau - pin.nonLinearEffects(m0, d0, q, v)), atol=1e-10)
    Minv = pin.computeMinverse(m1, d1, q)
    Minv = np.triu(Minv) + np.triu(Minv, 1).T
    np.testing.assert_allclose(Minv, np.linalg.inv(M + np.diag(armature)), atol=1e-10)
    np.testing.assert_array_equal(pin.computeJointTorqueRegressor(m1, d1, q, v, a),
                                  pin.computeJointTorqueRegressor(m0, d0, q, v, a))


def test_armature_from_the_sidecar_and_its_checks(tmp_path):
    """The sidecar's [joints.NAME] armature is read; the argument overrides it; < 0 is refused."""
    urdf = tmp_path / "arm.urdf"
    urdf.write_text((ROBOTS / "citedi_2dof.urdf").read_text())
    side = (ROBOTS / "citedi_2dof.tsctl.toml").read_text()
    (tmp_path / "arm.tsctl.toml").write_text(side.replace(
        "[joints.joint1]", "[joints.joint1]\narmature = 0.25", 1))
    assert tsctl.load_robot(urdf).armature.tolist() == [0.25, 0.0]
    assert tsctl.load_robot(urdf, armature=0.1).armature.tolist() == [0.1, 0.1]
    with pytest.raises(ConfigError, match="armature of joint 'joint2' must be a finite "
                       "number >= 0"):
        tsctl.load_robot(urdf, armature={"joint2": -0.1})
    with pytest.raises(JointError, match="armature: 'nope'"):
        tsctl.load_robot(urdf, armature={"nope": 0.1})


def test_locked_joints_and_their_values_are_recorded():
    r = tsctl.load_robot("ur5", joints=["shoulder_lift_joint", "elbow_joint"],
                         locked={"wrist_1_joint": -0.5})
    locked = dict(r.locked_joints)
    assert set(locked) == {"shoulder_pan_joint", "wrist_1_joint", "wrist_2_joint",
                           "wrist_3_joint"}
    assert locked["wrist_1_joint"] == -0.5
# ---- numeric faults of a URDF or sidecar: refused, naming the element and the file ------

PAPER_URDF = ROBOTS / "citedi_2dof.urdf"
FAULTS = [
    ('<mass value="0.780521952805"/>', '<mass value="nan"/>', "link 'link1'", "mass"),
    ('<mass value="0.780521952805"/>', '<mass value="inf"/>', "link 'link1'", "mass"),
    ('<mass value="0.101912205968"/>', '<mass value="-inf"/>', "link 'link2'", "mass"),
    ('ixx="0.000710257563287"', 'ixx="inf"', "link 'link1'", "ixx"),
    ('izz="0.00137047844827"', 'izz="nan"', "link 'link2'", "izz"),
    ('<origin xyz="0.299149412317 0 -0.0305052841692"',
     '<origin xyz="0.299149412317 nan -0.0305052841692"', "link 'link1'", "origin"),
    ('lower="-3.14159265359" upper="3.14159265359" effort="4"',
     'lower="1" upper="-1" effort="4"', "joint 'joint1'", "lower"),
]


@pytest.mark.parametrize("good, bad, element, key", FAULTS,
                         ids=[f"{e} {b}" for _, b, e, _ in FAULTS])
def test_a_non_finite_or_inverted_urdf_value_is_refused(tmp_path, capsys, good, bad, element,
                                                        key):
    """Class: nan/inf masses, inertias, origins and lower > upper: one line, link/joint, file."""
    text = PAPER_URDF.read_text()
    assert good in text
    path = tmp_path / "arm.urdf"
    path.write_text(text.replace(good, bad, 1))
    with pytest.raises(URDFError) as caught:
        tsctl.load_robot(path)
    message = str(caught.value)
    assert element in message and key in message and str(path) in message, message
    assert "\n" not in message
    from tsctl.cli import main

    code = main(["run", "--robot", str(path), "--duration", "0.1", "--no-figures", "--out",
                 str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1 and element in err[0], err
    assert not (tmp_path / "o").exists()


SIDE_FAULTS = [
    ("[joints.joint1]\ncommand_gain = 0.0\n", "joints.joint1.command_gain"),
    ("[joints.joint1]\ncommand_limit = 0.0\n", "joints.joint1.command_limit"),
    ("[joints.joint2]\ntorque_limit = 0.0\n", "joints.joint2.torque_limit"),
    ("[robot]\ninitial_configuration = [nan, 0.0]\n", "initial_configuration"),
    ('[robot]\ninitial_configuration = ["a", 0.0]\n', "initial_configuration"),
    ("[robot]\ninitial_configuration = [10.0, 0.0]\n", "initial_configuration"),
    ('[robot]\ncontrolled_joints = "joint1"\n', "controlled_joints"),
    ("[robot]\nname = 5\n", "name"),
    ("[robot]\ncommand_unit = 2.0\n", "command_unit"),
]


@pytest.mark.parametrize("side, key", SIDE_FAULTS, ids=[k for _, k in SIDE_FAULTS])
def test_a_bad_sidecar_value_is_refused_naming_the_key_and_file(tmp_path, capsys, side, key):
    """Class: a sidecar value that is no usable number or name: one line, key and file."""
    path = tmp_path / "arm.urdf"
    path.write_text(PAPER_URDF.read_text())
    sidecar = tmp_path / "arm.tsctl.toml"
    sidecar.write_text(side)
    with pytest.raises(ConfigError) as caught:
        tsctl.load_robot(path)
    message = str(caught.value)
    assert key in message and str(sidecar) in message and "\n" not in message, message
    from tsctl.cli import main

    code = main(["inspect", str(path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "bug" not in err[0], err

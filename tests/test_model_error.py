import numpy as np
import pinocchio as pin
import pytest
from scenarios import robot

import tsctl
from tsctl.exceptions import ConfigError, FrameNotFound
from tsctl.model_error import ModelError, estimated, make_plant


def test_mass_scale_scales_M_and_g():
    """mass_scale = 1.2 multiplies M(q) and g(q) of the plant by 1.2 exactly."""
    r = robot("ur5")
    p = tsctl.make_plant(r, tsctl.ModelError(mass_scale=1.2))
    q = np.array([0.1, -0.7, 0.9, 0.2, -0.3, 0.4])
    dr, dp = r.model.createData(), p.model.createData()
    np.testing.assert_allclose(pin.crba(p.model, dp, q), 1.2 * pin.crba(r.model, dr, q),
                               rtol=1e-12)
    np.testing.assert_allclose(pin.computeGeneralizedGravity(p.model, dp, q),
                               1.2 * pin.computeGeneralizedGravity(r.model, dr, q), rtol=1e-12,
                               atol=1e-12)
    assert r.model.inertias[1].mass != p.model.inertias[1].mass  # the estimate is untouched


def test_payload_adds_its_weight():
    """A 2 kg payload at the tool adds m·g·(lever) to the shoulder gravity torque."""
    r = robot("ur5")
    p = tsctl.make_plant(r, tsctl.ModelError(payload_mass=2.0))
    q = r.q_initial
    g0 = pin.computeGeneralizedGravity(r.model, r.model.createData(), q)
    g1 = pin.computeGeneralizedGravity(p.model, p.model.createData(), q)
    data = r.model.createData()
    pin.framesForwardKinematics(r.model, data, q)
    J = pin.computeFrameJacobian(r.model, data, q, r.model.getFrameId(r.tool_frame),
                                 pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(g1 - g0, J[:3].T @ np.array([0, 0, 2.0 * 9.81]), atol=1e-9)


def test_friction_left_out_of_the_estimate():
    """friction_scale = 0 gives an estimate without friction; the plant keeps it."""
    r = robot("citedi_2dof")
    e = estimated(r, tsctl.ModelError(friction_scale=0.0))
    assert not e.friction.has_coulomb and np.all(e.friction.viscous == 0)
    assert r.friction.has_coulomb


def test_plant_from_a_second_urdf():
    """plant_urdf loads the plant from another file with the same joints."""
    from example_robot_data.robots_loader import ROBOTS

    r = robot("ur5")
    p = tsctl.make_plant(r, tsctl.ModelError(plant_urdf=ROBOTS["ur10"]().df_path))
    assert p.joint_names == r.joint_names
    assert p.model.inertias[2].mass > r.model.inertias[2].mass


@pytest.mark.parametrize("kwargs", [dict(mass_scale=0.0), dict(mass_scale=float("nan")),
                                    dict(payload_mass=-1.0), dict(friction_scale=-0.5)])
def test_bad_model_errors(kwargs):
    """Non-physical model errors raise ConfigError."""
    with pytest.raises(ConfigError):
        tsctl.ModelError(**kwargs)


def test_unknown_payload_frame():
    """A payload on a frame that does not exist lists valid frames."""
    with pytest.raises(FrameNotFound, match=r"frame 'hand' is not in the model.* Valid frames: "
                                            r"world, base_link, .*tool0"):
        tsctl.make_plant(robot("ur5"), tsctl.ModelError(payload_mass=1.0, payload_frame="hand"))


def test_estimate_and_plant_applies_every_field():
    """estimate_and_plant scales the estimate's friction and the plant's masses together."""
    r = robot("citedi_2dof")
    estimate, plant = tsctl.estimate_and_plant(r, tsctl.ModelError(mass_scale=1.2,
                                                                   friction_scale=0.0))
    assert not estimate.friction.has_coulomb and plant.friction.has_coulomb
    assert plant.model.inertias[1].mass == pytest.approx(1.2 * r.model.inertias[1].mass)
    assert estimate.model.inertias[1].mass == r.model.inertias[1].mass


def test_friction_left_out_of_the_estimate_changes_the_run():
    """Leaving friction out of the estimate changes the closed loop (it is a real error)."""
    from scenarios import paper_reference

    r = robot("citedi_2dof")
    exact = tsctl.simulate(tsctl.TimeScalingController(r, paper_reference()), duration=3.0)
    estimate, plant = tsctl.estimate_and_plant(r, tsctl.ModelError(friction_scale=0.0))
    wrong = tsctl.simulate(tsctl.TimeScalingController(estimate, paper_reference()), plant,
                           duration=3.0)
    assert abs(wrong.metrics().rms_error - exact.metrics().rms_error) > 1e-3


def test_plant_armature_and_its_scale():
    """plant_armature replaces the estimate's armature per joint, armature_scale scales it."""
    est = tsctl.load_robot("ur5", armature=0.1)
    plant = make_plant(est, ModelError(plant_armature=(("elbow_joint", 0.5),),
                                       armature_scale=2.0))
    assert plant.armature.tolist() == [0.2, 0.2, 1.0, 0.2, 0.2, 0.2]
    assert est.armature.tolist() == [0.1] * 6  # the estimate's model is untouched
    assert make_plant(est, ModelError(mass_scale=1.5)).armature.tolist() == [0.1] * 6
    assert make_plant(est, ModelError(plant_armature=0.0)).armature.tolist() == [0.0] * 6
    with pytest.raises(tsctl.exceptions.JointError, match="'nope' is not a controlled"):
        make_plant(est, ModelError(plant_armature=(("nope", 0.1),)))


def test_plant_urdf_keeps_the_estimates_armature():
    """A second URDF carries no armature: the plant keeps the estimate's."""
    est = tsctl.load_robot("ur5", armature=0.07)
    urdf = str(est.urdf_path)
    assert make_plant(est, ModelError(plant_urdf=urdf)).armature.tolist() == [0.07] * 6


@pytest.mark.parametrize("kwargs, match", [
    ({"armature_scale": -1.0}, "armature_scale"),
    ({"plant_armature": -0.1}, "plant_armature values"),
    ({"plant_engine": "bullet"}, "plant_engine must be one of pinocchio, mujoco"),
    ({"plant_joints": (("a", "b"),)}, "apply to a plant_mjcf only"),
    ({"plant_urdf": "a.urdf", "plant_mjcf": "a.xml"}, "not both"),
    ({"plant_mjcf": "a.xml", "plant_actuators": "maybe"}, "plant_actuators must be"),
])
def test_bad_plant_keys(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        ModelError(**kwargs)


def test_an_mjcf_implies_the_mujoco_engine():
    error = ModelError(plant_mjcf="arm.xml")
    assert error.plant_engine == "mujoco" and not error.is_exact
    assert not ModelError(plant_engine="mujoco").is_exact


def test_pinocchio_engine_needs_no_mujoco(monkeypatch):
    """The default engine is the Simulator; MuJoCo is asked for only when chosen."""
    import sys

    from tsctl.exceptions import MissingExtra
    from tsctl.model_error import make_plant_engine
    from tsctl.simulation import Simulator

    monkeypatch.setitem(sys.modules, "mujoco", None)
    r = tsctl.load_robot("citedi_2dof")
    assert isinstance(make_plant_engine(r, ModelError()), Simulator)
    with pytest.raises(MissingExtra, match=r"tsctl\[mujoco\]"):
        make_plant_engine(r, ModelError(plant_engine="mujoco"))

"""A plant MJCF's actuators: the torque limits they give, then neutralised."""

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from mujoco_models import ARM3_JOINTS, ARM3_MJCF, ARM3_URDF  # noqa: E402

from tsctl.exceptions import PlantModelError  # noqa: E402
from tsctl.robot import load_robot  # noqa: E402
from tsctl.simulation.mujoco_engine import mjcf_plant  # noqa: E402


def estimate():
    return load_robot(ARM3_URDF, joints=ARM3_JOINTS, locked={"f1": 0.03})


def variant(tmp_path, old, new):
    text = ARM3_MJCF.read_text()
    assert old in text
    path = tmp_path / "arm3_variant.xml"
    path.write_text(text.replace(old, new))
    return path


def test_limits_follow_the_rule():
    """A servo bounds nothing, a geared motor gear x ctrlrange, actuatorfrcrange its range."""
    plant = mjcf_plant(ARM3_MJCF, estimate())
    low, high = plant.torque_bounds
    assert np.isinf(low[0]) and np.isinf(high[0])  # position servo, no forcerange
    assert (low[1], high[1]) == (-10.0, 10.0)  # motor, gear 2, ctrlrange +-5
    assert (low[2], high[2]) == (-3.0, 3.0)  # servo forcerange +-8, actuatorfrcrange +-3
    assert plant.describe()["torque_limits"] == {"a2": [-10.0, 10.0], "a3": [-3.0, 3.0]}
    assert np.allclose(plant.command_limit, [40.0, 10.0, 3.0])  # URDF effort 40, 30, 10


def test_model_limits_clip_the_applied_torque():
    """The torque beyond the model's limit is not applied, and u_applied says so."""
    plant = mjcf_plant(ARM3_MJCF, estimate())
    u = np.array([1.0, 25.0, -8.0])
    plant.step(u)
    assert np.allclose(plant.u_applied, [1.0, 10.0, -3.0])
    assert np.allclose(plant.data.qfrc_applied, [1.0, 10.0, -3.0])


def test_actuators_are_neutralised_and_gravcomp_is_off():
    """No actuator force acts: the servos' gains are zero, and gravity is not compensated."""
    plant = mjcf_plant(ARM3_MJCF, estimate())
    plant.reset([0.3, -0.4, 0.5], [1.0, -1.0, 0.5])
    plant.step(np.zeros(3))
    assert np.all(plant.data.qfrc_actuator == 0.0)
    assert np.all(plant.model.body_gravcomp == 0.0)
    info = plant.describe()
    assert info["actuators"]["neutralised"] == ["servo1", "motor2", "servo3"]
    assert info["changes"] == ["gravcomp of 1 bodies set to 0"]


def test_joint_without_actuator_is_refused(tmp_path):
    """A controlled joint with no actuator and no actuatorfrcrange: file and joint named."""
    path = variant(tmp_path, '<motor name="motor2" joint="robot0_a2" gear="2" '
                   'ctrlrange="-5 5"/>', "")
    with pytest.raises(PlantModelError, match=r"arm3_variant.xml: joint 'robot0_a2' has no "
                       "actuator and no actuatorfrcrange") as info:
        mjcf_plant(path, estimate())
    assert info.value.joint == "robot0_a2" and "\n" not in str(info.value)
    plant = mjcf_plant(path, estimate(), actuators="optional")  # tsctl's limits only
    assert np.allclose(plant.command_limit, [40.0, 30.0, 3.0])


def test_tendon_actuator_counts_as_actuated(tmp_path):
    """An actuator acting through a tendon drives the joint: no error, no limit from it."""
    path = variant(tmp_path, '<motor name="motor2" joint="robot0_a2" gear="2" '
                   'ctrlrange="-5 5"/>', '<motor name="coupled" tendon="t" ctrlrange="-1 1"/>')
    text = path.read_text().replace(
        "<actuator>", '<tendon><fixed name="t"><joint joint="robot0_a2" coef="1"/>'
        '<joint joint="robot0_a3" coef="0.5"/></fixed></tendon><actuator>')
    path.write_text(text)
    plant = mjcf_plant(path, estimate())
    low, high = plant.torque_bounds
    assert np.isinf(high[1])
    assert "coupled" in plant.describe()["actuators"]["neutralised"]

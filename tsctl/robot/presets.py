"""The table of named robots that :func:`tsctl.load_robot` accepts.

Each preset names a source (a URDF shipped in ``tsctl/robot/shipped/`` or an example-robot-data
model) and the joints tsctl controls by default; the others are locked. The table is
sorted and kept honest by ``tests/test_robot.py::test_presets_are_sorted_and_all_load``,
which loads every entry.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RobotPreset:
    """A named robot: where its model comes from and which joints are controlled.

    Attributes
    ----------
    name:
        Name given to :func:`tsctl.load_robot`.
    source:
        ``"tsctl:<file>"`` for a URDF in ``tsctl/robot/shipped/``, else an example-robot-data name.
    controlled_joints:
        Joints controlled by default; ``None`` means every movable joint.
    description:
        One line for ``tsctl robots``.
    sidecar:
        ``"tsctl:<file>"``, a sidecar in ``tsctl/robot/shipped/`` that corrects the source's URDF
        (read unless :func:`tsctl.load_robot` is given one), or ``None``.
    """

    name: str
    source: str
    controlled_joints: tuple[str, ...] | None
    description: str
    sidecar: str | None = None


_ARM6 = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)

PRESETS: tuple[RobotPreset, ...] = (
    RobotPreset(
        "citedi_2dof",
        "tsctl:citedi_2dof.urdf",
        None,
        "the paper's planar 2-DOF direct-drive arm, horizontal, volts (section 5)",
    ),
    RobotPreset(
        "fr3",
        "tsctl:fr3.urdf",
        None,
        "Franka Research 3 7-DOF, Franka Hand as a rigid load (franka_description)",
        "tsctl:fr3.tsctl.toml",
    ),
    RobotPreset(
        "kinova", "kinova", None, "Kinova Jaco2 6-DOF (three continuous joints)"
    ),
    RobotPreset(
        "panda",
        "panda",
        tuple(f"panda_joint{i}" for i in range(1, 8)),
        "Franka Emika Panda 7-DOF, fingers locked",
        "tsctl:panda.tsctl.toml",
    ),
    RobotPreset(
        "talos_arm",
        "talos_arm",
        tuple(f"arm_left_{i}_joint" for i in range(2, 8)),
        "TALOS left arm 6-DOF, gripper locked",
    ),
    RobotPreset("ur10", "ur10", _ARM6, "Universal Robots UR10 6-DOF"),
    RobotPreset("ur3", "ur3", _ARM6, "Universal Robots UR3 6-DOF (rated torques, not the URDF's)",
                "tsctl:ur3.tsctl.toml"),
    RobotPreset("ur5", "ur5", _ARM6, "Universal Robots UR5 6-DOF"),
    RobotPreset("xarm7", "xarm7", None, "UFACTORY xArm7 7-DOF"),
    RobotPreset(
        "z1",
        "z1",
        tuple(f"joint{i}" for i in range(1, 7)),
        "Unitree Z1 6-DOF, gripper locked",
    ),
)

PRESET_NAMES: tuple[str, ...] = tuple(p.name for p in PRESETS)


def find_preset(name: str) -> RobotPreset | None:
    """The preset called ``name``, or ``None``."""
    for preset in PRESETS:
        if preset.name == name:
            return preset
    return None
